"""Multi-object tracker (holoscene.track): behaviour on synthetic targets with known truth, lifting with ego
motion, bad input, the tracks JSON."""
import math

import numpy as np
import pytest

from holoscene.detect.detection import Detection
from holoscene.track import (CameraGeometry, LiftConfig, LiftedDetections, MultiObjectTracker, TrackerConfig,
                             lift_detections, read_tracks, write_tracks)

DT = 0.1


def frame(points, category="car", sigma=0.3):
    pts = np.asarray(points, float).reshape(-1, 2)
    dets = [Detection(category, 0.9, (10.0 * i, 10.0, 10.0 * i + 20, 40.0)) for i in range(len(pts))]
    return LiftedDetections.from_positions(dets, pts, np.eye(2) * sigma ** 2)


def run(frames, config=None):
    tr = MultiObjectTracker(config)
    return [tr.update(f, k * DT) for k, f in enumerate(frames)]


def ids_per_frame(out):
    return [sorted(t.id for t in f.tracks) for f in out]


def test_constant_velocity_target_one_id_right_velocity():
    rng = np.random.default_rng(3)
    v = np.array([6.0, -1.5])
    truth = [np.array([5.0, 2.0]) + v * k * DT for k in range(60)]
    out = run([frame(p + rng.normal(0, 0.3, 2)) for p in truth])
    ids = {t.id for f in out for t in f.tracks}
    assert len(ids) == 1
    last = out[-1].tracks[0]
    assert np.linalg.norm(np.array(last.velocity) - v) < 0.3
    assert np.linalg.norm(np.array(last.position) - truth[-1]) < 0.4
    assert last.age == pytest.approx(59 * DT)
    cov = np.array(last.covariance)
    assert cov.shape == (4, 4) and np.allclose(cov, cov.T) and (np.linalg.eigvalsh(cov) > 0).all()
    # two detections scoring 0.9 add up to birth_score (1.2): confirmed on the second frame, not the first
    assert [len(f.tracks) for f in out[:4]] == [0, 1, 1, 1]


def test_two_crossing_targets_keep_their_ids():
    rng = np.random.default_rng(5)
    frames, truth = [], []
    for k in range(50):
        a = np.array([0.0 + 8.0 * k * DT, 0.0])          # along x
        b = np.array([20.0, -20.0 + 8.0 * k * DT])        # along y, they meet at (20, 0) at k = 25
        truth.append((a, b))
        order = rng.permutation(2)
        pts = [(a, b)[i] + rng.normal(0, 0.2, 2) for i in order]
        frames.append(frame(pts))
    out = run(frames)
    # each id stays on one target (nearest truth away from the meeting point, and the heading of its velocity)
    by_id = {}
    for k, (f, (a, b)) in enumerate(zip(out, truth)):
        for t in f.tracks:
            p = np.array(t.position)
            which = 0 if np.linalg.norm(p - a) < np.linalg.norm(p - b) else 1
            if abs(k - 25) > 3:
                by_id.setdefault(t.id, set()).add(which)
            if t.age > 0.5:
                assert (abs(t.velocity[0]) > abs(t.velocity[1])) == (by_id[t.id] == {0}), (k, t)
    assert len(by_id) == 2 and all(len(s) == 1 for s in by_id.values())
    assert by_id[1] != by_id[2]


def test_occlusion_of_three_frames_keeps_the_id():
    rng = np.random.default_rng(7)
    frames = []
    for k in range(30):
        p = np.array([10.0 + 1.4 * k * DT, 3.0])
        frames.append(frame([] if 12 <= k < 15 else [p + rng.normal(0, 0.1, 2)], "pedestrian", 0.15))
    out = run(frames)
    assert {t.id for f in out for t in f.tracks} == {1}
    assert [t.misses for t in out[12].tracks] == [1]                   # one coasting frame is reported ...
    assert out[11].tracks and out[15].tracks and not out[13].tracks     # ... longer coasting is not ...
    cfg = TrackerConfig(report_misses=3)
    out = run(frames, cfg)
    assert [t.misses for t in out[13].tracks] == [2]                   # ... unless asked for
    assert out[15].tracks[0].misses == 0 and out[15].tracks[0].id == 1


