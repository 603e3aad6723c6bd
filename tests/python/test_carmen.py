"""CARMEN reader/writer: the real Malaga log, good synthetic logs, malformed lines (with line numbers)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from holoscene.io.carmen import CarmenLog, LaserScan, beam_angles, read_carmen, write_carmen

REAL = Path(__file__).resolve().parents[1] / "data" / "malaga_localization_demo.carmen.log"


def flaser(ranges, pose=(1.0, 2.0, 0.5), odom=(0.5, 1.5, 0.5), t=10.0):
    r = " ".join(f"{v:.3f}" for v in ranges)
    return (f"FLASER {len(ranges)} {r} {pose[0]} {pose[1]} {pose[2]} {odom[0]} {odom[1]} {odom[2]} "
            f"{t} nohost {t}\n")


def test_real_log():
    log = read_carmen(REAL)
    assert len(log.scans) == 37
    assert log.params["robot_frontlaser_offset"] == "0.78"
    assert log.max_range == 80.0 and log.laser_offset == 0.78
    assert any("SICK" in c for c in log.comments)
    # compare with an independent parse of the raw text
    lines = [ln.split() for ln in REAL.read_text().splitlines() if ln.startswith("FLASER")]
    for s, raw in zip(log.scans, lines):
        n = int(raw[1])
        assert n == 361 and s.ranges.shape == (361,) and s.angles.shape == (361,)
        assert s.ranges.dtype == np.float64 and s.angles.dtype == np.float64
        np.testing.assert_array_equal(s.ranges, np.array(raw[2:2 + n], dtype=float))
        assert s.laser_pose == tuple(float(v) for v in raw[2 + n:5 + n])
        assert s.odom_pose == tuple(float(v) for v in raw[5 + n:8 + n])
        assert s.timestamp == float(raw[8 + n])
    # 180 deg, right to left, 0.5 deg apart
    a = log.scans[0].angles
    assert a[0] == pytest.approx(-math.pi / 2) and a[-1] == pytest.approx(math.pi / 2)
    np.testing.assert_allclose(np.diff(a), math.radians(0.5), atol=1e-12)
    # line numbers are 1-based lines of the file
    text = REAL.read_text().splitlines()
    for s in log.scans:
        assert text[s.line_number - 1].startswith("FLASER")
    # the laser pose is the odometry pose moved forward by the laser offset
    for s in log.scans:
        x, y, th = s.odom_pose
        assert s.laser_pose[0] == pytest.approx(x + 0.78 * math.cos(th), abs=1e-5)
        assert s.laser_pose[1] == pytest.approx(y + 0.78 * math.sin(th), abs=1e-5)


def test_good_log_with_params_comments_and_other_messages(tmp_path):
    p = tmp_path / "good.log"
    p.write_text("# a comment\n\nPARAM robot_front_laser_max 30.0 nohost 0\n"
                 "ODOM 1 2 3 0 0 0 1.0 nohost 1.0\n" + flaser([1, 2, 3, 4, 5]) + flaser([2, 2, 2, 2, 2], t=11.0))
    log = read_carmen(p)
    assert log.params == {"robot_front_laser_max": "30.0"}
    assert log.skipped == 1 and len(log.scans) == 2
    s = log.scans[1]
    assert s.line_number == 6 and s.timestamp == 11.0
    np.testing.assert_allclose(s.angles, np.linspace(-math.pi / 2, math.pi / 2, 5))
    assert log.max_range == 30.0 and log.laser_offset == 0.0


@pytest.mark.parametrize("param,value,expected_deg", [
    ("robot_front_laser_fov", "100", 100.0),
    ("laser_front_laser_fov", "270", 270.0),
    ("laser_front_laser_resolution", "1.0", 4.0),  # 5 beams, 1 deg apart
])
def test_field_of_view_from_params(tmp_path, param, value, expected_deg):
    p = tmp_path / "fov.log"
    p.write_text(flaser([1, 1, 1, 1, 1]) + f"PARAM {param} {value} nohost 0\n")  # PARAM after scans still applies
    a = read_carmen(p).scans[0].angles
    assert math.degrees(a[-1] - a[0]) == pytest.approx(expected_deg)
    assert a[0] == pytest.approx(-a[-1])


@pytest.mark.parametrize("line,fragment", [
    ("FLASER x 1 2 3", "beam count is not an integer"),
    ("FLASER 0 1 2 3 4 5 6 7 nohost 7", "beam count must be positive"),
    ("FLASER 5 1 2 3 0 0 0 0 0 0 1.0 nohost 1.0", "needs 16 fields"),
    ("FLASER 2 1 2 3 4 0 0 0 0 0 1.0 nohost 1.0 9 9", "beam count does not match"),
    ("FLASER 3 1 abc 3 0 0 0 0 0 0 1.0 nohost 1.0", "range #2 is not a number"),
    ("FLASER 3 1 -2 3 0 0 0 0 0 0 1.0 nohost 1.0", "range #2 is negative"),
    ("FLASER 3 1 2 3 0 nan 0 0 0 0 1.0 nohost 1.0", "pose field #2 is not finite"),
    ("FLASER 3 1 2 3 0 0 0 0 0 0 t0 nohost 1.0", "timestamp #1 is not a number"),
    ("PARAM lonely", "PARAM needs a name and a value"),
])
def test_malformed_lines_report_the_line_number(tmp_path, line, fragment):
    p = tmp_path / "bad.log"
    p.write_text("# header\n" + flaser([1, 2, 3]) + line + "\n" + flaser([1, 2, 3]))
    with pytest.raises(ValueError, match=rf"line 3: .*{fragment}"):
        read_carmen(p)


def test_missing_file_is_oserror(tmp_path):
    with pytest.raises(OSError):
        read_carmen(tmp_path / "nope.log")


def test_write_read_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    scans = [LaserScan(ranges=np.round(rng.uniform(0.1, 20, 181), 3), angles=beam_angles(181, math.radians(240)),
                       laser_pose=(float(i), 0.5 * i, 0.01 * i), odom_pose=(i - 0.1, 0.5 * i, 0.01 * i),
                       timestamp=100.0 + 0.1 * i, line_number=0) for i in range(5)]
    p = tmp_path / "out.log"
    write_carmen(p, CarmenLog(params={"robot_frontlaser_offset": "0.2"}, scans=scans, comments=["made by a test"]))
    back = read_carmen(p)
    assert back.params["robot_frontlaser_offset"] == "0.2"
    assert back.comments == ["made by a test"]
    assert len(back.scans) == 5
    for a, b in zip(scans, back.scans):
        np.testing.assert_allclose(b.ranges, a.ranges, atol=1e-9)
        np.testing.assert_allclose(b.angles, a.angles, atol=1e-9)  # 240 deg fov written as a PARAM
        np.testing.assert_allclose(b.laser_pose, a.laser_pose, atol=1e-6)
        np.testing.assert_allclose(b.odom_pose, a.odom_pose, atol=1e-6)
        assert b.timestamp == pytest.approx(a.timestamp, abs=1e-6)


def test_writer_rejects_uneven_angles(tmp_path):
    s = LaserScan(ranges=np.ones(3), angles=np.array([-1.0, 0.2, 1.0]), laser_pose=(0, 0, 0), odom_pose=(0, 0, 0),
                  timestamp=0.0, line_number=0)
    with pytest.raises(ValueError, match="evenly spread"):
        write_carmen(tmp_path / "x.log", scans=[s])
    assert not (tmp_path / "x.log").exists()


def test_full_turn_field_of_view_has_distinct_beams():
    a = beam_angles(360, 2 * math.pi)
    assert len(np.unique(np.round(np.mod(a, 2 * math.pi), 9))) == 360
    np.testing.assert_allclose(np.diff(a), math.radians(1.0))


def test_full_turn_round_trip(tmp_path):
    s = LaserScan(ranges=np.linspace(1, 2, 360), angles=beam_angles(360, 2 * math.pi), laser_pose=(0, 0, 0),
                  odom_pose=(0, 0, 0), timestamp=1.0, line_number=0)
    write_carmen(tmp_path / "turn.log", scans=[s])
    back = read_carmen(tmp_path / "turn.log")
    assert float(back.params["robot_front_laser_fov"]) == pytest.approx(360.0)
    np.testing.assert_allclose(back.scans[0].angles, s.angles, atol=1e-9)


def test_streaming_writer_interleaves_odom_and_robotlaser1(tmp_path):
    """CarmenWriter (used by the street simulator): FLASER lines read back exactly as written, ODOM and
    ROBOTLASER1 messages are kept in call order and skipped by the reader."""
    from holoscene.io.carmen import CarmenWriter

    rng = np.random.default_rng(3)
    w = CarmenWriter(comments=["stream"], params={"laser_front_laser_fov": "180"}, host="sim", range_decimals=3)
    written = []
    for i in range(4):
        r = rng.uniform(0.5, 30, 361)
        w.odom(i * 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.1 * i)
        w.flaser(r, (i + 0.5, 0.0, 0.0), (i * 1.0, 0.0, 0.0), 0.1 * i)
        w.robotlaser1(r[:91], -math.pi / 4, math.pi / 2, math.radians(1), 50.0, 0.01, (0, 0, 0), (0, 0, 0),
                      1.0, 0.0, 0.1 * i)
        written.append(r)
    with pytest.raises(ValueError, match="ranges"):
        w.flaser([1.0, np.nan], (0, 0, 0), (0, 0, 0), 1.0)
    with pytest.raises(ValueError, match="laser_pose"):
        w.flaser([1.0, 2.0], (0, 0), (0, 0, 0), 1.0)
    p = tmp_path / "s.log"
    w.save(p)
    kinds = [ln.split()[0] for ln in p.read_text().splitlines()]
    assert kinds[:2] == ["#", "PARAM"] and kinds[2:] == ["ODOM", "FLASER", "ROBOTLASER1"] * 4
    back = read_carmen(p)
    assert back.skipped == 8 and len(back.scans) == 4 and back.comments == ["stream"]
    for r, s in zip(written, back.scans):
        np.testing.assert_allclose(s.ranges, np.round(r, 3), atol=5e-10)  # written in mm
        np.testing.assert_allclose(s.angles, beam_angles(361, math.pi), atol=1e-12)
        assert s.host == "sim"
