"""SE(2) helpers shared by the registration module (ICP, laser odometry): building and reading 3x3 poses,
and the argument checks of point arrays and poses."""
from __future__ import annotations

import math

import numpy as np

__all__ = ["se2", "se2_params", "as_points", "as_se2", "check_rigid"]


def se2(x: float, y: float, theta: float) -> np.ndarray:
    """3x3 homogeneous SE(2) matrix of a translation (x, y) and rotation theta (rad)."""
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s, x], [s, c, y], [0.0, 0.0, 1.0]])


def se2_params(T: np.ndarray) -> tuple[float, float, float]:
    """(x, y, theta) of a 3x3 SE(2) matrix."""
    T = np.asarray(T, dtype=np.float64)
    return float(T[0, 2]), float(T[1, 2]), math.atan2(T[1, 0], T[0, 0])


def as_points(a, name: str, check_finite: bool = True) -> np.ndarray:
    """``a`` as a float64 (N, 2) array; ValueError naming ``name`` otherwise (or non-finite)."""
    try:
        arr = np.asarray(a, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be an (N, 2) array of numbers: {exc}") from None
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"{name} must have shape (N, 2), got {arr.shape}")
    if arr.shape[0] == 0:
        raise ValueError(f"{name} must not be empty, got shape {arr.shape}")
    if check_finite and not np.isfinite(arr).all():
        bad = int(np.flatnonzero(~np.all(np.isfinite(arr), axis=1))[0])
        raise ValueError(f"{name} must be finite, got NaN/inf at row {bad}")
    return arr if arr.flags.c_contiguous else np.ascontiguousarray(arr)


def as_se2(T, name: str) -> np.ndarray:
    """Shape check here; the C++ side checks finiteness and rigidity (ValueError naming ``name``)."""
    arr = np.asarray(T, dtype=np.float64)
    if arr.shape != (3, 3):
        raise ValueError(f"{name} must be a 3x3 SE(2) matrix, got shape {arr.shape}")
    return arr if arr.flags.c_contiguous else np.ascontiguousarray(arr)


def check_rigid(arr: np.ndarray, name: str) -> np.ndarray:
    """``arr`` if it is a finite rigid 3x3 SE(2) matrix; ValueError naming ``name`` otherwise."""
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite, got NaN/inf entries")
    R = arr[:2, :2]
    det = R[0, 0] * R[1, 1] - R[0, 1] * R[1, 0]
    if (np.abs(R.T @ R - np.eye(2)).max() > 1e-6 or abs(det - 1.0) > 1e-6
            or np.abs(arr[2] - [0.0, 0.0, 1.0]).max() > 1e-6):
        raise ValueError(f"{name} must be a rigid SE(2) transform (orthonormal rotation, det +1, last row 0 0 1), "
                         f"got {arr.tolist()}")
    return arr
