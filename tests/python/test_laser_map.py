"""The laser-map command end to end on the real Malaga log, and the TUM writer."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from holoscene.cli import main
from holoscene.io.carmen import read_carmen
from holoscene.io.mapserver import read_map_server
from holoscene.io.tum import quaternion_from_matrix, read_tum, write_tum
from holoscene.registration import KdTree2D, scan_to_points, se2, se2_params

REAL = Path(__file__).resolve().parents[1] / "data" / "malaga_localization_demo.carmen.log"


def test_tum_writer_round_trip(tmp_path):
    xyt = np.array([[0.0, 0.0, 0.0], [1.0, 2.0, 0.5], [-3.0, 0.5, -2.9], [0.1, 0.2, math.pi - 1e-6]])
    ts = np.array([1.0, 1.5, 2.25, 3.0]) + 1.1e9
    p = tmp_path / "t.tum"
    write_tum(p, ts, xyt)
    lines = p.read_text().splitlines()
    assert len(lines) == 4
    for line, (x, y, th), t in zip(lines, xyt, ts):
        f = [float(v) for v in line.split()]
        assert len(f) == 8
        assert f[0] == pytest.approx(t, abs=1e-6)
        assert f[1:4] == pytest.approx([x, y, 0.0], abs=1e-9)
        # yaw-only quaternion (0, 0, sin(th/2), cos(th/2)) up to sign
        q = np.array(f[4:])
        ref = np.array([0, 0, math.sin(th / 2), math.cos(th / 2)])
        assert min(np.abs(q - ref).max(), np.abs(q + ref).max()) < 1e-8
    t2, T2 = read_tum(p)
    np.testing.assert_allclose(t2, ts, atol=1e-6)
    for T, (x, y, th) in zip(T2, xyt):
        assert math.atan2(T[1, 0], T[0, 0]) == pytest.approx(math.atan2(math.sin(th), math.cos(th)), abs=1e-8)
    with pytest.raises(ValueError, match="same length"):
        write_tum(p, ts[:2], xyt)


def test_quaternion_of_a_general_rotation():
    # rotation of 120 deg about (1, 1, 1): q = (0.5, 0.5, 0.5, 0.5)
    R = np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0]], dtype=float)
    np.testing.assert_allclose(quaternion_from_matrix(R), [0.5, 0.5, 0.5, 0.5], atol=1e-12)


def test_read_tum_reports_line_numbers(tmp_path):
    p = tmp_path / "bad.tum"
    p.write_text("# header\n1 0 0 0 0 0 0 1\n2 0 0 0 0 0 1\n")
    with pytest.raises(ValueError, match="line 3"):
        read_tum(p)
    p.write_bytes(b"1 0 0 0 0 0 0 1\n\x00\xff\xfe binary\n")  # binary garbage: still a line error
    with pytest.raises(ValueError, match="line 2"):
        read_tum(p)


def _map_sharpness(points_per_scan, poses):
    """Median distance of each scan's points to the points of the previous 5 scans (lower = crisper)."""
    world = [p @ T[:2, :2].T + T[:2, 2] for p, T in zip(points_per_scan, poses)]
    d = []
    for i in range(1, len(world)):
        _, dd = KdTree2D(np.concatenate(world[max(0, i - 5):i])).nearest(world[i])
        d.append(np.median(dd))
    return float(np.mean(d))