def test_one_frame_false_positive_makes_no_confirmed_track():
    rng = np.random.default_rng(9)
    frames = []
    for k in range(20):
        pts = [np.array([5.0 + 0.5 * k, 0.0]) + rng.normal(0, 0.1, 2)]
        if k == 8:
            pts.append(np.array([30.0, 12.0]))
        frames.append(frame(pts))
    out = run(frames)
    assert {t.id for f in out for t in f.tracks} == {1}
    assert out[8].confirmed.tolist() == [True, False]       # the flicker fed a tentative track only


def test_frames_without_detections_and_time_going_backwards():
    tr = MultiObjectTracker()
    assert tr.update(frame([]), 0.0).tracks == []
    tr.update(frame([[1.0, 1.0]]), 0.1)
    tr.update(frame([[1.1, 1.0]]), 0.1)                      # same time: no prediction, allowed
    with pytest.raises(ValueError, match="backwards"):
        tr.update(frame([[1.0, 1.0]]), 0.05)
    with pytest.raises(ValueError, match="finite"):
        tr.update(frame([]), float("nan"))
    with pytest.raises(ValueError, match="birth_hits"):
        TrackerConfig(birth_hits=5, birth_window=3)


def test_nan_position_is_skipped_not_tracked():
    dets = [Detection("car", 0.9, (0, 0, 10, 10)), Detection("car", 0.9, (20, 0, 30, 10))]
    tr = MultiObjectTracker()
    for k in range(5):
        lifted = LiftedDetections.from_positions(dets, [[np.nan, np.nan], [5.0, 1.0]], np.eye(2) * 0.01)
        out = tr.update(lifted, k * DT)
    assert out.assignment[0] == -1 and out.assignment[1] >= 0
    assert len(out.tracks) == 1 and out.tracks[0].detection == 1



def test_overflowing_distance_is_gated_out_without_warnings():
    """A detection so far from a track that its Mahalanobis distance overflows is not matched to it (and no
    NaN reaches the assignment); the real target keeps its id and a finite state."""
    import warnings

    tr = MultiObjectTracker()
    for k in range(4):
        tr.update(frame([[5.0 + k * DT, 1.0]]), k * DT)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # an overflow or invalid-value RuntimeWarning fails the test
        out = tr.update(frame([[5.4, 1.0], [1e200, -1e200]]), 4 * DT)
    assert out.assignment[0] >= 0 and out.assignment[1] != out.assignment[0]
    near = [t for t in out.tracks if t.detection == 0]
    assert len(near) == 1 and np.all(np.isfinite(near[0].position)) and abs(near[0].position[0] - 5.4) < 0.2

# ---- lifting with ego motion -------------------------------------------------------------------------------
def street_camera():
    from holoscene.sim.street.config import StereoRig

    rig = StereoRig()
    return CameraGeometry(rig.K(), rig.baseline, rig.T_base_left(), (rig.width, rig.height))


def box_of(cam, T_world_base, foot, height=1.5, width=1.8):
    """Image box of an upright rectangle standing at ``foot`` (world, z = 0), facing the camera."""
    T_cw = np.linalg.inv(T_world_base @ cam.T_base_cam)
    pts = []
    for dy in (-width / 2, width / 2):
        for z in (0.0, height):
            p = T_cw[:3, :3] @ np.array([foot[0], foot[1] + dy, z]) + T_cw[:3, 3]
            pts.append((cam.K @ (p / p[2]))[:2])
    pts = np.array(pts)
    # box edges: pixel centres +- 0.5, bottom edge = contact row + 0.5
    return (pts[:, 0].min() + 0.5, pts[:, 1].min() + 0.5, pts[:, 0].max() + 0.5, pts[:, 1].max() + 0.5)


def ego_pose(x, y, yaw):
    T = np.eye(4)
    T[:2, :2] = [[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]]
    T[:2, 3] = x, y
    return T


def test_ego_motion_is_removed_static_objects_have_no_world_velocity():
    cam = street_camera()
    statics = [np.array([30.0, 3.0]), np.array([40.0, -4.0])]
    mover = lambda k: np.array([25.0 + 1.5 * k * DT, -1.0])            # noqa: E731  pedestrian crossing slowly
    tr = MultiObjectTracker()
    rng = np.random.default_rng(11)
    for k in range(30):
        T = ego_pose(8.0 * k * DT * 0.5, 0.0, 0.01 * k)                 # ego drives 4 m/s and turns
        dets = [Detection("car", 0.9, box_of(cam, T, p)) for p in statics]
        dets.append(Detection("pedestrian", 0.9, box_of(cam, T, mover(k), 1.7, 0.6)))
        dets = [Detection(d.category, d.score, tuple(np.array(d.box) + rng.normal(0, 0.3, 4))) for d in dets]
        out = tr.update(lift_detections(dets, cam, T, None, LiftConfig()), k * DT)
    assert len(out.tracks) == 3
    for t in out.tracks:
        if t.category == "car":
            assert np.hypot(*t.velocity) < 0.5, t
            assert min(np.linalg.norm(np.array(t.position) - p) for p in statics) < 1.5
        else:
            assert np.linalg.norm(np.array(t.velocity) - [1.5, 0.0]) < 0.5


