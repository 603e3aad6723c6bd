"""Argument checks shared by the Python layer (private; every module below the CLI may import it).

Each check returns the validated value or raises ValueError naming the argument and what was received.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["disparity_map", "number"]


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
