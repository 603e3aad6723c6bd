"""Fuzz harness: the C++ object box fitting (cloud.fit_object_boxes) and gravity estimate on fuzzed depth,
boxes, intrinsics and poses."""
import numpy as np

from _common import floats, main, rejected

from holoscene.cloud import ObjectBoxConfig, estimate_gravity, fit_object_boxes


def test_one_input(data: bytes) -> None:
    import atheris

    fdp = atheris.FuzzedDataProvider(data)
    H, W = fdp.ConsumeIntInRange(0, 40), fdp.ConsumeIntInRange(0, 40)
    depth = np.array(floats(fdp, H * W, -1, 12, 0.05), np.float64).reshape(H, W)
    nb = fdp.ConsumeIntInRange(0, 6)
    boxes = np.array(floats(fdp, 4 * nb, -10, 50, 0.05)).reshape(nb, 4)
    f = floats(fdp, 3, -5, 60, 0.05)
    K = np.array([[f[0], 0, f[1]], [0, f[0], f[2]], [0, 0, 1]])
    T = np.eye(4)
    T[:3, 3] = floats(fdp, 3, -5, 5, 0.05)
    rgb = None if fdp.ConsumeBool() else np.zeros((H, W, 3), np.uint8)
    cfg = rejected(lambda: ObjectBoxConfig(max_points=fdp.ConsumeIntInRange(10, 3000),
                                           min_cluster_points=fdp.ConsumeIntInRange(0, 40)))
    if cfg is not None:
        r = rejected(lambda: fit_object_boxes(depth, rgb, K, T, boxes, cfg))
        if r is not None:
            assert len(r) == nb
            for b in r:
                if b.valid:
                    assert np.all(np.isfinite(b.center)) and np.all(np.asarray(b.size) >= 0), b
    g = rejected(lambda: estimate_gravity(depth, K, floats(fdp, 3, -1, 1, 0.05)))
    if g is not None and g.valid:
        assert np.all(np.isfinite(g.up_cam)) and abs(np.linalg.norm(g.up_cam) - 1) < 1e-6, g


if __name__ == "__main__":
    main(test_one_input)
