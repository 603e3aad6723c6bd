"""Velocity of tracks against ground truth on generated street sequences with realistic stereo noise: the
tracker's IMM (constant velocity + stationary, ``TrackerConfig.static_model``) and the lifting's occlusion
handling (issue 17's velocity target)."""
import numpy as np
import pytest

from holoscene.detect.detection import Detection
from holoscene.track import LiftConfig, MultiObjectTracker, TrackerConfig, lift_detections

from test_track import DT, box_of, ego_pose, street_camera

EGO_SPEED = 8.0          # m/s along world x
DISP_STD = 0.25          # px, per pixel (SGM's box medians: 0.09-0.24 px)
DISP_BIAS_STD = 0.15     # px, a per-frame offset of the whole box, correlated in time (AR(1), 0.9)
BOX_JITTER = 0.04        # share of the box size per edge, like the simulated detector


def sequence(objects, frames, seed, nearest_first=False):
    """Per frame: the ego pose and the lifted detections of ``objects`` (callables k -> world foot point (2,),
    with category, height, width), with a disparity image of their boxes: the true disparity of each facing
    surface plus a correlated per-object offset and per-pixel noise; boxes jittered like the simulated detector.
    Returns [(T, lifted)], the true world velocities [(n, 2) per frame]."""
    cam = street_camera()
    W, H = cam.image_size
    fb = cam.focal * cam.baseline
    rng = np.random.default_rng(seed)
    bias = np.zeros(len(objects))
    out, vel = [], []
    for k in range(frames):
        T = ego_pose(EGO_SPEED * k * DT, 0.0, 0.0)
        T_cw = np.linalg.inv(T @ cam.T_base_cam)
        disp = np.full((H, W), np.nan, np.float32)
        dets, depth = [], []
        bias = 0.9 * bias + np.sqrt(1 - 0.81) * rng.normal(0, DISP_BIAS_STD, len(objects))
        for (foot, cat, h, w) in objects:
            p = foot(k)
            depth.append((T_cw[:3, :3] @ np.r_[p, 0.0] + T_cw[:3, 3])[2])
            dets.append(Detection(cat, 0.9, box_of(cam, T, p, h, w)))
        for i in np.argsort(depth)[::-1]:                      # far to near: the nearer surface wins a pixel
            x0, y0, x1, y1 = (int(round(v)) for v in dets[i].box)
            region = disp[max(y0, 0):min(y1, H), max(x0, 0):min(x1, W)]
            region[:] = fb / depth[i] + bias[i] + rng.normal(0, DISP_STD, region.shape)
        noisy = []
        for d in dets:
            b = np.array(d.box)
            size = np.array([b[2] - b[0], b[3] - b[1]] * 2)
            noisy.append(Detection(d.category, d.score, tuple(b + rng.normal(0, BOX_JITTER, 4) * size)))
        out.append((T, lift_detections(noisy, cam, T, disp, LiftConfig())))
        vel.append(np.array([(foot(k + 1) - foot(k - 1)) / (2 * DT) for foot, *_ in objects]))
    return out, vel


def velocity_errors(seq, vel, config=None, min_age=1.0):
    """Per object (by the nearest track position to its truth is not needed: one track per object here, matched
    by the detection index), the errors |v_track - v_true| of tracks older than ``min_age`` s."""
    tr = MultiObjectTracker(config)
    errs = {}
    for k, ((T, lifted), v) in enumerate(zip(seq, vel)):
        ft = tr.update(lifted, k * DT)
        for t in ft.tracks:
            if t.age > min_age and t.detection >= 0:
                errs.setdefault(t.detection, []).append(float(np.linalg.norm(np.array(t.velocity) - v[t.detection])))
    return {j: np.array(e) for j, e in errs.items()}


def parked(x, y):
    return lambda k: np.array([x, y])


def test_far_parked_cars_with_stereo_noise_have_near_zero_velocity():
    """Parked cars first seen at 35-45 m while the ego drives past at 8 m/s: the depth noise (2 m std at 40 m,
    correlated in time) is not turned into speed. Without the stationary model the same data gives a clearly
    larger error."""
    objects = [(parked(45.0, 4.0), "car", 1.5, 1.8), (parked(38.0, -4.5), "car", 1.5, 1.8),
               (parked(52.0, -5.0), "van", 2.0, 2.0)]
    means = {}
    for sm in (True, False):
        e = []
        for seed in (1, 2, 3):
            seq, vel = sequence(objects, 30, seed)
            e += [x for v in velocity_errors(seq, vel, TrackerConfig(static_model=sm)).values() for x in v]
        assert len(e) > 100
        means[sm] = float(np.mean(e))
    assert means[True] < 0.25
    assert means[True] < 0.5 * means[False]