def test_lift_uses_disparity_and_reports_no_depth():
    cam = street_camera()
    T = np.eye(4)
    W, H = cam.image_size
    foot = np.array([20.0, 1.0])
    box = box_of(cam, T, foot)
    # disparity of a wall at the object's depth inside its box, NaN elsewhere
    depth = foot[0] - cam.T_base_cam[0, 3]
    disp = np.full((H, W), np.nan, np.float32)
    x0, y0, x1, y1 = (int(round(v)) for v in box)
    disp[y0:y1, x0:x1] = cam.focal * cam.baseline / depth
    sky = Detection("car", 0.5, (100.0, 0.0, 140.0, 20.0))          # above the horizon: no ground, no disparity
    out = lift_detections([Detection("car", 0.9, box), sky], cam, T, disp)
    assert out.valid.tolist() == [True, False] and out.source[1] == "none"
    assert out.source[0] in ("fused", "disparity")
    assert np.linalg.norm(out.point[0, :2] - foot) < 0.3           # the visible surface's foot point ...
    view = foot / np.linalg.norm(foot)                               # (camera near the origin, looking along x)
    assert np.linalg.norm(out.position[0] - (foot + 1.2 * view)) < 0.3   # ... and the car's centre behind it
    assert out.depth[0] == pytest.approx(depth, rel=0.02)
    # an occluder filling most of the box (nearer, larger disparity) does not pull the object forward
    occluded = disp.copy()
    occluded[y0:y1, x0:x0 + int(0.7 * (x1 - x0))] = cam.focal * cam.baseline / 8.0
    occ = lift_detections([Detection("car", 0.9, box)], cam, T, occluded)
    assert occ.depth[0] == pytest.approx(depth, rel=0.05)
    # without a ground cue (cfg.use_ground off) the nearest surface wins: the occluder
    far = lift_detections([Detection("car", 0.9, box)], cam, T, occluded, LiftConfig(use_ground=False))
    assert far.depth[0] == pytest.approx(8.0, rel=0.05)
    with pytest.raises(ValueError, match="T_world_base"):
        lift_detections([sky], cam, np.eye(3))


def test_tracks_json_round_trip(tmp_path):
    rng = np.random.default_rng(1)
    out = run([frame([np.array([1.0 + 0.4 * k, 2.0]) + rng.normal(0, 0.1, 2)]) for k in range(6)])
    tracks = out[-1].tracks
    p = write_tracks(tmp_path / "t.json", 5, out[-1].timestamp, tracks, "odometry")
    frame_no, ts, back = read_tracks(p)
    assert frame_no == 5 and ts == pytest.approx(0.5)
    assert [t.to_dict() for t in back] == [t.to_dict() for t in tracks]
    p.write_text('{"format": "holoscene.tracks", "version": 9, "tracks": []}')
    with pytest.raises(ValueError, match="version"):
        read_tracks(p)
    with pytest.raises(OSError):
        read_tracks(tmp_path / "missing.json")


def test_street_labels_feed_the_simulated_detector_with_visible_boxes():
    from holoscene.sim.detector import gt_boxes_from_labels

    row = {"id": 4, "class": "car", "category": "car", "box": [100, 150, 300, 260],
           "box_visible": [150, 150, 300, 260], "truncated": 0.1, "occluded": 0.4}
    g = gt_boxes_from_labels({"objects": [row]})
    assert [(b.gt_id, b.box, b.occlusion) for b in g] == [(4, (150, 150, 300, 260), 0.4)]


