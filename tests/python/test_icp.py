"""2D ICP: known SE(2) transforms recovered from ray-cast scans of a room with clutter (noise, partial
overlap), hopeless inputs refused, kd-tree against brute force, input validation, laser odometry vs truth."""
from __future__ import annotations

import math

import numpy as np
import pytest

from holoscene.registration import (ICPConfig, ICPTarget, KdTree2D, LaserOdometry, LaserOdometryConfig, icp2d,
                                    scan_to_points, se2, se2_params)

# A 12 x 8 m room, an internal wall stub, a box and a pillar-ish diamond (segments: x0 y0 x1 y1).
ROOM = np.array([
    [-6, -4, 6, -4], [6, -4, 6, 4], [6, 4, -6, 4], [-6, 4, -6, -4],
    [-1, 4, -1, 1.5],
    [2, -2, 3, -2], [3, -2, 3, -1], [3, -1, 2, -1], [2, -1, 2, -2],
    [-3.5, -1.5, -3, -1], [-3, -1, -3.5, -0.5], [-3.5, -0.5, -4, -1], [-4, -1, -3.5, -1.5],
    [4, 1.5, 4.6, 2.5],
], dtype=np.float64)


def raycast(T_world_laser: np.ndarray, n: int = 361, fov: float = math.pi, max_range: float = 30.0,
            noise: float = 0.0, rng: np.random.Generator | None = None, segments: np.ndarray = ROOM):
    """Ranges/angles of a laser at T_world_laser seeing `segments` (no return -> max_range)."""
    angles = np.linspace(-fov / 2, fov / 2, n)
    x, y, th = se2_params(T_world_laser)
    d = np.stack([np.cos(angles + th), np.sin(angles + th)], axis=1)  # (n, 2)
    a, b = segments[:, :2], segments[:, 2:]
    e = b - a  # (m, 2)
    o = np.array([x, y])
    # o + t d = a + u e  -> solve for t, u
    den = d[:, None, 0] * (-e[None, :, 1]) - d[:, None, 1] * (-e[None, :, 0])
    w = a[None] - o
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (w[..., 0] * (-e[None, :, 1]) - w[..., 1] * (-e[None, :, 0])) / den
        u = (d[:, None, 0] * w[..., 1] - d[:, None, 1] * w[..., 0]) / den
    ok = (np.abs(den) > 1e-12) & (t > 0) & (u >= 0) & (u <= 1)
    t = np.where(ok, t, np.inf).min(axis=1)
    if noise > 0:
        t = t + rng.normal(0, noise, t.shape)
    ranges = np.where(np.isfinite(t) & (t < max_range), t, max_range)
    return ranges, angles


def points_at(T, noise=0.01, seed=0, **kw):
    rng = np.random.default_rng(seed)
    r, a = raycast(T, noise=noise, rng=rng, **kw)
    return scan_to_points(r, a, max_range=30.0)


def err(T_est, T_true):
    x, y, th = se2_params(np.linalg.inv(T_true) @ T_est)
    return math.hypot(x, y), abs(th)


@pytest.mark.parametrize("method", ["point_to_point", "point_to_line"])
@pytest.mark.parametrize("motion", [(0.3, 0.1, 0.05), (-0.25, 0.2, -0.12), (0.5, -0.3, 0.2), (0.0, 0.0, 0.3)])
def test_recovers_known_transform(method, motion):
    T_w_a = se2(-2.0, 0.5, 0.3)
    T_w_b = T_w_a @ se2(*motion)  # laser moved by `motion`: a different view, partial overlap
    target = points_at(T_w_a, seed=1)
    source = points_at(T_w_b, seed=2)
    T_true = np.linalg.inv(T_w_a) @ T_w_b  # T_target_source
    res = icp2d(source, target, np.eye(3), method=method, max_correspondence_distance=1.0,
                max_iterations=100, tolerance=1e-6)
    assert res.converged, res.status
    dt, dr = err(res.T_target_source, T_true)
    assert dt < 0.02 and dr < math.radians(0.5), (dt, math.degrees(dr))
    assert 0.5 < res.inlier_ratio <= 1.0
    assert res.rmse < 0.03
    assert res.num_inliers >= 10 and res.iterations >= 1