def test_moving_cars_keep_their_velocity_with_the_stationary_model():
    """A car driving ahead (6 m/s), one coming the other way (-7 m/s) and a crossing pedestrian: the stationary
    model does not shrink their velocities (the error stays what the constant-velocity filter alone gives)."""
    objects = [(lambda k: np.array([30.0 + EGO_SPEED * k * DT - 2.0 * k * DT, -1.0]), "car", 1.5, 1.8),
               (lambda k: np.array([60.0 - 7.0 * k * DT, 3.5]), "car", 1.5, 1.8),
               (lambda k: np.array([22.0, -6.0 + 1.4 * k * DT]), "pedestrian", 1.7, 0.6)]
    for seed in (4, 5):
        seq, vel = sequence(objects, 40, seed)
        imm = velocity_errors(seq, vel)
        cv = velocity_errors(seq, vel, TrackerConfig(static_model=False))
        assert len(imm) == 3
        for j in imm:
            assert np.mean(imm[j]) < 0.8, (seed, j, np.mean(imm[j]))
            assert np.mean(imm[j]) < np.mean(cv[j]) + 0.1, (seed, j)


def test_a_parked_car_that_drives_off_gets_its_velocity():
    """Parked for 3 s, then driving off at once at 5 m/s (a step no filter follows at once): the stationary
    model lets go about as fast as the constant-velocity filter alone adapts (within 0.5 m/s of its error 1 s
    after the start), and 2 s after it the velocity is within 0.5 m/s."""
    start = 30
    objects = [(lambda k: np.array([45.0 + 5.0 * DT * max(k - start, 0), -2.0]), "car", 1.5, 1.8)]
    for seed in (6, 7):
        seq, vel = sequence(objects, 55, seed)
        err = {}
        for sm in (True, False):
            tr = MultiObjectTracker(TrackerConfig(static_model=sm))
            e = []
            for k, ((T, lifted), v) in enumerate(zip(seq, vel)):
                ft = tr.update(lifted, k * DT)
                assert len(ft.tracks) <= 1
                e.append(np.linalg.norm(np.array(ft.tracks[0].velocity) - v[0]) if ft.tracks else np.nan)
            err[sm] = np.array(e)
        assert np.nanmean(err[True][15:start]) < 0.1 < np.nanmean(err[False][15:start])   # parked: ~0
        assert err[True][start + 10] < err[False][start + 10] + 0.5
        assert err[True][start + 20:].max() < 0.5


def test_stationary_model_bad_config_is_a_clear_error():
    from holoscene.config import ConfigError

    with pytest.raises((ConfigError, ValueError), match="static_prior"):
        TrackerConfig(static_prior=1.0).validate()
    with pytest.raises((ConfigError, ValueError), match="static_switch_rate"):
        TrackerConfig(static_switch_rate=0.0).validate()


def test_quantile_depth_ignores_the_pixels_of_a_nearer_detection():
    """No ground cue (``use_ground`` off): a far car whose box centre is covered by a nearer, detected car takes
    its depth from its own pixels, not the occluder's; when the nearer car is not detected, the high quantile
    still picks the occluder (the lifting cannot know better)."""
    cam = street_camera()
    T = np.eye(4)
    W, H = cam.image_size
    fb = cam.focal * cam.baseline
    far_foot, near_foot = np.array([40.0, 0.5]), np.array([15.0, 0.5])
    fbx = box_of(cam, T, far_foot, 2.0, 2.5)
    nbx = box_of(cam, T, near_foot, 1.2, 0.6)                    # a narrow near object across the far box
    depth_far, depth_near = far_foot[0] - cam.T_base_cam[0, 3], near_foot[0] - cam.T_base_cam[0, 3]
    disp = np.full((H, W), np.nan, np.float32)
    x0, y0, x1, y1 = (int(round(v)) for v in fbx)
    disp[y0:y1, x0:x1] = fb / depth_far
    x0, y0, x1, y1 = (int(round(v)) for v in nbx)
    disp[y0:y1, x0:x1] = fb / depth_near
    cfg = LiftConfig(use_ground=False)
    both = lift_detections([Detection("truck", 0.9, fbx), Detection("pedestrian", 0.9, nbx)], cam, T, disp, cfg)
    assert both.depth[0] == pytest.approx(depth_far, rel=0.03)
    assert both.depth[1] == pytest.approx(depth_near, rel=0.03)
    alone = lift_detections([Detection("truck", 0.9, fbx)], cam, T, disp, cfg)
    assert alone.depth[0] == pytest.approx(depth_near, rel=0.05)
    off = lift_detections([Detection("truck", 0.9, fbx), Detection("pedestrian", 0.9, nbx)], cam, T, disp,
                          LiftConfig(use_ground=False, nearer_margin=0.0))
    assert off.depth[0] == pytest.approx(depth_near, rel=0.05)


