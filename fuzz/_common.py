"""Shared pieces of the fuzz harnesses (one ``fuzz_<target>.py`` per parser or kernel entry).

A harness defines ``test_one_input(data: bytes)`` that feeds ``data`` to one entry point. The contract it
checks is holoscene's error rule: bad input may raise ValueError or OSError, nothing else; any other
exception, a crash of the interpreter, a hang (``-timeout``) or runaway memory (``-rss_limit_mb``) is a
finding. ``python fuzz/fuzz_<target>.py CORPUS_DIR [libFuzzer flags]`` runs it under atheris (coverage of
holoscene's Python code; the C++ entry points are reached through it); ``fuzz/run.py`` runs them all.
"""
from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path
from typing import Callable

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT / "python") not in sys.path:
    sys.path.insert(0, str(ROOT / "python"))

ALLOWED = (ValueError, OSError)  #: what bad input may raise
os.environ.setdefault("HOLOSCENE_MEMORY_LIMIT", "1G")  # well under -rss_limit_mb: a missing budget check is found

_TMP = Path(tempfile.mkdtemp(prefix="holoscene-fuzz-"))

if os.environ.get("HOLOSCENE_FUZZING") == "1":  # set by run.py: instrument holoscene's modules (only them:
    import atheris                               # instrumenting numpy too made start-up take a minute)

    atheris.instrument_imports(include=["holoscene"]).__enter__()  # stays on: lazy imports are covered too


def scratch(name: str) -> Path:
    """A per-process scratch path (reused by every input: no file-system growth)."""
    return _TMP / name


def feed_file(data: bytes, name: str, reader: Callable[[Path], object]) -> object | None:
    """Write ``data`` to a scratch file called ``name`` and read it; ValueError/OSError count as rejected."""
    p = scratch(name)
    p.write_bytes(data)
    try:
        return reader(p)
    except ALLOWED:
        return None


def rejected(call: Callable[[], object]) -> object | None:
    """Run ``call``; ValueError/OSError (a clean rejection) give None, anything else propagates."""
    try:
        return call()
    except ALLOWED:
        return None


def floats(fdp, n: int, lo: float = -1e3, hi: float = 1e3, special: float = 0.05) -> list[float]:
    """``n`` floats, mostly in [lo, hi] with a ``special`` share of NaN, +-inf, 0, huge and tiny values."""
    out = []
    specials = (float("nan"), float("inf"), -float("inf"), 0.0, -0.0, 1e308, -1e308, 5e-324, 1e15)
    for _ in range(n):
        if fdp.ConsumeProbability() < special:
            out.append(specials[fdp.ConsumeIntInRange(0, len(specials) - 1)])
        else:
            out.append(fdp.ConsumeFloatInRange(lo, hi))
    return out


def main(test_one_input: Callable[[bytes], None]) -> None:
    """Run ``test_one_input`` under atheris with the libFuzzer flags of the command line."""
    import atheris

    atheris.Setup(sys.argv, test_one_input)
    atheris.Fuzz()