def test_track_support_keeps_a_continuing_track_and_drops_a_flicker():
    from holoscene.track import track_support

    rng = np.random.default_rng(13)
    frames = []
    for k in range(15):
        pts = [np.array([5.0 + 0.5 * k, 0.0]) + rng.normal(0, 0.1, 2)]
        if k == 8:
            pts.append(np.array([30.0, 12.0]))                  # one-frame flicker
        frames.append(frame(pts))
    out = run(frames)
    sup = track_support(out)
    assert len(sup) == 15 and [len(s) for s in sup] == [len(f.assignment) for f in out]
    real, flicker = sup[8]
    assert real > 0.9 and flicker < 0.2
    assert sup[0][0] > 0.9                                         # offline: backed by the later confirmation
    online = track_support(out, offline=False)
    assert online[0][0] < 0.2 and online[8][0] > 0.85 and online[8][1] < 0.2
    with pytest.raises(ValueError, match="birth_hits"):
        track_support(out, birth_hits=0)


def test_fuse_support_is_neutral_at_one_half_and_monotone():
    from holoscene.track.support import fuse_support

    assert fuse_support(0.7, 0.5) == pytest.approx(0.7)
    assert fuse_support(0.7, 0.17) < 0.7 < fuse_support(0.7, 0.9)
    assert fuse_support(0.7, 0.9, weight=0.0) == pytest.approx(0.7)
    assert 0.0 < fuse_support(0.0, 0.0) < fuse_support(1.0, 1.0) < 1.0


def test_lift_drops_the_ground_cue_of_a_bottom_hidden_by_a_nearer_object():
    """A far car whose lower part is hidden by a nearer one: its box bottom is the occluder's top edge, whose ray
    meets the road well short of the car; the disparity below the box (the occluder, far nearer than the road
    there) says so, and the depth comes from the box's pixels behind the occluder."""
    cam = street_camera()
    T = np.eye(4)
    W, H = cam.image_size
    fb = cam.focal * cam.baseline
    far_foot, near_foot = np.array([45.0, 0.0]), np.array([12.0, 0.0])
    fx0, fy0, fx1, fy1 = (int(round(v)) for v in box_of(cam, T, far_foot))
    nx0, ny0, nx1, ny1 = (int(round(v)) for v in box_of(cam, T, near_foot))
    disp = np.full((H, W), np.nan, np.float32)
    disp[fy0:fy1, fx0:fx1] = fb / (far_foot[0] - cam.T_base_cam[0, 3])
    road = disp.copy()
    cut = fy0 + (fy1 - fy0) // 2                                 # the near car's roof hides the far one's lower half
    disp[cut:ny1, nx0:nx1] = fb / (near_foot[0] - cam.T_base_cam[0, 3])
    visible = Detection("car", 0.9, (float(fx0), float(fy0), float(fx1), float(cut)))
    depth = far_foot[0] - cam.T_base_cam[0, 3]
    out = lift_detections([visible], cam, T, disp)
    assert out.source[0] == "disparity" and out.depth[0] == pytest.approx(depth, rel=0.03)
    naive = lift_detections([visible], cam, T, disp, LiftConfig(occlusion_strip=0.0))
    assert naive.source[0] == "fused"                            # without the check the false contact is used
    # the far car alone on the road keeps its ground cue (the strip below it is road)
    rows = np.arange(H, dtype=np.float64)[:, None]
    ground = fb * (rows - cam.K[1, 2]) / (cam.focal * cam.T_base_cam[2, 3])  # level camera: d = b (v - cy) / h
    below = np.isnan(road) & (ground > 0)
    road[below] = np.broadcast_to(ground, road.shape)[below]
    whole = Detection("car", 0.9, (float(fx0), float(fy0), float(fx1), float(fy1)))
    assert lift_detections([whole], cam, T, road).source[0] == "fused"


def test_one_gross_depth_error_does_not_set_the_velocity():
    """A static target measured with 0.3 m noise and, once, 6 m off along one axis (an occluded box's depth):
    with the Huber-weighted update its velocity stays near zero; the plain update is thrown far off."""
    rng = np.random.default_rng(3)
    frames = [frame(rng.normal(0, 0.3, 2) + [20.0, 0.0]) for _ in range(12)]
    frames[8] = frame(np.array([[26.0, 0.0]]))
    speeds = {}
    for c2 in (5.99, 0.0):
        out = run(frames, TrackerConfig(robust_chi2=c2, gate_chi2=1e6))
        speeds[c2] = float(np.linalg.norm(out[8].tracks[0].velocity))
    assert speeds[5.99] < 0.5 * speeds[0.0]
