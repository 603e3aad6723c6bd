"""The committed type stubs of holoscene._core match the built extension (stubs that drift mislead users)."""
import filecmp
import subprocess
import sys
from pathlib import Path

import pytest

import holoscene

STUBS = Path(holoscene.__file__).resolve().parent / "_core"


def test_stubs_match_the_extension(tmp_path):
    pytest.importorskip("pybind11_stubgen")
    if not STUBS.is_dir():
        pytest.fail(f"no stubs at {STUBS}: run scripts/gen-stubs.sh")
    subprocess.run([sys.executable, "-m", "pybind11_stubgen", "holoscene._core", "-o", str(tmp_path), "--exit-code"],
                   check=True, capture_output=True)
    fresh = tmp_path / "holoscene" / "_core"
    committed = sorted(p.name for p in STUBS.glob("*.pyi"))
    assert committed == sorted(p.name for p in fresh.glob("*.pyi"))
    _, mismatch, errors = filecmp.cmpfiles(STUBS, fresh, committed, shallow=False)
    assert not mismatch and not errors, f"stale stubs {mismatch + errors}: run scripts/gen-stubs.sh"
