"""A downstream CMake project finds the installed C++ core with find_package(holoscene) and runs."""
import os
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _run(cmd, **kw):
    proc = subprocess.run(cmd, capture_output=True, text=True, **kw)
    assert proc.returncode == 0, f"{' '.join(map(str, cmd))} failed:\n{proc.stdout}\n{proc.stderr}"
    return proc


@pytest.mark.skipif(shutil.which("cmake") is None, reason="cmake is not installed")
def test_consumer_project_builds_and_runs(tmp_path):
    build = os.environ.get("HOLOSCENE_CPP_BUILD_DIR")
    if not build or not Path(build, "CMakeCache.txt").exists():
        build = tmp_path / "core"
        _run(["cmake", "-S", ROOT, "-B", build, "-DHOLOSCENE_BUILD_TESTS=OFF"])
        _run(["cmake", "--build", build])
    prefix = tmp_path / "prefix"
    _run(["cmake", "--install", build, "--prefix", prefix])
    assert (prefix / "lib" / "cmake" / "holoscene" / "holoscene-config.cmake").exists()
    consumer = tmp_path / "consumer"
    _run(["cmake", "-S", ROOT / "tests" / "consumer", "-B", consumer, f"-DCMAKE_PREFIX_PATH={prefix}"])
    _run(["cmake", "--build", consumer])
    out = _run([consumer / "consumer"]).stdout
    assert "FAIL" not in out
    assert "PCL" in out and "AprilTag" in out
