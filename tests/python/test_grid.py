"""2D log-odds occupancy grid: exact traversal, log-odds arithmetic, dedupe, update counting, rolling mode."""
import gc
import math

import numpy as np
import pytest

from holoscene.grid import OccupancyGrid, OctoMap3D, SensorModel, logit


def se2(theta, x, y):
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s, x], [s, c, y], [0.0, 0.0, 1.0]])


def crossed_cells_reference(a, b, W, H, res, origin, eps=1e-7):
    """Brute force: every cell whose box the segment a-b crosses with positive length (Liang-Barsky)."""
    a = (np.asarray(a) - origin) / res
    b = (np.asarray(b) - origin) / res
    ix, iy = np.meshgrid(np.arange(W), np.arange(H))
    d = b - a
    t0 = np.zeros((H, W))
    t1 = np.ones((H, W))
    for k, lo in ((0, ix), (1, iy)):
        if d[k] == 0:
            inside = (a[k] >= lo) & (a[k] <= lo + 1)
            t1 = np.where(inside, t1, -1.0)
            continue
        ta = (lo - a[k]) / d[k]
        tb = (lo + 1 - a[k]) / d[k]
        t0 = np.maximum(t0, np.minimum(ta, tb))
        t1 = np.minimum(t1, np.maximum(ta, tb))
    length = (t1 - t0) * np.linalg.norm(d) * res
    return length > eps * res, length


def test_traversal_matches_brute_force_on_random_beams():
    rng = np.random.default_rng(3)
    res, origin = 0.25, np.array([-3.0, -2.0])
    model = SensorModel(clear_no_return=True)
    for trial in range(200):
        g = OccupancyGrid(res, 10.0, 7.5, origin, model)
        sensor = rng.uniform([-4, -3], [8, 6.5])
        angle = rng.uniform(-math.pi, math.pi)
        max_range = rng.uniform(0.5, 12)
        # A no-return beam clearing up to max_range: every crossed cell must be free, exactly once.
        g.insert_scan([np.inf], [angle], se2(0.0, *sensor), max_range)
        end = sensor + max_range * np.array([math.cos(angle), math.sin(angle)])
        ref, length = crossed_cells_reference(sensor, end, g.width, g.height, res, origin)
        obs = g.observed_mask()
        # Disagreements may only be cells the segment grazes (length ~ 0).
        bad = obs != ref
        assert np.all(length[bad] < 1e-6 * res), f"trial {trial}: {np.argwhere(bad)}"
        assert g.update_count == int(obs.sum()), "each crossed cell updated exactly once"
        if obs.any():
            assert np.allclose(g.log_odds()[obs], logit(0.4), atol=1e-6)


def test_log_odds_arithmetic_and_clamping():
    m = SensorModel(prob_hit=0.8, prob_miss=0.3, clamp_min=0.2, clamp_max=0.9)
    g = OccupancyGrid(0.1, 2.0, 0.1, origin=(0.0, 0.0), model=m)
    T = se2(0.0, 0.05, 0.05)
    lh, lm = math.log(0.8 / 0.2), math.log(0.3 / 0.7)
    for k in range(1, 8):
        g.insert_scan([1.02], [0.0], T, 10.0)  # return in cell 10
        L = g.log_odds()[0]
        assert L[10] == pytest.approx(min(k * lh, logit(0.9)), abs=1e-5)
        assert L[3] == pytest.approx(max(k * lm, logit(0.2)), abs=1e-5)
        assert np.all(L[11:] == 0)
    p = g.probabilities()[0]
    assert p[10] == pytest.approx(0.9, abs=1e-5) and p[0] == pytest.approx(0.2, abs=1e-5)
    assert p[15] == 0.5
    assert g.update_count == 7 * 11


def test_hits_take_priority_and_one_update_per_cell_per_scan():
    g = OccupancyGrid(1.0, 20, 20)
    # 50 beams fan out from one sensor: many share the cells near the sensor; some end where others pass.
    n = 50
    angles = np.linspace(-0.3, 0.3, n)
    ranges = np.where(np.arange(n) % 2 == 0, 6.3, 14.7)
    g.insert_scan(ranges, angles, se2(0.0, 2.5, 10.5), 100.0)
    L = g.log_odds()
    obs = g.observed_mask()
    hit_cells = set()
    for r, a in zip(ranges, angles):
        e = np.array([2.5, 10.5]) + r * np.array([math.cos(a), math.sin(a)])
        hit_cells.add((int(e[1]), int(e[0])))
    lh, lm = logit(0.7), logit(0.4)
    for iy, ix in np.argwhere(obs):
        expected = lh if (iy, ix) in hit_cells else lm
        assert L[iy, ix] == pytest.approx(expected, abs=1e-6)  # exactly one update, hits first
    assert g.update_count == int(obs.sum())
    assert len(hit_cells) == int((L > 0).sum())


