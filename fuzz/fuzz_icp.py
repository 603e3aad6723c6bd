"""Fuzz harness: 2D ICP and kd-tree entries (registration.icp2d, ICPTarget, KdTree2D)."""
import sys

import numpy as np  # noqa: F401

from _common import feed_file, floats, main, rejected, scratch  # noqa: F401

from holoscene.registration import ICPConfig, KdTree2D, icp2d


def test_one_input(data: bytes) -> None:
    import atheris

    fdp = atheris.FuzzedDataProvider(data)
    ns, nt = fdp.ConsumeIntInRange(0, 48), fdp.ConsumeIntInRange(0, 48)
    src = np.array(floats(fdp, 2 * ns, -20, 20, 0.01)).reshape(ns, 2)
    tgt = np.array(floats(fdp, 2 * nt, -20, 20, 0.01)).reshape(nt, 2)
    cfg = rejected(lambda: ICPConfig(
        method=fdp.PickValueInList(["point_to_line", "point_to_point"]),
        max_iterations=fdp.ConsumeIntInRange(-1, 60),
        max_correspondence_distance=floats(fdp, 1, -1, 10)[0],
        trim_fraction=floats(fdp, 1, -0.2, 1.2)[0],
        normal_neighbors=fdp.PickValueInList([0, 2, 3, 8, 65])))
    if cfg is not None:
        r = rejected(lambda: icp2d(src, tgt, config=cfg))
        if r is not None:
            T = r.T_target_source
            assert np.all(np.isfinite(T)) and np.allclose(T[:2, :2].T @ T[:2, :2], np.eye(2), atol=1e-6)
    tree = rejected(lambda: KdTree2D(tgt, leaf_size=fdp.ConsumeIntInRange(-1, 20)))
    if tree is not None:
        k = fdp.ConsumeIntInRange(-1, 12)
        r = rejected(lambda: tree.knn(src, k))
        if r is not None:
            idx, dist = r
            assert idx.shape == (ns, k) and np.all(idx < nt)
        rejected(lambda: tree.nearest(src, floats(fdp, 1, -1, 30)[0]))


if __name__ == "__main__":
    main(test_one_input)
