"""The benchmarks run against whichever holoscene is importable (the installed package after `make demo`), never a
path into the source tree: issue 14 found them stopping with ImportError when the in-tree build was missing."""
import ast
import os
import subprocess
import sys
from pathlib import Path

import pytest

import holoscene

BENCH = Path(__file__).resolve().parents[2] / "benchmarks"
SCRIPTS = sorted(p for p in BENCH.glob("*.py") if not p.name.startswith("_") and p.name != "batch_runs.py")


def _sys_path_edits(path: Path) -> list[str]:
    """Source of every sys.path.insert/append call in the file."""
    tree = ast.parse(path.read_text(), str(path))
    return [ast.unparse(node) for node in ast.walk(tree)
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
            and node.func.attr in ("insert", "append") and ast.unparse(node.func.value) == "sys.path"]


def test_benchmarks_exist():
    assert len(SCRIPTS) >= 20


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.name)
def test_benchmark_never_puts_the_source_tree_on_sys_path(script):
    bad = [call for call in _sys_path_edits(script) if '"python"' in call or "'python'" in call or "parents[1]" in call]
    assert bad == [], f"{script.name} imports holoscene from the source tree: {bad}"


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.name)
def test_benchmark_imports_the_package_under_test(script, tmp_path):
    """`--help` imports the whole script; PYTHONPATH names only the holoscene under test, cwd is elsewhere."""
    env = {**os.environ, "PYTHONPATH": str(Path(holoscene.__file__).resolve().parents[1]),  # (keeps LD_PRELOAD of
           "HOME": str(tmp_path)}                                                          # a sanitizer run)
    res = subprocess.run([sys.executable, str(script), "--help"], cwd=tmp_path, env=env, capture_output=True,
                         text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    assert "usage" in res.stdout.lower()
