"""Fuzz harness: OctoMap insertion (grid.OctoMap3D.insert_cloud with its memory budget, insert_ray, and
grid.depth_octomap.DepthOctoMapper on fuzzed intrinsics, depth and poses)."""
import numpy as np

from _common import floats, main, rejected

import holoscene
from holoscene.grid import OctoMap3D
from holoscene.grid.depth_octomap import DepthOctoMapper

# a quarter of the harness budget: an insertion the budget admits stays well inside -timeout on a loaded machine
# (set per input and restored: the smoke test imports this harness into the test process)
LIMIT = "256M"


def _check(m: OctoMap3D) -> None:
    occ = m.occupied_centers()
    assert np.isfinite(occ).all()
    if len(occ):
        p = m.occupancy(occ[:20])
        assert np.all((p > m.config.occupancy_threshold - 1e-6) & (p <= 1.0))


def test_one_input(data: bytes) -> None:
    before = holoscene.get_memory_limit()
    holoscene.set_memory_limit(LIMIT)
    try:
        _one_input(data)
    finally:
        holoscene.set_memory_limit(before)


def _one_input(data: bytes) -> None:
    import atheris

    fdp = atheris.FuzzedDataProvider(data)
    res = floats(fdp, 1, 0.001, 2.0)[0]
    m = rejected(lambda: OctoMap3D(res))
    if m is None:
        return
    for _ in range(fdp.ConsumeIntInRange(1, 3)):
        op = fdp.ConsumeIntInRange(0, 2)
        scale = 10.0 ** fdp.ConsumeIntInRange(-2, 4)
        if op == 0:
            n = fdp.ConsumeIntInRange(0, 40)
            pts = np.array(floats(fdp, 3 * n, -scale, scale)).reshape(n, 3)
            origin = np.array(floats(fdp, 3, -scale, scale))
            rejected(lambda: m.insert_cloud(pts, origin, floats(fdp, 1, -1, 3 * scale)[0]))
        elif op == 1:
            a, b = np.array(floats(fdp, 3, -scale, scale)), np.array(floats(fdp, 3, -scale, scale))
            if np.abs(np.r_[a, b]).max(initial=0) < 30:  # one ray of at most ~1,000 voxels a level: cheap
                rejected(lambda: m.insert_ray(a, b, floats(fdp, 1, -1, 50)[0]))
        else:
            w, h = fdp.ConsumeIntInRange(1, 24), fdp.ConsumeIntInRange(1, 24)
            fx, fy, cx, cy = floats(fdp, 4, -50, 100)
            K = np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1.0]])
            mapper = rejected(lambda: DepthOctoMapper(K, w, h, res, fdp.ConsumeIntInRange(0, 4),
                                                      floats(fdp, 1, -1, 3 * scale)[0]))
            if mapper is None:
                continue
            with np.errstate(over="ignore"):  # 1e308 becomes inf in float32: a depth to reject, on purpose
                depth = np.array(floats(fdp, w * h, -1, 2 * scale)).astype(np.float32).reshape(h, w)
            T = np.eye(4)
            T[:3, 3] = floats(fdp, 3, -scale, scale)
            rejected(lambda: mapper.add(depth, T))
            m = mapper.finish()
    _check(m)


if __name__ == "__main__":
    main(test_one_input)
