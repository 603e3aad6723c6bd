"""Fuzz harness: occupancy-grid entries (grid.OccupancyGrid: construction, insert_scan(s), insert_points, move)."""
import sys

import numpy as np  # noqa: F401

from _common import feed_file, floats, main, rejected, scratch  # noqa: F401

from holoscene.grid import OccupancyGrid, SensorModel


def _pose(fdp):
    x, y, th = floats(fdp, 3, -50, 50)
    T = np.array([[np.cos(th), -np.sin(th), x], [np.sin(th), np.cos(th), y], [0, 0, 1.0]])
    if fdp.ConsumeProbability() < 0.1:
        T[0, 0] *= 2  # not rigid
    return T


def test_one_input(data: bytes) -> None:
    import atheris

    fdp = atheris.FuzzedDataProvider(data)
    res, wm, hm = floats(fdp, 3, 0.01, 20)
    ox, oy = floats(fdp, 2, -30, 30)
    model = rejected(lambda: SensorModel(clear_no_return=fdp.ConsumeBool(), min_range=floats(fdp, 1, 0, 2)[0]))
    if model is None:
        return
    g = rejected(lambda: OccupancyGrid(res, wm, hm, origin=(ox, oy), model=model))
    if g is None:
        return
    for _ in range(fdp.ConsumeIntInRange(1, 4)):
        op = fdp.ConsumeIntInRange(0, 3)
        n = fdp.ConsumeIntInRange(0, 40)
        ranges = np.array(floats(fdp, n, 0, 40), dtype=np.float64)
        angles = np.array(floats(fdp, n, -4, 4), dtype=np.float64)
        max_range = floats(fdp, 1, 0.1, 60)[0]
        if op == 0:
            rejected(lambda: g.insert_scan(ranges, angles, _pose(fdp), max_range))
        elif op == 1:
            k = fdp.ConsumeIntInRange(1, 3)
            rejected(lambda: g.insert_scans(np.tile(ranges, (k, 1)), angles, np.array([_pose(fdp) for _ in range(k)]),
                                            max_range))
        elif op == 2:
            rejected(lambda: g.insert_points(np.array(floats(fdp, 2 * n, -40, 40)).reshape(n, 2)))
        else:
            rejected(lambda: g.move(_pose(fdp)))
    L = g.log_odds()
    assert not np.isnan(L).any()
    lo, hi = np.log(model.clamp_min / (1 - model.clamp_min)), np.log(model.clamp_max / (1 - model.clamp_max))
    assert L.min() >= lo - 1e-4 and L.max() <= hi + 1e-4


if __name__ == "__main__":
    main(test_one_input)
