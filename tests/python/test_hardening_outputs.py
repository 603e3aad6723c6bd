"""Issue 13 regressions: results are all or nothing. A killed writer's temporary is removed by the next
write, multi-file results appear together (a failure half-way leaves nothing), arguments are checked before
the work, and --fsync makes writes durable."""
import errno
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import holoscene
from holoscene.io import atomic
from holoscene.io.atomic import atomic_directory, atomic_write_bytes, remove_stale_temporaries

ROOT = Path(__file__).resolve().parents[2]
MALAGA = ROOT / "tests" / "data" / "malaga_localization_demo.carmen.log"


def _dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def test_kill_9_during_write_leaves_a_temporary_the_next_write_removes(tmp_path):
    code = ("import os, sys; sys.path.insert(0, sys.argv[1]); from holoscene.io import atomic_write\n"
            "with atomic_write(sys.argv[2]) as fh:\n"
            "    fh.write(b'partial'); fh.flush(); os.kill(os.getpid(), 9)\n")
    r = subprocess.run([sys.executable, "-c", code, str(Path(holoscene.__file__).resolve().parents[1]),
                        str(tmp_path / "out.bin")])
    assert r.returncode == -9
    stray = [p.name for p in tmp_path.iterdir()]
    assert len(stray) == 1 and stray[0].endswith(".tmp")  # what a kill -9 leaves
    atomic_write_bytes(tmp_path / "other.bin", b"x")  # any later write into the directory cleans up
    assert sorted(p.name for p in tmp_path.iterdir()) == ["other.bin"]


def test_temporaries_of_live_writers_are_kept(tmp_path):
    live = tmp_path / f".a.bin.{os.getpid()}.abc123.tmp"
    dead = tmp_path / f".a.bin.{_dead_pid()}.abc123.tmp"
    unrelated = tmp_path / ".notes.tmp"
    for p in (live, dead, unrelated):
        p.write_bytes(b"")
    dead_dir = tmp_path / f".d.{_dead_pid()}.xyz.tmp"
    dead_dir.mkdir()
    removed = remove_stale_temporaries(tmp_path)
    assert sorted(p.name for p in removed) == sorted([dead.name, dead_dir.name])
    assert live.exists() and unrelated.exists() and not dead.exists()


def test_fsync_option_syncs_file_and_directory(tmp_path, monkeypatch):
    calls = []
    real = os.fsync
    monkeypatch.setattr(os, "fsync", lambda fd: (calls.append(fd), real(fd))[1])
    atomic_write_bytes(tmp_path / "a.bin", b"1")
    assert calls == []
    atomic.set_fsync(True)
    try:
        atomic_write_bytes(tmp_path / "a.bin", b"2")
    finally:
        atomic.set_fsync(False)
    assert len(calls) >= 2  # the file before the rename, its directory after
    assert (tmp_path / "a.bin").read_bytes() == b"2"


def test_atomic_directory_all_or_nothing(tmp_path):
    out = tmp_path / "result"
    with pytest.raises(OSError):
        with atomic_directory(out) as d:
            (d / "a.txt").write_text("a")
            raise OSError(errno.ENOSPC, "No space left on device")
    assert not out.exists() and list(tmp_path.iterdir()) == []
    with atomic_directory(out) as d:
        (d / "a.txt").write_text("a")
    out.joinpath("keep.txt").write_text("mine")
    with atomic_directory(out) as d:  # into an existing directory: replaces its files, keeps the others
        (d / "a.txt").write_text("b")
    assert out.joinpath("a.txt").read_text() == "b" and out.joinpath("keep.txt").read_text() == "mine"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["result"]


def test_laser_map_full_disk_leaves_no_partial_result(tmp_path, monkeypatch):
    from holoscene.pipelines import laser_map

    def full_disk(*a, **k):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(laser_map, "write_map_server", full_disk)  # fails after trajectory.tum was written
    out = tmp_path / "out"
    with pytest.raises(OSError, match="No space"):
        laser_map.run_laser_map(MALAGA, out, progress=False)
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_sim_street_failure_half_way_leaves_no_files(tmp_path):
    from holoscene.sim.street import StreetConfig, generate_street

    def fail(k, frame):
        if k == 1:
            raise OSError(errno.ENOSPC, "No space left on device")

    out = tmp_path / "street"
    with pytest.raises(OSError):
        generate_street(out, StreetConfig(frames=3), progress=False, callback=fail)
    assert not out.exists() and list(tmp_path.iterdir()) == []  # no sim_config.json / calib.txt left


def test_stereo_ground_failure_leaves_no_disparity(tmp_path):
    import cv2

    from holoscene.cli import main

    flat = np.full((60, 80), 128, np.uint8)  # textureless: no valid disparity, so no ground line
    cv2.imwrite(str(tmp_path / "l.png"), flat)
    cv2.imwrite(str(tmp_path / "r.png"), flat)
    out = tmp_path / "d.pfm"
    rc = main(["stereo", str(tmp_path / "l.png"), str(tmp_path / "r.png"), "--out", str(out), "--ground",
               "--focal", "100", "--baseline", "0.1", "--max-disp", "16"])
    assert rc == 2
    assert not out.exists() and not (tmp_path / "d.config.yaml").exists()


@pytest.mark.parametrize("focal", [["--focal", "0", "--baseline", "0.1"], ["--focal", "nan", "--baseline", "0.1"],
                                   ["--focal", "100"], ["--baseline", "-1", "--focal", "100"]])
def test_stereo_ground_calibration_is_checked_before_sgm(tmp_path, monkeypatch, capsys, focal):
    import cv2

    from holoscene.cli import main
    from holoscene.stereo import sgm

    def no_work(*a, **k):
        raise AssertionError("SGM ran before --focal/--baseline were checked")

    monkeypatch.setattr(sgm.SGM, "compute", no_work)  # --focal was checked only after SGM ran
    img = np.random.default_rng(2).integers(0, 255, (60, 80), dtype=np.uint8)
    cv2.imwrite(str(tmp_path / "l.png"), img)
    cv2.imwrite(str(tmp_path / "r.png"), img)
    rc = main(["stereo", str(tmp_path / "l.png"), str(tmp_path / "r.png"), "--out", str(tmp_path / "d.pfm"),
               "--ground", "--max-disp", "16", *focal])
    err = capsys.readouterr().err
    assert rc == 2 and ("--focal" in err or "--baseline" in err) and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["l.png", "r.png"]


@pytest.mark.parametrize("flag,value", [("--fps", "nan"), ("--speed", "nan"), ("--fps", "1e-300"),
                                        ("--speed", "1e308"), ("--fps", "inf")])
def test_sim_street_bad_rate_or_speed_is_usage_error_before_any_output(tmp_path, flag, value):
    from holoscene.cli import main

    out = tmp_path / "street"  # --fps 1e-300 built a street 1e301 m long (a hang); nan left empty folders
    assert main(["sim", "street", "--out", str(out), "--frames", "3", "--no-progress", flag, value]) == 2
    assert list(tmp_path.iterdir()) == []