@pytest.mark.parametrize("method", ["point_to_point", "point_to_line"])
def test_initial_guess_from_odometry_and_partial_view(method):
    # Only the left half of the target scan overlaps the source (narrow 100 deg fov looking elsewhere).
    T_w_a = se2(0.0, 0.0, 0.0)
    T_w_b = se2(0.6, 0.4, 0.6)
    target = points_at(T_w_a, seed=3)
    source = points_at(T_w_b, seed=4, fov=math.radians(100), n=201)
    T_true = np.linalg.inv(T_w_a) @ T_w_b
    T_odom = T_true @ se2(0.12, -0.08, 0.04)  # noisy odometry guess
    res = icp2d(source, target, T_odom, method=method, max_correspondence_distance=0.5, tolerance=1e-6,
                max_iterations=100)
    assert res.converged, res.status
    dt, dr = err(res.T_target_source, T_true)
    assert dt < 0.02 and dr < math.radians(0.5)


def test_prepared_target_gives_the_same_result():
    target = points_at(se2(0, 0, 0), seed=5)
    source = points_at(se2(0.2, 0.1, 0.05), seed=6)
    a = icp2d(source, target, method="point_to_line")
    b = icp2d(source, ICPTarget(target, normal_neighbors=8), method="point_to_line")
    np.testing.assert_allclose(a.T_target_source, b.T_target_source, atol=1e-12)
    assert a.iterations == b.iterations and a.num_inliers == b.num_inliers
    dt, dr = err(a.T_target_source, se2(0.2, 0.1, 0.05))
    assert dt < 0.01 and dr < math.radians(0.3)


@pytest.mark.parametrize("method", ["point_to_point", "point_to_line"])
def test_no_overlap_is_refused(method):
    target = points_at(se2(0, 0, 0), seed=7)
    source = points_at(se2(0, 0, 0), seed=8) + [200.0, -50.0]
    res = icp2d(source, target, method=method)
    assert not res.converged
    assert res.num_inliers == 0
    assert "correspondences" in res.status
    np.testing.assert_allclose(res.T_target_source, np.eye(3))  # untouched start, flagged as failure


@pytest.mark.parametrize("method", ["point_to_point", "point_to_line"])
def test_too_few_points_is_refused(method):
    target = points_at(se2(0, 0, 0), seed=9)
    source = target[::60][:5]
    res = icp2d(source, target, method=method)
    assert not res.converged
    assert res.num_inliers < 10


def test_small_overlap_is_refused_by_the_inlier_ratio():
    target = points_at(se2(0, 0, 0), seed=10)
    # 10 % of the source overlaps the target, the rest lies far away
    src = points_at(se2(0, 0, 0), seed=11)
    far = np.random.default_rng(0).uniform(50, 60, size=(9 * len(src), 2))
    res = icp2d(np.vstack([src, far]), target, method="point_to_point")
    assert not res.converged
    assert res.inlier_ratio < 0.3
    assert "inlier ratio" in res.status
    # the same with a permissive ratio converges: the flag really depends on the ratio
    ok = icp2d(np.vstack([src, far]), target, method="point_to_point", min_inlier_ratio=0.05)
    assert ok.converged, ok.status


def test_straight_wall_is_degenerate_for_point_to_line():
    wall = np.array([[-4, 2, 4, 2]], dtype=np.float64)
    target = points_at(se2(0, 0, 0), seed=12, segments=wall, noise=0.003)
    source = points_at(se2(0.3, 0.0, 0.0), seed=13, segments=wall, noise=0.003)
    res = icp2d(source, target, method="point_to_line")
    assert not res.converged
    assert res.degeneracy < 1e-2
    assert "degenerate" in res.status
    # a room is well constrained
    good = icp2d(points_at(se2(0.3, 0, 0), seed=14), points_at(se2(0, 0, 0), seed=15), method="point_to_line")
    assert good.converged and good.degeneracy > 0.05


