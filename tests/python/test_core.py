"""The package imports, exposes its thread control and proves every C++ dependency is linked."""
import pytest

import holoscene


def test_every_cpp_dependency_answers():
    deps = {d["name"]: d for d in holoscene.build_info()}
    for name in ("Eigen", "OpenCV", "OctoMap", "PCL", "AprilTag"):
        assert name in deps, name
        assert deps[name]["call_ok"], deps[name]


def test_thread_count_round_trip():
    before = holoscene.get_num_threads()
    try:
        holoscene.set_num_threads(1)
        assert holoscene.get_num_threads() == 1
        holoscene.set_num_threads(0)
        assert holoscene.get_num_threads() == holoscene.hardware_threads()
    finally:
        holoscene.set_num_threads(before)


def test_thread_count_rejects_non_int():
    with pytest.raises(ValueError, match="n must be an int"):
        holoscene.set_num_threads(1.5)


def test_cli_info_runs(capsys):
    from holoscene.cli import main

    assert main(["info"]) == 0
    assert "OctoMap" in capsys.readouterr().out