def test_a_slow_walker_far_away_keeps_its_id_through_an_occlusion():
    """A pedestrian walking 1.5 m/s across the view at ~28 m, hidden for 5 frames: in its first second the two
    models cannot tell it from a standing one, yet the constant-velocity filter alone predicts and associates,
    so it comes back to the same id, with the same assignments as without the stationary model."""
    walker = [(lambda k: np.array([28.0 + EGO_SPEED * k * DT, -3.0 + 1.5 * k * DT]), "pedestrian", 1.7, 0.6)]
    seq, vel = sequence(walker, 40, 8)
    runs = {}
    for sm in (True, False):
        tr = MultiObjectTracker(TrackerConfig(static_model=sm))
        outs = []
        for k, (T, lifted) in enumerate(seq):
            if 14 <= k < 19:
                lifted = lifted.__class__(lifted.detections[:0], lifted.position[:0], lifted.covariance[:0],
                                          lifted.depth[:0], lifted.valid[:0], [], lifted.point[:0])
            outs.append(tr.update(lifted, k * DT))
        runs[sm] = outs
    ids = {t.id for f in runs[True] for t in f.tracks}
    assert ids == {1}
    assert [f.assignment.tolist() for f in runs[True]] == [f.assignment.tolist() for f in runs[False]]
    last = runs[True][-1].tracks[0]
    assert np.linalg.norm(np.array(last.velocity) - vel[-1][0]) < 0.6


def _arc(x0, y0, speed, omega):
    """A world foot point driving at ``speed`` along a circle with yaw rate ``omega`` (rad/s), heading +x at k=0."""
    return lambda k: np.array([x0 + speed / omega * np.sin(omega * k * DT),
                               y0 + speed / omega * (1 - np.cos(omega * k * DT))])


def test_cars_on_a_curve_have_a_small_velocity_lag():
    """Two cars ahead on a gentle curve (0.1 rad/s at 7-8 m/s, one turning left, one right) with stereo noise:
    a constant-velocity filter's velocity lags behind the turning truth (the error across the true velocity has
    the sign opposite to the turn). With the default car acceleration noise the mean lag stays under 0.27 m/s;
    a smaller acceleration noise (1.5, the earlier default) lags more (about 0.3 m/s), so the bound can fail."""
    om = 0.1
    objects = [(_arc(20.0, -1.0, 8.0, om), "car", 1.5, 1.8), (_arc(30.0, 3.0, 7.0, -om), "car", 1.5, 1.8)]
    turn = (om, -om)

    def mean_lag(config):
        lags = []
        for seed in (1, 2, 3, 4):
            seq, vel = sequence(objects, 40, seed)
            tr = MultiObjectTracker(config)
            for k, ((T, lifted), v) in enumerate(zip(seq, vel)):
                for t in tr.update(lifted, k * DT).tracks:
                    if t.age > 1.0 and t.detection >= 0:
                        vt = v[t.detection]
                        left = np.array([-vt[1], vt[0]]) / np.linalg.norm(vt)
                        lags.append(np.sign(turn[t.detection]) * float(left @ (np.array(t.velocity) - vt)))
        assert len(lags) > 150
        return -float(np.mean(lags))

    default = mean_lag(TrackerConfig())
    slow = mean_lag(TrackerConfig(accel_noise=dict(TrackerConfig().accel_noise, car=1.5)))
    assert 0 < default < 0.27, default
    assert slow > default + 0.03, (slow, default)
