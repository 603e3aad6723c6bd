"""Fuzz harness: BVH ray caster entries (sim.render.Scene: primitives, cast_rays, cast_camera, occluded)."""
import sys

import numpy as np  # noqa: F401

from _common import feed_file, floats, main, rejected, scratch  # noqa: F401

from holoscene.sim.render import Scene


def _T(fdp):
    x, y, z, yaw = floats(fdp, 4, -10, 10)
    c, s = np.cos(yaw), np.sin(yaw)
    T = np.array([[c, -s, 0, x], [s, c, 0, y], [0, 0, 1, z], [0, 0, 0, 1.0]])
    if fdp.ConsumeProbability() < 0.1:
        T[2, 2] = 3.0  # not rigid
    return T


def test_one_input(data: bytes) -> None:
    import atheris

    fdp = atheris.FuzzedDataProvider(data)
    scene = Scene()
    for _ in range(fdp.ConsumeIntInRange(0, 8)):
        kind = fdp.ConsumeIntInRange(0, 4)
        mat = fdp.ConsumeIntInRange(-1, 5)
        if kind == 0:
            rejected(lambda: scene.add_box(_T(fdp), floats(fdp, 3, -1, 5), mat))
        elif kind == 1:
            rejected(lambda: scene.add_cylinder(_T(fdp), *floats(fdp, 2, -1, 5), mat))
        elif kind == 2:
            rejected(lambda: scene.add_sphere(floats(fdp, 3, -10, 10), floats(fdp, 1, -1, 5)[0], mat))
        elif kind == 3:
            rejected(lambda: scene.add_plane(floats(fdp, 3, -10, 10), floats(fdp, 3, -1, 1), mat))
        else:
            rejected(lambda: scene.add_quad(_T(fdp), *floats(fdp, 2, -1, 5), mat))
    rejected(scene.build)
    n = fdp.ConsumeIntInRange(0, 32)
    o = np.array(floats(fdp, 3 * n, -10, 10, 0.02)).reshape(n, 3)
    d = np.array(floats(fdp, 3 * n, -1, 1, 0.02)).reshape(n, 3)
    max_range = floats(fdp, 1, -1, 100)[0]
    r = rejected(lambda: scene.cast_rays(o, d, max_range))
    if r is not None:
        t = np.asarray(r[0])
        assert t.shape[0] == n
    rejected(lambda: scene.occluded(o, d, max_range))
    w, h = fdp.ConsumeIntInRange(-1, 24), fdp.ConsumeIntInRange(-1, 24)
    f, cx, cy = floats(fdp, 3, -5, 40)
    K = np.array([[f, 0, cx], [0, f, cy], [0, 0, 1.0]])
    rejected(lambda: scene.cast_camera(K, _T(fdp), w, h))


if __name__ == "__main__":
    main(test_one_input)