def test_not_converged_within_iterations_is_flagged():
    target = points_at(se2(0, 0, 0), seed=16)
    source = points_at(se2(0.4, 0.3, 0.2), seed=17)
    res = icp2d(source, target, method="point_to_point", max_iterations=1, max_correspondence_distance=1.0,
                tolerance=1e-9)
    assert not res.converged and "iterations" in res.status


def test_input_validation_names_the_argument():
    pts = points_at(se2(0, 0, 0), seed=18)
    with pytest.raises(ValueError, match="source must have shape"):
        icp2d(pts[:, :1], pts)
    with pytest.raises(ValueError, match="target must have shape"):
        icp2d(pts, np.c_[pts, pts[:, 0]])
    bad = pts.copy()
    bad[7, 1] = np.nan
    with pytest.raises(ValueError, match="source must be finite.*row 7"):
        icp2d(bad, pts)
    with pytest.raises(ValueError, match="target must be finite"):
        icp2d(pts, bad)
    with pytest.raises(ValueError, match="T_init must be a rigid"):
        icp2d(pts, pts, np.diag([2.0, 1.0, 1.0]))
    with pytest.raises(ValueError, match="T_init must have shape|T_init must be a 3x3"):
        icp2d(pts, pts, np.eye(4))
    with pytest.raises(ValueError, match="T_init must be finite"):
        icp2d(pts, pts, np.full((3, 3), np.nan))
    with pytest.raises(ValueError, match="method"):
        icp2d(pts, pts, method="plane")
    with pytest.raises(ValueError, match="trim_fraction"):
        icp2d(pts, pts, trim_fraction=0.0)
    with pytest.raises(ValueError, match="max_correspondence_distance"):
        icp2d(pts, pts, max_correspondence_distance=-1)
    with pytest.raises(ValueError, match="source must not be empty"):
        icp2d(np.zeros((0, 2)), pts)
    with pytest.raises(ValueError, match="point_to_line needs"):
        icp2d(pts, ICPTarget(pts, normal_neighbors=0), method="point_to_line")


def test_kdtree_against_brute_force():
    rng = np.random.default_rng(19)
    pts = rng.uniform(-5, 5, size=(3000, 2))
    q = rng.uniform(-6, 6, size=(500, 2))
    tree = KdTree2D(pts)
    idx, dist = tree.nearest(q)
    d_all = np.linalg.norm(q[:, None] - pts[None], axis=2)
    np.testing.assert_allclose(dist, d_all.min(axis=1), rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(pts[idx] - q, axis=1), d_all.min(axis=1), atol=1e-12)
    idx, dist = tree.nearest(q, max_distance=0.05)
    np.testing.assert_array_equal(idx >= 0, d_all.min(axis=1) < 0.05)
    kidx, kdist = tree.knn(q, 6)
    np.testing.assert_allclose(kdist, np.sort(d_all, axis=1)[:, :6], atol=1e-12)


def test_target_normals_are_perpendicular_to_walls():
    wall = np.c_[np.linspace(-2, 2, 200), np.full(200, 1.5)]
    t = ICPTarget(wall, normal_neighbors=8)
    n = t.normals()
    assert t.normal_valid().all()
    np.testing.assert_allclose(np.abs(n[:, 1]), 1.0, atol=1e-9)


def test_scan_to_points_drops_no_returns():
    r = np.array([1.0, 80.0, 85.0, np.nan, 0.0, 2.0])
    a = np.linspace(-1, 1, 6)
    p = scan_to_points(r, a, max_range=80.0, min_range=0.01)
    np.testing.assert_allclose(p, [[math.cos(-1), math.sin(-1)], [2 * math.cos(1), 2 * math.sin(1)]])
    with pytest.raises(ValueError, match="same length"):
        scan_to_points(r, a[:-1])