def test_laser_map_command_on_the_real_log(tmp_path, capsys):
    out = tmp_path / "out"
    rc = main(["--threads", "1", "laser-map", str(REAL), "--resolution", "0.05", "--out", str(out), "--no-progress"])
    assert rc == 0
    printed = capsys.readouterr().out.strip().splitlines()
    assert "ms per scan" in printed[-1]
    for name in ("trajectory.tum", "map.pgm", "map.yaml", "map.png"):
        assert (out / name).is_file(), name

    log = read_carmen(REAL)
    lines = (out / "trajectory.tum").read_text().splitlines()
    assert len(lines) == len(log.scans) == 37
    ts, T_base = read_tum(out / "trajectory.tum")
    np.testing.assert_allclose(ts, [s.timestamp for s in log.scans], atol=1e-6)
    assert np.allclose(T_base[:, 2, 3], 0.0)

    # base pose = laser pose moved back by the 0.78 m laser offset; check against the log's own pair
    T_laser = np.array([T4[[0, 1, 3]][:, [0, 1, 3]] for T4 in T_base]) @ se2(0.78, 0, 0)
    x0, y0, th0 = se2_params(T_laser[0])
    assert (x0, y0, th0) == pytest.approx(log.scans[0].laser_pose, abs=1e-6)  # first scan anchored at odometry
    assert se2_params(T_base[0][[0, 1, 3]][:, [0, 1, 3]]) == pytest.approx(log.scans[0].odom_pose, abs=1e-5)

    # ICP poses stay near odometry on this short log: per-scan increments agree, and the drift is bounded
    odo = [se2(*s.laser_pose) for s in log.scans]
    for i in range(1, len(odo)):
        a = se2_params(np.linalg.inv(T_laser[i - 1]) @ T_laser[i])
        b = se2_params(np.linalg.inv(odo[i - 1]) @ odo[i])
        assert math.hypot(a[0] - b[0], a[1] - b[1]) < 0.35
        assert abs(a[2] - b[2]) < math.radians(4.0)
    final = se2_params(np.linalg.inv(odo[-1]) @ T_laser[-1])
    assert math.hypot(final[0], final[1]) < 2.5 and abs(final[2]) < math.radians(20)

    # ... and the ICP map is crisper than the odometry map (scans agree with each other better)
    pts = [scan_to_points(s.ranges, s.angles, 80.0, 0.05) for s in log.scans]
    assert _map_sharpness(pts, T_laser) < 0.6 * _map_sharpness(pts, odo)

    # the map: map_server readable, has free and occupied cells, covers the trajectory
    meta = yaml.safe_load((out / "map.yaml").read_text())
    m = read_map_server(out / "map.yaml")
    assert meta["mode"] == "trinary" and meta["resolution"] == pytest.approx(0.05)
    occ = m.occupancy()
    assert (occ == 1).sum() > 500 and (occ == 0).sum() > 20000
    ox, oy, _ = m.origin
    H, W = occ.shape
    states = []
    for T in T_laser:
        ahead = T[:2, :2] @ [1.0, 0.0] + T[:2, 2]  # 1 m in front of the laser: always inside the corridor
        for x, y in (T[:2, 2], ahead):
            c = int((x - ox) / 0.05), int((y - oy) / 0.05)
            assert 0 <= c[0] < W and 0 <= c[1] < H
            states.append(occ[c[1], c[0]])
    states = np.array(states)
    assert (states != 1).all()  # the robot's path is never mapped as an obstacle
    assert (states == 0).mean() > 0.8  # ... and is seen free (a few cells near the start are seen only once)
    # hits fall on occupied cells at the ICP poses: most scan endpoints hit an occupied cell (+-1 cell)
    hit_ok = total = 0
    for p, T in zip(pts, T_laser):
        w = p @ T[:2, :2].T + T[:2, 2]
        ij = np.floor((w - [ox, oy]) / 0.05).astype(int)
        for i, j in ij[::5]:
            total += 1
            hit_ok += (occ[max(j - 1, 0):j + 2, max(i - 1, 0):i + 2] == 1).any()
    assert hit_ok / total > 0.8


def test_laser_map_errors(tmp_path, capsys):
    rc = main(["laser-map", str(tmp_path / "missing.log"), "--out", str(tmp_path / "o"), "--no-progress"])
    assert rc == 2 and "does not exist" in capsys.readouterr().err
    bad = tmp_path / "bad.log"
    bad.write_text("FLASER 3 1 2\n")
    rc = main(["laser-map", str(bad), "--out", str(tmp_path / "o"), "--no-progress"])
    assert rc == 2 and "line 1" in capsys.readouterr().err
    empty = tmp_path / "empty.log"
    empty.write_text("# nothing\n")
    rc = main(["laser-map", str(empty), "--out", str(tmp_path / "o"), "--no-progress"])
    assert rc == 2 and "no FLASER" in capsys.readouterr().err