def test_update_count_never_drops_updates_across_scans():
    # 20 x 20 = 400 cells: not a multiple of the 64-cell chunks of the per-scan marks.
    g = OccupancyGrid(0.5, 10, 10, origin=(-5, -5))
    angles = np.linspace(-math.pi, math.pi, 90, endpoint=False)
    ranges = np.full(90, 3.1)
    g.insert_scan(ranges, angles, np.eye(3), 20.0)
    per_scan = g.update_count
    first = g.log_odds().copy()
    hit, free = first > 0, first < 0
    for k in range(12):
        before = g.update_count
        g.insert_scan(ranges, angles, np.eye(3), 20.0)
        assert g.update_count - before == per_scan, k
        before = g.update_count
        g.insert_points([[4.9, 4.9 - 0.5 * k]])  # the last column, away from the scan's cells
        assert g.update_count - before == 1, k
    L = g.log_odds()
    m = SensorModel()
    assert np.all(L[hit] == np.float32(logit(m.clamp_max)))  # 13 hits: clamped at the top
    assert np.all(L[free] == np.float32(logit(m.clamp_min)))  # 13 misses: clamped at the bottom


def test_no_return_beams_clear_only_when_configured():
    for clear in (False, True):
        g = OccupancyGrid(0.1, 10, 1, origin=(0, 0), model=SensorModel(clear_no_return=clear))
        g.insert_scan([50.0, np.inf], [0.0, 0.0], se2(0, 0.05, 0.05), 5.0)
        obs = g.observed_mask()[0]
        assert obs[:50].all() == clear and not obs[51:].any()
        assert not (g.log_odds() > 0).any()


def test_4x4_pose_matches_3x3():
    rng = np.random.default_rng(1)
    a = np.linspace(-1.5, 1.5, 181)
    r = rng.uniform(0.5, 6, 181)
    T3 = se2(0.4, 1.2, -0.7)
    T4 = np.eye(4)
    T4[:2, :2] = T3[:2, :2]
    T4[:2, 3] = T3[:2, 2]
    T4[2, 3] = 1.3
    g3, g4 = OccupancyGrid(0.05, 12, 12, (-6, -6)), OccupancyGrid(0.05, 12, 12, (-6, -6))
    g3.insert_scan(r, a, T3, 30)
    g4.insert_scan(r, a, T4, 30)
    np.testing.assert_array_equal(g3.log_odds(), g4.log_odds())


def test_log_odds_is_a_live_view_that_keeps_the_grid_alive():
    g = OccupancyGrid(0.1, 5, 5, (0, 0))
    view = g.log_odds()
    assert not view.flags.writeable and view.dtype == np.float32 and view.shape == (50, 50)
    g.insert_scan([2.0], [0.3], se2(0, 1, 1), 10.0)
    assert (view != 0).sum() > 5  # no copy: the earlier view sees the update
    del g
    gc.collect()
    assert np.isfinite(view).all() and (view > 0).sum() == 1


def test_cell_world_conversions_and_masks():
    g = OccupancyGrid(0.5, 4.0, 3.0, origin=(-1.0, 2.0))
    assert g.shape == (6, 8)
    np.testing.assert_array_equal(g.world_to_cell([[-1.0, 2.0], [0.74, 4.9], [-1.01, 2.0]]), [[0, 0], [3, 5], [-1, 0]])
    np.testing.assert_allclose(g.cell_to_world([3, 5]), [0.75, 4.75])
    g.insert_points([[0.74, 4.9], [0.6, 4.6], [100, 100]])
    assert g.update_count == 1  # same cell twice -> once; outside ignored
    assert g.occupied_mask()[5, 3] and g.occupied_mask().sum() == 1
    assert g.free_mask().sum() == 0 and g.observed_mask().sum() == 1


