"""Issue 13 regressions: thread counts, integers beyond 32 bits and input-sized allocations give a
ValueError naming the argument (and the bytes needed) instead of a crash, a TypeError or std::bad_alloc."""
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import holoscene
from holoscene.grid import OccupancyGrid
from holoscene.registration import KdTree2D, icp2d
from holoscene.stereo import SGM

ROOT = Path(__file__).resolve().parents[2]
# Subprocesses import the holoscene under test (the in-tree build, or the installed package in `make test`).
ENV = {**os.environ, "PYTHONPATH": str(Path(holoscene.__file__).resolve().parents[1])}


def _cli(*args, **kw):
    return subprocess.run([sys.executable, "-m", "holoscene", *args], capture_output=True, text=True, env=ENV,
                          timeout=300, **kw)


@pytest.fixture
def threads():
    before = holoscene.get_num_threads()
    yield
    holoscene.set_num_threads(before)


@pytest.mark.parametrize("n", [70000, -5, -1, 2**40])
def test_thread_count_out_of_range_is_valueerror(threads, n):
    with pytest.raises(ValueError, match=r"n must be in \[0, 1024\]"):
        holoscene.set_num_threads(n)


def test_largest_thread_count_runs_and_exits_cleanly():
    code = "import holoscene; holoscene.set_num_threads(1024); print(holoscene.get_num_threads())"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=ENV, timeout=120)
    assert r.returncode == 0, r.stderr  # 70000 used to segfault at exit in TBB's teardown
    assert r.stdout.strip() == "1024"


@pytest.mark.parametrize("flag", ["100000", "-5"])
def test_cli_threads_flag_out_of_range_is_usage_error(flag):
    r = _cli("--threads", flag, "info")
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert "--threads must be in [0, 1024]" in r.stderr


@pytest.mark.parametrize("make", [
    lambda: SGM(2**40),
    lambda: SGM(max_disparity=128, p1=2**31),
    lambda: icp2d(np.zeros((3, 2)) + np.arange(3)[:, None], np.zeros((3, 2)) + np.arange(3)[:, None],
                  max_iterations=10**12),
])
def test_int_beyond_32_bits_is_config_error_naming_the_key(make):
    with pytest.raises(ValueError, match="does not fit the C\\+\\+ field"):
        make()


def test_kdtree_int_arguments_beyond_32_bits():
    P = np.random.default_rng(3).normal(size=(50, 2))
    with pytest.raises(ValueError, match="leaf_size must be in"):
        KdTree2D(P, leaf_size=2**40)
    with pytest.raises(ValueError, match="k must be in"):
        KdTree2D(P).knn(P, 2**40)


def test_cli_max_disp_beyond_32_bits(tmp_path):
    r = _cli("stereo", "l.png", "r.png", "--out", str(tmp_path / "d.pfm"), "--max-disp", "20000000000")
    assert r.returncode == 2 and "--max-disp" in r.stderr and "Traceback" not in r.stderr


def test_grid_over_budget_names_cells_and_bytes():
    with pytest.raises(ValueError, match=r"44000 x 44000 cells .* would need 11616000000 bytes .*memory limit"):
        OccupancyGrid(1.0, 44000, 44000)


def test_knn_over_budget_names_bytes():
    P = np.random.default_rng(0).normal(size=(100, 2))
    with pytest.raises(ValueError, match=r"k = 1000000000 .* would need 1600000000000 bytes"):
        KdTree2D(P).knn(P, 10**9)


def test_sgm_cost_volume_over_budget():
    img = np.zeros((1024, 1024), np.uint8)
    with pytest.raises(ValueError, match=r"SGM of 1024 x 1024 pixels x 32128 disparities .* would need"):
        SGM(max_disparity=128, min_disparity=-32000).compute(img, img)


def test_memory_limit_is_a_knob():
    before = holoscene.get_memory_limit()
    try:
        holoscene.set_memory_limit("1M")
        assert holoscene.get_memory_limit() == 2**20
        with pytest.raises(ValueError, match="memory limit of 1 MiB"):
            OccupancyGrid(0.1, 100, 100)  # 1e6 cells x 6 bytes
        holoscene.set_memory_limit(64 * 2**20)
        assert OccupancyGrid(0.1, 100, 100).shape == (1000, 1000)
        with pytest.raises(ValueError, match="limit must be"):
            holoscene.set_memory_limit("lots")
    finally:
        holoscene.set_memory_limit(before)


def test_memory_limit_from_environment():
    code = "import holoscene; print(holoscene.get_memory_limit())"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                       env={**ENV, "HOLOSCENE_MEMORY_LIMIT": "16G"})
    assert r.returncode == 0 and int(r.stdout) == 16 * 2**30


def test_huge_pose_translation_is_rejected_not_two_border_cells():
    g = OccupancyGrid(0.1, 10, 10)
    T = np.eye(3)
    T[0, 2] = 1.8e307
    with pytest.raises(ValueError, match="T_world_sensor translation .* more than 1e15 cells"):
        g.insert_scan(np.array([1.0]), np.array([0.0]), T, 10.0)
    assert not g.log_odds().any()


def _carmen(path, poses):
    from holoscene.io import CarmenWriter

    w = CarmenWriter(params={"robot_front_laser_max": "30"})
    ang = np.linspace(-np.pi / 2, np.pi / 2, 181)
    for i, (x, y) in enumerate(poses):
        w.flaser(np.full(181, 5.0), (x, y, 0.0), (x, y, 0.0), float(i))
    w.save(path)
    return ang


def test_laser_map_corrupt_pose_fails_before_work_and_writes_nothing(tmp_path):
    log = tmp_path / "bad.log"
    _carmen(log, [(0.0, 0.0), (0.1, 0.0), (1500.0, 1500.0), (0.3, 0.0)])
    out = tmp_path / "out"
    r = _cli("laser-map", str(log), "--out", str(out), "--no-progress")
    assert r.returncode == 2, r.stderr
    assert "resolution:" in r.stderr and "bytes" in r.stderr and "odometry poses" in r.stderr
    assert "Traceback" not in r.stderr and not out.exists()


def test_laser_map_tiny_resolution_writes_nothing(tmp_path):
    log = tmp_path / "ok.log"
    _carmen(log, [(0.1 * i, 0.0) for i in range(4)])
    out = tmp_path / "out"
    r = _cli("laser-map", str(log), "--out", str(out), "--no-progress", "--resolution", "0.0002")
    assert r.returncode == 2 and "would need" in r.stderr and not out.exists()