@pytest.mark.parametrize("mode", ["scan_to_map", "scan_to_scan"])
@pytest.mark.parametrize("method", ["point_to_line", "point_to_point"])
def test_laser_odometry_beats_noisy_odometry(mode, method):
    rng = np.random.default_rng(20)
    # ground truth: a loop-ish path through the room
    truth = [se2(-4.5, -2.5, 0.0)]
    for k in range(40):
        truth.append(truth[-1] @ se2(0.2, 0.0, 0.06 if 10 <= k < 30 else 0.0))
    # odometry with a drifting bias and noise
    odom = [truth[0]]
    for a, b in zip(truth[:-1], truth[1:]):
        x, y, th = se2_params(np.linalg.inv(a) @ b)
        odom.append(odom[-1] @ se2(x * 1.05 + rng.normal(0, 0.01), y + rng.normal(0, 0.01),
                                   th + 0.01 + rng.normal(0, 0.005)))
    lo = LaserOdometry(LaserOdometryConfig(mode=mode, max_range=30.0, icp=ICPConfig(method=method)))
    for k, T in enumerate(truth):
        r, a = raycast(T, noise=0.01, rng=rng)
        step = lo.update(r, a, odom=odom[k], timestamp=float(k))
        assert step.index == k
    poses = lo.poses
    assert poses.shape == (len(truth), 3, 3)
    assert sum(s.used_icp for s in lo.steps) >= len(truth) - 2
    e_icp = max(err(P, T)[0] for P, T in zip(poses, truth))
    e_odo = max(err(P, T)[0] for P, T in zip(odom, truth))
    r_icp = max(err(P, T)[1] for P, T in zip(poses, truth))
    assert e_icp < 0.1 and r_icp < math.radians(2.0), (e_icp, math.degrees(r_icp))
    assert e_icp < 0.5 * e_odo


def test_scan_matcher_on_ranges():
    from holoscene.registration import ScanMatcher

    T_a, T_b = se2(-1.0, 0.5, 0.2), se2(-0.7, 0.6, 0.3)
    rng = np.random.default_rng(21)
    ra, aa = raycast(T_a, noise=0.01, rng=rng)
    rb, ab = raycast(T_b, noise=0.01, rng=rng)
    res = ScanMatcher(ICPConfig(method="point_to_line"), max_range=30.0).match(rb, ab, ra, aa)
    assert res.converged
    dt, dr = err(res.T_target_source, np.linalg.inv(T_a) @ T_b)
    assert dt < 0.02 and dr < math.radians(0.5)
    with pytest.raises(ValueError, match="valid returns"):
        ScanMatcher(max_range=30.0).match(np.full(361, 30.0), ab, ra, aa)


def test_concurrent_calls_on_a_shared_target_match_serial_results():
    # The GIL is released inside icp2d; queries on one prepared target must be thread-safe.
    from concurrent.futures import ThreadPoolExecutor

    target = ICPTarget(points_at(se2(0, 0, 0), seed=22))
    sources = [points_at(se2(0.05 * k, -0.03 * k, 0.02 * k), seed=30 + k) for k in range(8)]
    serial = [icp2d(s, target).T_target_source for s in sources]
    with ThreadPoolExecutor(4) as ex:
        parallel = list(ex.map(lambda s: icp2d(s, target).T_target_source, sources))
    for a, b in zip(serial, parallel):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("method", ["point_to_point", "point_to_line"])
def test_threaded_kernel_matches_single_thread(method):
    import holoscene

    # large enough for the parallel paths; low noise so that 8-neighbour normals of the dense scan are line-like
    target = points_at(se2(0, 0, 0), seed=40, n=20000, noise=0.001)
    source = points_at(se2(0.2, 0.1, 0.05), seed=41, n=6000, noise=0.001)
    before = holoscene.get_num_threads()
    try:
        holoscene.set_num_threads(1)
        a = icp2d(source, target, method=method, max_iterations=200)
        holoscene.set_num_threads(2)
        b = icp2d(source, target, method=method, max_iterations=200)
    finally:
        holoscene.set_num_threads(before)
    assert a.converged and b.converged
    np.testing.assert_array_equal(a.T_target_source, b.T_target_source)
    assert a.iterations == b.iterations and a.num_inliers == b.num_inliers
    dt, dr = err(a.T_target_source, se2(0.2, 0.1, 0.05))
    assert dt < 0.01 and dr < math.radians(0.3)