def test_rolling_many_small_moves_equal_one_move():
    def make():
        g = OccupancyGrid(0.1, 10, 8, origin=(-5, -4))
        a = np.linspace(-math.pi, math.pi, 720, endpoint=False)
        r = 2.5 + 1.2 * np.sin(3 * a) ** 2
        g.insert_scan(r, a, np.eye(3), 30.0)
        return g
    one, many = make(), make()
    total = se2(0.35, 0.613, -0.287)
    one.move(total)
    # Constant-twist step whose 100th power is `total`.
    w = 0.35
    V = np.array([[math.sin(w), -(1 - math.cos(w))], [1 - math.cos(w), math.sin(w)]]) / w
    rho = np.linalg.solve(V, total[:2, 2]) / 100
    ws = w / 100
    Vs = np.array([[math.sin(ws), -(1 - math.cos(ws))], [1 - math.cos(ws), math.sin(ws)]]) / ws
    step = se2(ws, *(Vs @ rho))
    for _ in range(100):
        many.move(step)
    diff = one.log_odds() != many.log_odds()
    assert (one.log_odds() > 0).sum() > 100
    assert diff.sum() <= 3, diff.sum()


def test_rolling_translation_by_subcell_steps_does_not_drift():
    g = OccupancyGrid(0.1, 10, 10, origin=(-5, -5))
    a = np.linspace(-math.pi, math.pi, 720, endpoint=False)
    g.insert_scan(np.full(720, 2.0), a, np.eye(3), 30.0)
    before = np.array(g.log_odds())
    for _ in range(100):  # 100 x 0.3 cell forward = 30 cells: the map moves 30 cells backwards in x
        g.move(se2(0.0, -0.03, 0.0))
    after = g.log_odds()
    np.testing.assert_array_equal(after[:, :70], before[:, 30:])
    for _ in range(100):  # and back
        g.move(se2(0.0, 0.03, 0.0))
    np.testing.assert_array_equal(g.log_odds(), before)


def test_rolling_there_and_back_returns_the_original():
    g = OccupancyGrid(0.1, 8, 8, origin=(-4, -4))
    a = np.linspace(-math.pi, math.pi, 360, endpoint=False)
    g.insert_scan(2.0 + 0.5 * np.cos(2 * a), a, np.eye(3), 30.0)
    before = np.array(g.log_odds())
    T = se2(0.7, 1.3, -0.4)
    g.move(T)
    assert not np.array_equal(g.log_odds(), before)
    g.move(np.linalg.inv(T))
    np.testing.assert_array_equal(g.log_odds(), before)
    np.testing.assert_array_equal(g.observed_mask(), before != 0)


def test_rolling_grid_matches_world_grid():
    """Scans inserted in the vehicle frame of a rolling grid = the same scans in a world grid."""
    res = 0.1
    world = OccupancyGrid(res, 30, 30, origin=(-15, -15))
    rolling = OccupancyGrid(res, 30, 30, origin=(-15, -15))
    rng = np.random.default_rng(5)
    a = np.linspace(-math.pi / 2, math.pi / 2, 181)
    T_world_vehicle = np.eye(3)
    T_vehicle_sensor = se2(0.0, 0.0137, 0.0241)  # off the cell corners (no grazing 45-degree beams)
    for k in range(10):
        r = rng.uniform(1, 6, a.size)
        world.insert_scan(r, a, T_world_vehicle @ T_vehicle_sensor, 20.0)
        rolling.insert_scan(r, a, T_vehicle_sensor, 20.0)
        step = se2(0.0, -0.3 * (k % 3 + 1), 0.2 * (k % 2))  # integer cells: no resampling ambiguity
        rolling.move(step)
        T_world_vehicle = T_world_vehicle @ np.linalg.inv(step)
    # Rolling cell (ix, iy) sits at world cell shifted by the total translation.
    shift = np.round(T_world_vehicle[:2, 2] / res).astype(int)
    W = world.log_odds()
    R = rolling.log_odds()
    sx, sy = shift
    np.testing.assert_array_equal(R[max(0, -sy):300 - max(0, sy), max(0, -sx):300 - max(0, sx)],
                                  W[max(0, sy):300 + min(0, sy), max(0, sx):300 + min(0, sx)])


