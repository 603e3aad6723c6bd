"""A downstream CMake project finds the installed C++ core with find_package(holoscene) and runs."""
from conftest import ROOT, run_ok


def test_consumer_project_builds_and_runs(installed_core, tmp_path):
    prefix = installed_core
    assert (prefix / "lib" / "cmake" / "holoscene" / "holoscene-config.cmake").exists()
    consumer = tmp_path / "consumer"
    run_ok(["cmake", "-S", ROOT / "tests" / "consumer", "-B", consumer, f"-DCMAKE_PREFIX_PATH={prefix}"])
    run_ok(["cmake", "--build", consumer])
    out = run_ok([consumer / "consumer"]).stdout
    assert "FAIL" not in out
    assert "PCL" in out and "AprilTag" in out
