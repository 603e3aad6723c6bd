"""Argument checks shared by the Python layer (private; every module below the CLI may import it).

Each check returns the validated value or raises ValueError naming the argument and what was received.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["check_memory", "disparity_map", "number"]


def number(value: Any, name: str) -> float:
    """``value`` as a finite float; a bool, a non-number (str, None, array...) or NaN/inf raises."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a number, got {type(value).__name__}")
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {v}")
    return v


def disparity_map(value: Any, name: str = "disparity") -> np.ndarray:
    """A non-empty (H, W) real-valued array as float32 (no copy when it already is); NaN/inf = invalid."""
    arr = np.asarray(value)
    if arr.dtype == np.bool_ or arr.dtype.kind not in "fiu":
        raise ValueError(f"{name} must be a real-valued array, got dtype {arr.dtype}")
    if arr.ndim != 2:
        raise ValueError(f"{name} must have shape (H, W), got {arr.shape}")
    if arr.size == 0:
        raise ValueError(f"{name} must not be empty, got shape {arr.shape}")
    return arr.astype(np.float32, copy=False)


def _human(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if n < 1024 or unit == "PiB":
            return f"{n:.3g} {unit}"
        n /= 1024


def check_memory(what: str, nbytes: float) -> None:
    """The Python side of the process-wide budget of one input-sized allocation (``holoscene.set_memory_limit``,
    the C++ ``check_memory``): ValueError "<what> would need <bytes> bytes ..." when ``nbytes`` is over it.
    Called before allocating; ``what`` names the argument(s) the size comes from. ``nbytes`` may be a float
    (products of sizes cannot wrap) and NaN counts as over."""
    from . import get_memory_limit

    limit = get_memory_limit()
    if not float(nbytes) <= limit:
        raise ValueError(f"{what} would need {float(nbytes):.0f} bytes ({_human(float(nbytes))}), over the memory "
                         f"limit of {_human(limit)} (raise it with holoscene.set_memory_limit, --memory-limit or "
                         "HOLOSCENE_MEMORY_LIMIT)")
