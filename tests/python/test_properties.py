"""Property tests (hypothesis): invariants that hold for every input, not only for the examples of the
module tests. Scan order within one grid update, ICP against a rigidly moved copy, and the round trips of
the file formats holoscene writes and reads."""
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from holoscene.grid import OccupancyGrid, SensorModel
from holoscene.io import CarmenWriter, read_carmen, read_disparity, read_tum, write_disparity, write_tum
from holoscene.io.carmen import beam_angles
from holoscene.registration import icp2d, se2
from holoscene.scenegraph import SceneGraph

SETTINGS = settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
finite = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)


# ---- grid: one update is independent of the beam order --------------------------------------------------
@SETTINGS
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 200), clear=st.booleans(),
       pose=st.tuples(st.floats(-4, 4), st.floats(-4, 4), st.floats(-math.pi, math.pi)))
def test_grid_update_does_not_depend_on_beam_order(seed, n, clear, pose):
    rng = np.random.default_rng(seed)
    ranges = rng.uniform(0.0, 12.0, n)
    ranges[rng.random(n) < 0.1] = np.inf  # no returns
    angles = rng.uniform(-math.pi, math.pi, n)
    T = se2(*pose)
    perm = rng.permutation(n)
    grids = []
    for order in (np.arange(n), perm):
        g = OccupancyGrid(0.1, 20, 20, origin=(-10, -10), model=SensorModel(clear_no_return=clear))
        g.insert_scan(ranges[order], angles[order], T, 10.0)
        grids.append(g.log_odds())
    np.testing.assert_array_equal(grids[0], grids[1])


# ---- ICP: a cloud against its rigidly moved copy gives the motion back ----------------------------------
def _room(rng: np.random.Generator) -> np.ndarray:
    """Points along the walls of a random non-symmetric polygonal room (well constrained in x, y, theta)."""
    k = int(rng.integers(5, 8))
    ang = np.sort(rng.uniform(0, 2 * math.pi, k))
    rad = rng.uniform(3.0, 8.0, k)
    corners = np.c_[rad * np.cos(ang), rad * np.sin(ang)]
    pts = []
    for a, b in zip(corners, np.roll(corners, -1, axis=0)):  # random spacing: a regular one aliases
        t = rng.uniform(0, 1, max(8, int(np.linalg.norm(b - a) / 0.1)))
        pts.append(a + t[:, None] * (b - a))
    return np.concatenate(pts)


@SETTINGS
@given(seed=st.integers(0, 2**32 - 1), dx=st.floats(-0.3, 0.3), dy=st.floats(-0.3, 0.3),
       dth=st.floats(-0.1, 0.1), method=st.sampled_from(["point_to_point", "point_to_line"]))
@example(seed=343, dx=0.25, dy=0.0, dth=0.0, method="point_to_point")  # a point-to-point local minimum
@example(seed=343, dx=0.25, dy=0.0, dth=0.0, method="point_to_line")
@example(seed=2210358, dx=0.25, dy=-0.1875, dth=-0.083984375, method="point_to_point")  # stops 1 step apart
def test_icp_recovers_a_rigid_motion(seed, dx, dy, dth, method):
    """Point-to-line recovers the motion. Point-to-point has a smaller basin: from 0.25 m away on walls sampled
    every ~0.1 m it can stop in a local minimum (seed 343), so it must equal an independent brute-force
    point-to-point ICP (same gate, trim and stop rule) and recover the motion when that does."""
    target = _room(np.random.default_rng(seed))
    T = se2(dx, dy, dth)  # T_target_source
    source = (target - T[:2, 2]) @ T[:2, :2]  # = T^-1 applied to the target points
    r = icp2d(source, target, method=method, max_correspondence_distance=1.0)
    assert r.converged, r.status
    if method == "point_to_point":
        ref = _point_to_point_reference(source, target, max_distance=1.0)
        # the two may stop one iteration apart, where a step is under the 1e-4 tolerance
        np.testing.assert_allclose(r.T_target_source, ref, atol=2e-4)
        if not np.allclose(ref, T, atol=2e-3):
            return
    np.testing.assert_allclose(r.T_target_source, T, atol=2e-3)


def _point_to_point_reference(source, target, max_distance):
    """Brute-force trimmed point-to-point ICP (scipy kd-tree, 2D Umeyama), ICPConfig's default trim and stop."""
    from scipy.spatial import cKDTree

    from holoscene.registration import ICPConfig
    cfg, tree, T = ICPConfig(), cKDTree(target), np.eye(3)
    for _ in range(cfg.max_iterations):
        p = source @ T[:2, :2].T + T[:2, 2]
        d, j = tree.query(p)
        gated = np.flatnonzero(d <= max_distance)
        keep = gated[np.argsort(d[gated], kind="stable")[:int(np.ceil(cfg.trim_fraction * len(gated)))]]
        P, Q = p[keep], target[j[keep]]
        U, _, Vt = np.linalg.svd((P - P.mean(0)).T @ (Q - Q.mean(0)))
        dR = Vt.T @ np.diag([1.0, np.sign(np.linalg.det(Vt.T @ U.T))]) @ U.T
        step = np.eye(3)
        step[:2, :2], step[:2, 2] = dR, Q.mean(0) - dR @ P.mean(0)
        T = step @ T
        if (np.linalg.norm(step[:2, 2]) < cfg.tolerance_translation
                and abs(math.atan2(dR[1, 0], dR[0, 0])) < cfg.tolerance_rotation):
            break
    return T


