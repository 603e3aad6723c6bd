"""holoscene eval trajectory against evo (the peer) on generated trajectories, and against known answers."""
import json
import math
import subprocess
import sys

import numpy as np
import pytest

from holoscene.evaluation.trajectory import evaluate_trajectory, read_trajectory, umeyama
from holoscene.io.tum import write_tum


def _rot(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def _trajectories(seed, planar=False, n=150):
    """A smooth reference, and an estimate = a similarity transform of it + noise, at jittered stamps."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 0.1
    ref = np.tile(np.eye(4), (n, 1, 1))
    for i, ti in enumerate(t):
        yaw = 0.3 * ti + 0.2 * math.sin(ti)
        ref[i, :3, :3] = _rot([0, 0, 1], yaw) if planar else _rot([0.1, 0.2, 1], yaw)
        ref[i, :3, 3] = [2 * math.cos(0.2 * ti) + ti * 0.3, 2 * math.sin(0.25 * ti), 0 if planar else 0.3 * math.sin(ti)]
    S = np.eye(4)
    S[:3, :3] = _rot([0, 0, 1], rng.uniform(-3, 3)) if planar else _rot(rng.normal(size=3), rng.uniform(-3, 3))
    S[:3, 3] = rng.normal(size=3) * [3, 3, 0 if planar else 1]
    scale = 1.0 if planar else rng.uniform(0.5, 2.0)
    est = np.array([S @ T for T in ref])
    est[:, :3, 3] *= scale
    noise = rng.normal(scale=0.05, size=(n, 3))
    if planar:
        noise[:, 2] = 0
    est[:, :3, 3] += noise
    for i in range(n):
        est[i, :3, :3] = est[i, :3, :3] @ (_rot([0, 0, 1], rng.normal(scale=0.02)) if planar
                                             else _rot(rng.normal(size=3), rng.normal(scale=0.02)))
    est_t = t + rng.uniform(-0.004, 0.004, n) + 1e-3
    keep = rng.random(n) > 0.1  # drop some estimate poses
    return t, ref, est_t[keep], est[keep]


def _files(tmp_path, seed, planar=False):
    t, ref, te, est = _trajectories(seed, planar)
    write_tum(tmp_path / "ref.tum", t, ref)
    write_tum(tmp_path / "est.tum", te, est)
    return tmp_path / "ref.tum", tmp_path / "est.tum"


def _evo(ref_path, est_path, align, kind="tum"):
    ev = pytest.importorskip("evo", reason="evo (pip install evo) is the peer of this test")
    del ev
    from evo import main_ape, main_rpe
    from evo.core import metrics, sync
    from evo.tools import file_interface

    out = {}
    for what in ("ape", "rpe_t", "rpe_r"):
        if kind == "tum":
            r = file_interface.read_tum_trajectory_file(str(ref_path))
            e = file_interface.read_tum_trajectory_file(str(est_path))
            r, e = sync.associate_trajectories(r, e, max_diff=0.01)
        else:
            r = file_interface.read_kitti_poses_file(str(ref_path))
            e = file_interface.read_kitti_poses_file(str(est_path))
        kw = dict(align=align in ("se3", "sim3", "se2"), correct_scale=align == "sim3")
        if align == "se2":
            kw["project_to_plane"] = __import__("evo.core.trajectory", fromlist=["Plane"]).Plane.XY
        if what == "ape":
            res = main_ape.ape(r, e, metrics.PoseRelation.translation_part, **kw)
        else:
            rel = metrics.PoseRelation.translation_part if what == "rpe_t" else metrics.PoseRelation.rotation_angle_deg
            res = main_rpe.rpe(r, e, rel, delta=1, delta_unit=metrics.Unit.frames, **kw)
        out[what] = res.stats
    return out


def _close(ours, theirs, keys=("rmse", "mean", "median", "std", "min", "max")):
    for k in keys:
        assert ours[k] == pytest.approx(theirs[k], rel=1e-9, abs=1e-12), k


@pytest.mark.parametrize("seed", [3, 17, 2024])
@pytest.mark.parametrize("align", ["none", "se3", "sim3"])
def test_equals_evo_3d(tmp_path, seed, align):
    ref_p, est_p = _files(tmp_path, seed)
    theirs = _evo(ref_p, est_p, align)
    m = evaluate_trajectory(read_trajectory(ref_p), read_trajectory(est_p), align)
    _close(m.ate, theirs["ape"])
    _close(m.rpe_translation, theirs["rpe_t"])
    _close(m.rpe_rotation_deg, theirs["rpe_r"])


@pytest.mark.parametrize("seed", [5, 99])
def test_se2_equals_evo_on_planar_trajectories(tmp_path, seed):
    """On planar motion SE(3) Umeyama + projection (evo -a --project_to_plane xy) is SE(2) alignment."""
    ref_p, est_p = _files(tmp_path, seed, planar=True)
    theirs = _evo(ref_p, est_p, "se2")
    m = evaluate_trajectory(read_trajectory(ref_p), read_trajectory(est_p), "se2")
    _close(m.ate, theirs["ape"])
    _close(m.rpe_translation, theirs["rpe_t"])
    assert m.ate["rmse"] < 0.1  # the noise is 5 cm per axis in xy


def test_kitti_equals_evo(tmp_path):
    _, ref, _, _ = _trajectories(8)
    rng = np.random.default_rng(1)
    est = ref.copy()
    est[:, :3, 3] += rng.normal(scale=0.1, size=(len(ref), 3))
    for name, P in (("ref.txt", ref), ("est.txt", est)):
        (tmp_path / name).write_text("".join(" ".join(f"{v:.12e}" for v in T[:3].ravel()) + "\n" for T in P))
    theirs = _evo(tmp_path / "ref.txt", tmp_path / "est.txt", "se3", kind="kitti")
    m = evaluate_trajectory(read_trajectory(tmp_path / "ref.txt"), read_trajectory(tmp_path / "est.txt"), "se3")
    assert m.num_associated == len(ref)
    _close(m.ate, theirs["ape"])


def test_recovers_a_known_similarity():
    """Without noise the sim3 alignment undoes the transform exactly (ground truth, no peer needed)."""
    rng = np.random.default_rng(0)
    x = rng.normal(size=(50, 3))
    R = _rot(rng.normal(size=3), 1.1)
    y = 1.7 * x @ R.T + [1, 2, 3]
    R2, t2, c = umeyama(x, y, with_scale=True)
    assert np.allclose(R2, R) and np.allclose(t2, [1, 2, 3]) and c == pytest.approx(1.7)
    with pytest.raises(ValueError, match="degenerate"):
        umeyama(np.zeros((5, 3)), np.zeros((5, 3)))


def test_cli_json_and_errors(tmp_path):
    ref_p, est_p = _files(tmp_path, 11)
    out = tmp_path / "m.json"
    from holoscene.cli import main

    assert main(["eval", "trajectory", str(ref_p), str(est_p), "--align", "sim3", "--json", str(out)]) == 0
    m = json.loads(out.read_text())
    direct = evaluate_trajectory(read_trajectory(ref_p), read_trajectory(est_p), "sim3")
    assert m["ate"]["rmse"] == pytest.approx(direct.ate["rmse"]) and m["poses"]["associated"] == direct.num_associated
    far = tmp_path / "far.tum"
    t, ref, _, _ = _trajectories(1)
    write_tum(far, t + 1000.0, ref)
    r = subprocess.run([sys.executable, "-m", "holoscene", "eval", "trajectory", str(ref_p), str(far)],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "max_dt" in r.stderr
    bad = tmp_path / "bad.txt"
    bad.write_text("1 2 3\n")
    assert main(["eval", "trajectory", str(ref_p), str(bad)]) == 2


@pytest.mark.parametrize("fmt", ["ros1", "ros2"])
def test_bag_topics_equal_evo(tmp_path, fmt):
    """Trajectories as bag topics (Odometry reference, PoseStamped estimate): equal to evo reading the same bag;
    several pose topics need --ref-topic / --est-topic."""
    pytest.importorskip("rosbags", reason="bags need rosbags")
    pytest.importorskip("evo", reason="evo (pip install evo) is the peer of this test")
    from evo import main_ape
    from evo.core import metrics, sync
    from evo.tools import file_interface
    from rosbags.rosbag1 import Reader as R1
    from rosbags.rosbag2 import Reader as R2

    from holoscene.io.rosbag import BagWriter
    from holoscene.cli import main

    t, ref, te, est = _trajectories(21)
    bag = tmp_path / ("t.bag" if fmt == "ros1" else "t")
    with BagWriter(bag, fmt) as w:
        for ti, T in zip(t, ref):
            w.odometry("/ground_truth", ti, T, frame_id="map")
        for ti, T in zip(te, est):
            w.pose("/slam/pose", ti, T, frame_id="map")
    with (R1 if fmt == "ros1" else R2)(bag) as reader:
        r = file_interface.read_bag_trajectory(reader, "/ground_truth")
        e = file_interface.read_bag_trajectory(reader, "/slam/pose")
    r, e = sync.associate_trajectories(r, e, max_diff=0.01)
    theirs = main_ape.ape(r, e, metrics.PoseRelation.translation_part, align=True, correct_scale=True).stats
    ours = evaluate_trajectory(read_trajectory(bag, "/ground_truth"), read_trajectory(bag, "/slam/pose"), "sim3")
    _close(ours.ate, theirs)
    with pytest.raises(ValueError, match=r"2 topics could be the trajectory: /ground_truth, /slam/pose; choose "
                                         r"one with --ref-topic"):
        read_trajectory(bag, None, "--ref-topic")
    out = tmp_path / "m.json"
    assert main(["eval", "trajectory", str(bag), str(bag), "--ref-topic", "/ground_truth", "--est-topic",
                 "/slam/pose", "--align", "sim3", "--json", str(out)]) == 0
    assert json.loads(out.read_text())["ate"]["rmse"] == pytest.approx(ours.ate["rmse"])