def test_laser_odometry_survives_empty_scans_and_restarts_after_failures():
    rng = np.random.default_rng(50)
    lo = LaserOdometry(LaserOdometryConfig(max_range=30.0, reset_after_failures=2))
    T = se2(-3.0, 0.0, 0.0)
    r, a = raycast(T, noise=0.01, rng=rng)
    lo.update(r, a, odom=T)
    # a scan with no returns at all: the prediction is kept, nothing breaks
    step = lo.update(np.full_like(r, 30.0), a, odom=T @ se2(0.1, 0, 0))
    assert not step.used_icp and step.icp is None and step.num_points == 0
    np.testing.assert_allclose(step.T_world_laser, T @ se2(0.1, 0, 0))
    # the world changes completely (another room): ICP fails, then the map restarts and ICP works again
    other = np.array([[-20, -20, 20, -20], [20, -20, 20, 20], [20, 20, -20, 20], [-20, 20, -20, -20],
                      [0, -20, 0, -5], [5, 10, 12, 14]], dtype=np.float64)
    used = []
    truth = T @ se2(0.1, 0, 0)
    for k in range(6):
        truth = truth @ se2(0.15, 0.0, 0.02)
        r, a = raycast(truth, noise=0.01, rng=rng, segments=other)
        used.append(lo.update(r, a, odom=truth).used_icp)
    assert not used[0]  # the old map does not match the new world
    assert all(used[3:])  # after the restart (2 failures) the new map is tracked


def test_trimming_limit_cycle_is_recognised_as_settled():
    # A sequence where trimmed point-to-line ICP used to flip between two poses 0.2 mm apart forever.
    rng = np.random.default_rng(50)
    lo = LaserOdometry(LaserOdometryConfig(max_range=30.0, reset_after_failures=1))
    T = se2(-3.0, 0.0, 0.0)
    r, a = raycast(T, noise=0.01, rng=rng)
    lo.update(r, a, odom=T)
    lo.update(np.full_like(r, 30.0), a, odom=T @ se2(0.1, 0, 0))
    other = np.array([[-20, -20, 20, -20], [20, -20, 20, 20], [20, 20, -20, 20], [-20, 20, -20, -20],
                      [0, -20, 0, -5], [5, 10, 12, 14]], dtype=np.float64)
    truth = T @ se2(0.1, 0, 0)
    steps = []
    for k in range(8):
        truth = truth @ se2(0.15, 0.0, 0.02)
        r, a = raycast(truth, noise=0.01, rng=rng, segments=other)
        steps.append(lo.update(r, a, odom=truth))
    assert all(s.used_icp for s in steps[1:]), [s.icp.status for s in steps]
    assert all(s.icp.iterations < 50 for s in steps[1:])


@pytest.mark.parametrize("far", [[0.0, 1e308], [1e308, -1e308]])
@pytest.mark.parametrize("method", ["point_to_point", "point_to_line"])
def test_a_target_point_near_dbl_max_changes_nothing(far, method):
    """A finite but huge target point (a span of ~1e308 or beyond DBL_MAX) made the correspondence grid's cell
    size infinite and its cell index NaN: a segfault in the normals' search (fuzz/regressions/icp). It is never a
    neighbour nor a correspondence, so the result equals the one without it."""
    rng = np.random.default_rng(4)
    x = np.linspace(-3, 3, 40)
    tgt = np.c_[x, 0.2 * x ** 2] + rng.normal(0, 0.01, (40, 2))
    src = tgt[::2] + [0.05, -0.03]
    cfg = ICPConfig(method=method, normal_neighbors=5, max_correspondence_distance=0.5)
    extra = np.array([far[:2], [far[1], far[0]]]) if far[0] else np.array([far])
    with_far = icp2d(src, np.vstack([tgt, extra]), config=cfg)
    without = icp2d(src, tgt, config=cfg)
    np.testing.assert_allclose(with_far.T_target_source, without.T_target_source, atol=1e-12)