# ---- round trips --------------------------------------------------------------------------------------
disparities = arrays(np.float32, st.tuples(st.integers(1, 12), st.integers(1, 12)),
                     elements=st.one_of(st.floats(0, 500, width=32), st.just(np.float32(np.nan))))


@SETTINGS
@given(d=disparities)
def test_pfm_round_trip_is_exact(tmp_path, d):
    write_disparity(tmp_path / "d.pfm", d)
    back = read_disparity(tmp_path / "d.pfm")
    np.testing.assert_array_equal(back, d)  # NaN where NaN, every other value bit for bit


@SETTINGS
@given(q=arrays(np.int32, st.tuples(st.integers(1, 12), st.integers(1, 12)), elements=st.integers(0, 65535)))
def test_kitti_png_round_trip_of_representable_values(tmp_path, q):
    d = np.where(q == 0, np.nan, q / 256.0).astype(np.float32)  # 0 encodes "invalid"
    write_disparity(tmp_path / "d.png", d)
    np.testing.assert_array_equal(read_disparity(tmp_path / "d.png"), d)


@SETTINGS
@given(seed=st.integers(0, 2**32 - 1), n_scans=st.integers(1, 5), n=st.integers(1, 60),
       fov=st.sampled_from([90.0, 180.0, 270.0, 360.0]))
def test_carmen_round_trip(tmp_path, seed, n_scans, n, fov):
    rng = np.random.default_rng(seed)
    w = CarmenWriter(params={"robot_front_laser_fov": f"{fov:g}", "robot_front_laser_max": "50"})
    written = []
    for i in range(n_scans):
        ranges = np.round(rng.uniform(0, 50, n), 3)
        pose = tuple(np.round(rng.uniform(-100, 100, 3), 6))
        odom = tuple(np.round(rng.uniform(-100, 100, 3), 6))
        t = round(float(rng.uniform(0, 1e6)), 6)
        w.flaser(ranges, pose, odom, t)
        written.append((ranges, pose, odom, t))
    w.save(tmp_path / "l.log")
    log = read_carmen(tmp_path / "l.log")
    assert log.max_range == 50.0 and len(log.scans) == n_scans
    for s, (ranges, pose, odom, t) in zip(log.scans, written):
        np.testing.assert_array_equal(s.ranges, ranges)
        assert s.laser_pose == pytest.approx(pose, abs=1e-9) and s.odom_pose == pytest.approx(odom, abs=1e-9)
        assert s.timestamp == pytest.approx(t, abs=1e-9)
        np.testing.assert_allclose(s.angles, beam_angles(n, math.radians(fov)))


@SETTINGS
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(0, 20))
def test_tum_round_trip_of_rigid_poses(tmp_path, seed, n):
    rng = np.random.default_rng(seed)
    T = np.tile(np.eye(4), (n, 1, 1))
    for i in range(n):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        x, y, z, w = q
        T[i, :3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
        T[i, :3, 3] = rng.uniform(-1e3, 1e3, 3)
    t = np.sort(np.round(rng.uniform(0, 1e5, n), 6))
    write_tum(tmp_path / "t.tum", t, T, "property test")
    t2, T2 = read_tum(tmp_path / "t.tum")
    np.testing.assert_allclose(t2, t, atol=1e-9)
    np.testing.assert_allclose(T2, T.reshape(-1, 4, 4), atol=2e-8)


names = st.text(st.characters(min_codepoint=33, max_codepoint=0x2FFF), min_size=1, max_size=8)


@st.composite
def scene_graphs(draw):
    n = draw(st.integers(1, 6))
    objects = [{"id": f"o{i}", "category": draw(names),
                "box": {"center": draw(st.lists(finite, min_size=3, max_size=3)),
                        "size": draw(st.lists(st.floats(1e-3, 1e3), min_size=3, max_size=3)),
                        "yaw": draw(st.floats(-math.pi, math.pi))},
                "score": draw(st.one_of(st.none(), st.floats(0, 1))),
                "attributes": draw(st.dictionaries(names, st.one_of(finite, names, st.booleans()), max_size=3))}
               for i in range(n)]
    rels = []
    for i in range(1, n):  # support only downwards in index order: acyclic
        if draw(st.booleans()):
            rels.append({"source": f"o{i}", "target": f"o{draw(st.integers(0, i - 1))}", "type": "support"})
    return {"format": "holoscene.scene_graph", "version": 1, "rooms": [], "objects": objects, "relations": rels}


@SETTINGS
@given(doc=scene_graphs())
def test_scene_graph_json_round_trip(doc):
    g = SceneGraph.from_dict(doc)
    again = SceneGraph.from_json(g.to_json())
    assert again.to_dict() == g.to_dict()
    assert SceneGraph.from_json(again.to_json()).to_json() == g.to_json()


@SETTINGS
@given(boxes=st.lists(st.tuples(finite, finite, st.floats(0, 500), st.floats(0, 500), st.floats(0, 1)), max_size=6),
       cats=st.lists(names, min_size=6, max_size=6))
def test_detections_json_round_trip(tmp_path, boxes, cats):
    from holoscene.detect.detection import Detection, read_detections, write_detections

    dets = [Detection(c, s, (x, y, x + w, y + h)) for (x, y, w, h, s), c in zip(boxes, cats)]
    assume(all(math.isfinite(v) for d in dets for v in d.box))
    write_detections(tmp_path / "d.json", dets)
    back = read_detections(tmp_path / "d.json")
    assert [d.category for d in back] == cats[:len(dets)]
    for a, b in zip(back, dets):
        assert a.score == pytest.approx(b.score, abs=1e-6)
        np.testing.assert_allclose(a.box, b.box, atol=1e-3)
