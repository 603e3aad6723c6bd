"""Shared fixtures: the C++ core installed into a prefix, for the projects that use it through
find_package(holoscene) (tests/consumer, examples/cpp), and Dask scheduler/worker processes (batch tests)."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

import holoscene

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


@pytest.fixture
def dask_processes(tmp_path):
    """Address of a Dask scheduler with one single-threaded worker, started as separate `dask scheduler` /
    `dask worker` processes on localhost (they import the holoscene under test); both are ended afterwards."""
    pytest.importorskip("distributed")
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(Path(holoscene.__file__).resolve().parents[1]),  # the holoscene under test
                                         env.get("PYTHONPATH", "")])
    sfile = tmp_path / "scheduler.json"
    dask = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
    procs = [subprocess.Popen(dask + ["--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                                      "--scheduler-file", str(sfile)], env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        for _ in range(300):
            if sfile.exists() and sfile.stat().st_size:
                break
            time.sleep(0.1)
        address = json.loads(sfile.read_text())["address"]
        procs.append(subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads",
                                       "1", "--nworkers", "1", "--no-dashboard"], env=env,
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        from distributed import Client

        with Client(address, timeout="30s") as c:
            c.wait_for_workers(1, timeout=60)
        yield address
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