def test_agrees_with_octomap_on_a_planar_scan():
    res = 0.1
    rng = np.random.default_rng(11)
    a = np.linspace(-math.pi, math.pi, 400, endpoint=False)
    r = rng.uniform(1.0, 7.0, a.size)
    sensor = np.array([0.33, -0.21])
    g = OccupancyGrid(res, 20, 20, origin=(-10, -10))
    g.insert_scan(r, a, se2(0.0, *sensor), 50.0)
    z = res / 2
    pts = np.c_[sensor[0] + r * np.cos(a), sensor[1] + r * np.sin(a), np.full(a.size, z)]
    om = OctoMap3D(res)
    om.insert_cloud(pts, [sensor[0], sensor[1], z], 50.0)
    obs = g.observed_mask()
    iy, ix = np.nonzero(obs)
    centres = g.cell_to_world(np.c_[ix, iy])
    p = om.occupancy(np.c_[centres, np.full(len(ix), z)])
    both = np.isfinite(p)
    assert both.mean() > 0.95
    agree = (p[both] > 0.5) == (g.log_odds()[iy, ix][both] > 0)
    assert agree.mean() > 0.97, agree.mean()


@pytest.mark.parametrize("kwargs, match", [
    (dict(resolution=0.0, width_m=1, height_m=1), "resolution"),
    (dict(resolution=-1, width_m=1, height_m=1), "resolution"),
    (dict(resolution=0.1, width_m=0, height_m=1), "width_m"),
    (dict(resolution=0.1, width_m=1, height_m=-2), "height_m"),
    (dict(resolution=0.1, width_m=1, height_m=1, origin=(0, float("nan"))), "origin"),
])
def test_bad_construction(kwargs, match):
    with pytest.raises(ValueError, match=match):
        OccupancyGrid(**kwargs)


@pytest.mark.parametrize("kwargs, match", [
    (dict(prob_hit=0.4), "prob_hit"),
    (dict(prob_miss=0.6), "prob_miss"),
    (dict(clamp_max=0.5), "clamp"),
    (dict(clamp_min=0.0), "clamp_min"),
    (dict(min_range=-1.0), "min_range"),
    (dict(prob_hit="x"), "prob_hit"),
])
def test_bad_sensor_model_fails_at_construction(kwargs, match):
    with pytest.raises(ValueError, match=match):
        SensorModel(**kwargs)
    model = SensorModel()
    for k, v in kwargs.items():  # a valid model made invalid afterwards is caught when it is used
        setattr(model, k, v)
    with pytest.raises(ValueError, match=match):
        OccupancyGrid(0.1, 1, 1, origin=(0, 0), model=model)


def test_world_to_cell_rejects_non_finite_points():
    g = OccupancyGrid(0.1, 5, 5)
    for bad in ([np.nan, 1.0], [[0.0, 0.0], [np.inf, 0.0]], [[None, 1.0]]):
        with pytest.raises(ValueError, match="points must be finite"):
            g.world_to_cell(bad)
    assert g.world_to_cell([0.25, 0.31]).tolist() == [2, 3]


def test_bad_scans():
    g = OccupancyGrid(0.1, 5, 5)
    for bad in (["a"], [None], [[1.0]]):  # non-numeric or wrongly shaped input: an error, never a crash
        with pytest.raises(ValueError, match="ranges must"):
            g.insert_scan(bad, [0.0], np.eye(3), 10)
        with pytest.raises(ValueError, match="angles must"):
            g.insert_scan([1.0], bad, np.eye(3), 10)
    with pytest.raises(ValueError, match="T_world_sensor must be numeric"):
        g.insert_scan([1.0], [0.0], [["a"] * 3] * 3, 10)
    with pytest.raises(ValueError, match="ranges must be numeric"):
        g.insert_scans([["a"]], [0.0], np.eye(3)[None], 10)
    with pytest.raises(ValueError, match="ranges and angles must have the same length, got 3 and 2"):
        g.insert_scan([1, 2, 3], [0, 1], np.eye(3), 10)
    with pytest.raises(ValueError, match=r"ranges\[1\]"):
        g.insert_scan([1, float("nan")], [0, 1], np.eye(3), 10)
    with pytest.raises(ValueError, match="ranges"):
        g.insert_scan([1, -0.5], [0, 1], np.eye(3), 10)
    with pytest.raises(ValueError, match="T_world_sensor must be rigid"):
        g.insert_scan([1], [0], np.diag([2.0, 1.0, 1.0]), 10)
    with pytest.raises(ValueError, match="T_world_sensor must be rigid"):
        g.insert_scan([1], [0], np.diag([1.0, -1.0, 1.0]), 10)
    with pytest.raises(ValueError, match="T_world_sensor must have shape"):
        g.insert_scan([1], [0], np.eye(2), 10)
    with pytest.raises(ValueError, match="max_range"):
        g.insert_scan([1], [0], np.eye(3), 0.0)
    with pytest.raises(ValueError, match="T_new_old must be rigid"):
        g.move(np.diag([1.0, 1.1, 1.0]))
    assert g.update_count == 0  # nothing half-applied


