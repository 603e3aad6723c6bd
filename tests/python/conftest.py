"""Shared fixtures: the C++ core installed into a prefix, for the projects that use it through
find_package(holoscene) (tests/consumer, examples/cpp)."""
import os
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def run_ok(cmd, **kw):
    """Run a command; fail the test with its output unless it exits 0."""
    proc = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, **kw)
    assert proc.returncode == 0, f"{' '.join(map(str, cmd))} failed:\n{proc.stdout}\n{proc.stderr}"
    return proc


@pytest.fixture(scope="session")
def installed_core(tmp_path_factory):
    """Install prefix of the C++ core: the build of `make test-cpp` (HOLOSCENE_CPP_BUILD_DIR) when there is one,
    else a build made here; installed once per session with `cmake --install`."""
    if shutil.which("cmake") is None:
        pytest.fail("cmake is not installed (scripts/install-deps.sh installs it)")
    build = os.environ.get("HOLOSCENE_CPP_BUILD_DIR")
    if not build or not Path(build, "CMakeCache.txt").exists():
        build = tmp_path_factory.mktemp("core")
        run_ok(["cmake", "-S", ROOT, "-B", build, "-DHOLOSCENE_BUILD_TESTS=OFF"])
        run_ok(["cmake", "--build", build])
    prefix = tmp_path_factory.mktemp("prefix")
    run_ok(["cmake", "--install", build, "--prefix", prefix])
    return prefix