def test_config_round_trips_through_yaml():
    from holoscene.pipelines.laser_map import LaserMapConfig

    cfg = LaserMapConfig(resolution=0.1, max_range=30.0).updated({"odometry.icp.method": "point_to_point"})
    cfg.odometry.keyframe_distance = 0.5
    cfg.odometry.icp.min_inliers = 25
    back = LaserMapConfig.from_dict(yaml.safe_load(yaml.safe_dump(cfg.to_dict())))
    assert back == cfg
    with pytest.raises(ValueError, match="unknown"):
        LaserMapConfig.from_dict({"resolutoin": 0.1})


def _raycast(x, y, th, segments, n=361, max_range=40.0, noise=0.0, rng=None):
    angles = np.linspace(-math.pi / 2, math.pi / 2, n)
    d = np.stack([np.cos(angles + th), np.sin(angles + th)], axis=1)
    a, e = segments[:, :2], segments[:, 2:] - segments[:, :2]
    den = d[:, None, 0] * -e[None, :, 1] + d[:, None, 1] * e[None, :, 0]
    w = a[None] - np.array([x, y])
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (w[..., 0] * -e[None, :, 1] + w[..., 1] * e[None, :, 0]) / den
        u = (d[:, None, 0] * w[..., 1] - d[:, None, 1] * w[..., 0]) / den
    ok = (np.abs(den) > 1e-12) & (t > 0) & (u >= 0) & (u <= 1)
    t = np.where(ok, t, np.inf).min(axis=1)
    if noise:
        t = t + rng.normal(0, noise, t.shape)
    return np.where(np.isfinite(t) & (t < max_range), t, max_range + 10.0), angles


def test_laser_map_recovers_a_simulated_trajectory(tmp_path):
    """Simulated robot (laser 0.5 m ahead) in a corridor with rooms, drifting odometry, CARMEN log written by
    write_carmen; the laser-map trajectory must follow the ground truth much better than the odometry."""
    from holoscene.io.carmen import CarmenLog, LaserScan, write_carmen

    walls = np.array([[-2, -2, 30, -2], [-2, 2, 12, 2], [14, 2, 30, 2], [12, 2, 12, 6], [14, 2, 14, 6],
                      [12, 6, 14, 6], [-2, -2, -2, 2], [30, -2, 30, 2], [5, -2, 5, -1.2], [20, 2, 20, 1.3],
                      [8, 0.5, 8.4, 0.9], [24, -1, 24.6, -0.6]], dtype=np.float64)
    rng = np.random.default_rng(3)
    offset = 0.5
    truth, odo = [se2(0.0, 0.0, 0.0)], [se2(0.0, 0.0, 0.0)]
    for k in range(60):  # weaving along the corridor: heading 0.15 sin(k / 8)
        step = se2(0.35, 0.0, 0.15 * (math.sin((k + 1) / 8) - math.sin(k / 8)))
        truth.append(truth[-1] @ step)
        x, y, th = se2_params(step)
        odo.append(odo[-1] @ se2(x * 1.03 + rng.normal(0, 0.01), y + rng.normal(0, 0.01), th + 0.008))
    L = se2(offset, 0, 0)
    scans = []
    for k, (Tt, To) in enumerate(zip(truth, odo)):
        lt = Tt @ L
        r, a = _raycast(*se2_params(lt), walls, noise=0.01, rng=rng)
        scans.append(LaserScan(ranges=r, angles=a, laser_pose=se2_params(To @ L), odom_pose=se2_params(To),
                               timestamp=100.0 + 0.1 * k, line_number=0))
    log_path = tmp_path / "sim.log"
    write_carmen(log_path, CarmenLog(params={"robot_frontlaser_offset": str(offset), "robot_front_laser_max": "40"},
                                     scans=scans))
    out = tmp_path / "out"
    assert main(["--threads", "1", "laser-map", str(log_path), "--out", str(out), "--no-progress"]) == 0
    ts, T = read_tum(out / "trajectory.tum")
    assert len(ts) == len(truth)
    est = np.array([se2(T4[0, 3], T4[1, 3], math.atan2(T4[1, 0], T4[0, 0])) for T4 in T])
    e_est = max(math.hypot(*se2_params(np.linalg.inv(a) @ b)[:2]) for a, b in zip(truth, est))
    e_odo = max(math.hypot(*se2_params(np.linalg.inv(a) @ b)[:2]) for a, b in zip(truth, odo))
    assert e_est < 0.05, e_est
    assert e_est < 0.3 * e_odo, (e_est, e_odo)