def test_threaded_insertion_is_identical_to_serial():
    import holoscene
    before = holoscene.get_num_threads()
    grids = {}
    try:
        for threads in (1, 2, 3):
            holoscene.set_num_threads(threads)
            g = OccupancyGrid(0.05, 20, 15, origin=(-10, -7.5), model=SensorModel(clear_no_return=True))
            g.set_parallel_min_cells(0)  # force the banded multi-threaded path
            rs = np.random.default_rng(9)
            for k in range(30):
                heading = rs.uniform(-math.pi, math.pi)
                sensor = rs.uniform([-12, -9], [12, 9])  # sometimes outside the grid
                a = np.linspace(-math.pi / 2, math.pi / 2, 361)
                r = rs.uniform(0.2, 12, a.size)
                r[rs.random(a.size) < 0.05] = np.inf
                g.insert_scan(r, a, se2(heading, *sensor), 10.0)
            grids[threads] = (np.array(g.log_odds()), g.update_count)
    finally:
        holoscene.set_num_threads(before)
    for t in (2, 3):
        np.testing.assert_array_equal(grids[t][0], grids[1][0])
        assert grids[t][1] == grids[1][1]


def test_batch_insertion_equals_scan_by_scan():
    rng = np.random.default_rng(21)
    S, N = 12, 181
    a = np.linspace(-math.pi / 2, math.pi / 2, N)
    r = rng.uniform(0.3, 9, (S, N))
    r[rng.random((S, N)) < 0.03] = np.inf
    T = np.stack([se2(rng.uniform(-3, 3), *rng.uniform(-4, 4, 2)) for _ in range(S)])
    one, batch = OccupancyGrid(0.05, 20, 20, (-10, -10)), OccupancyGrid(0.05, 20, 20, (-10, -10))
    for k in range(S):
        one.insert_scan(r[k], a, T[k], 8.0)
    batch.insert_scans(r, a, T, 8.0)
    np.testing.assert_array_equal(one.log_odds(), batch.log_odds())
    assert one.update_count == batch.update_count
    per_scan = OccupancyGrid(0.05, 20, 20, (-10, -10))
    per_scan.insert_scans(r, np.tile(a, (S, 1)), T, 8.0)
    np.testing.assert_array_equal(per_scan.log_odds(), one.log_odds())
    bad = r.copy()
    bad[7, 3] = np.nan
    fresh = OccupancyGrid(0.05, 20, 20, (-10, -10))
    with pytest.raises(ValueError, match=r"ranges\[7, 3\]"):
        fresh.insert_scans(bad, a, T, 8.0)
    T_bad = T.copy()
    T_bad[5, 0, 0] = 1.5
    with pytest.raises(ValueError, match=r"T_world_sensor\[5\] must be rigid"):
        fresh.insert_scans(r, a, T_bad, 8.0)
    with pytest.raises(ValueError, match="angles must have shape"):
        fresh.insert_scans(r, a[:-1], T, 8.0)
    assert fresh.update_count == 0


def test_map_server_image_convention():
    g = OccupancyGrid(1.0, 4, 3, origin=(0, 0))
    L = np.zeros((3, 4), np.float32)
    L[0, 0] = logit(0.9)   # bottom-left occupied
    L[2, 3] = logit(0.1)   # top-right free
    L[1, 1] = logit(0.5 + 1e-3)
    g = OccupancyGrid.from_log_odds(g, L, observed=L != 0)
    from holoscene.io.mapserver import map_image

    img = map_image(g.trinary())
    assert img.dtype == np.uint8 and img.shape == (3, 4)
    assert img[2, 0] == 0 and img[0, 3] == 254       # row 0 = top of the map
    assert img[1, 1] == 205 and (img == 205).sum() == 10
