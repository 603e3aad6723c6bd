"""TUM trajectory files: one pose per line, ``t x y z qx qy qz qw`` (Hamilton quaternion, scalar last).

This module is holoscene's one place for pose <-> TUM conversion and quaternion maths; the TUM RGB-D
layout (:mod:`holoscene.io.tum_rgbd`) and the simulators write and read their trajectories through it.
Timestamps are written with 6 decimals, positions and quaternions with 9.
"""
from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from .atomic import atomic_write

__all__ = ["write_tum", "read_tum", "quaternion_from_matrix", "matrix_from_quaternion", "poses_to_se3",
           "matrix_to_tum", "tum_to_matrix", "format_timestamp", "format_tum_line", "TUM_COLUMNS"]

#: The column comment line TUM tools write above the poses.
TUM_COLUMNS = "timestamp tx ty tz qx qy qz qw"


def quaternion_from_matrix(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (qx, qy, qz, qw) of a 3x3 rotation matrix (qw >= 0)."""
    R = np.asarray(R, dtype=np.float64)
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        q = [(R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, 0.25 * s]
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2]) * 2
        q = [0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s, (R[2, 1] - R[1, 2]) / s]
    elif R[1, 1] > R[2, 2]:
        s = math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2]) * 2
        q = [(R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s, (R[0, 2] - R[2, 0]) / s]
    else:
        s = math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1]) * 2
        q = [(R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s, (R[1, 0] - R[0, 1]) / s]
    q = np.asarray(q)
    q /= np.linalg.norm(q)
    return -q if q[3] < 0 else q


def matrix_from_quaternion(q) -> np.ndarray:
    """3x3 rotation matrix of a quaternion (qx, qy, qz, qw) (normalised first)."""
    q = np.asarray(q, dtype=np.float64)
    q = q / np.max(np.abs(q))  # scaled first: the norm of (1e200, 0, 0, 1e200) overflowed and read as identity
    x, y, z, w = q / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def matrix_to_tum(T: np.ndarray) -> np.ndarray:
    """4x4 rigid transform -> (tx, ty, tz, qx, qy, qz, qw)."""
    T = np.asarray(T, dtype=float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise ValueError(f"pose must be a finite (4, 4) matrix, got shape {T.shape}")
    R = T[:3, :3]
    err = float(np.max(np.abs(R.T @ R - np.eye(3))))
    if err > 1e-6 or np.linalg.det(R) < 0 or np.max(np.abs(T[3] - [0, 0, 0, 1])) > 1e-9:
        # a TUM line holds a rotation only: a non-rigid matrix was written as some other pose
        raise ValueError(f"pose must be rigid (orthonormal rotation with det +1, last row 0 0 0 1), got "
                         f"max |R^T R - I| = {err:.3g}, det = {np.linalg.det(R):.6g}, last row {T[3].tolist()}")
    return np.concatenate([T[:3, 3], quaternion_from_matrix(T[:3, :3])])


def tum_to_matrix(v) -> np.ndarray:
    """(tx, ty, tz, qx, qy, qz, qw) -> 4x4 (the quaternion is normalised)."""
    v = np.asarray(v, dtype=float)
    scale = float(np.max(np.abs(v[3:]))) if v.shape == (7,) else 0.0
    if (v.shape != (7,) or not np.all(np.isfinite(v))
            or scale * np.linalg.norm(v[3:] / (scale or 1.0)) < 1e-9):  # scaled: the norm of 1e200 overflowed
        raise ValueError(f"TUM pose must be 7 finite numbers with a non-zero quaternion, got {v.tolist()}")
    T = np.eye(4)
    T[:3, :3] = matrix_from_quaternion(v[3:])
    T[:3, 3] = v[:3]
    return T


def format_timestamp(t: float) -> str:
    """TUM timestamp text (6 decimals)."""
    if not math.isfinite(t):
        raise ValueError(f"timestamp must be finite, got {t}")
    return f"{t:.6f}"


def format_tum_line(t: float, T: np.ndarray) -> str:
    """One TUM line ``t x y z qx qy qz qw`` (no newline) of the 4x4 pose ``T`` at time ``t``."""
    return format_timestamp(t) + " " + " ".join(f"{x:.9f}" for x in matrix_to_tum(T))


def poses_to_se3(poses) -> np.ndarray:
    """(N, 4, 4) from (N, 3) (x, y, theta), (N, 3, 3) SE(2) or (N, 4, 4) SE(3) poses."""
    P = np.asarray(poses, dtype=np.float64)
    if P.ndim == 2 and P.shape[1] == 3:
        out = np.tile(np.eye(4), (len(P), 1, 1))
        c, s = np.cos(P[:, 2]), np.sin(P[:, 2])
        out[:, 0, 0], out[:, 0, 1], out[:, 1, 0], out[:, 1, 1] = c, -s, s, c
        out[:, 0, 3], out[:, 1, 3] = P[:, 0], P[:, 1]
        return out
    if P.ndim == 3 and P.shape[1:] == (3, 3):
        if len(P) and np.max(np.abs(P[:, 2] - [0, 0, 1])) > 1e-9:
            raise ValueError("poses must be rigid SE(2) matrices with last row 0 0 1")
        out = np.tile(np.eye(4), (len(P), 1, 1))
        out[:, :2, :2] = P[:, :2, :2]
        out[:, :2, 3] = P[:, :2, 2]
        return out
    if P.ndim == 3 and P.shape[1:] == (4, 4):
        return P.copy()
    raise ValueError(f"poses must have shape (N, 3), (N, 3, 3) or (N, 4, 4), got {P.shape}")


def write_tum(path: str | os.PathLike, timestamps, poses, header: str | None = None) -> None:
    """Write a TUM trajectory atomically. ``poses``: (N, 3) (x, y, theta), (N, 3, 3) or (N, 4, 4).

    ``header``: comment text written as ``#`` lines (one per line of the text) followed by the column line
    ``# timestamp tx ty tz qx qy qz qw``; None (default) writes the pose lines only."""
    t = np.asarray(timestamps, dtype=np.float64).reshape(-1)
    T = np.zeros((0, 4, 4)) if len(t) == 0 and np.size(poses) == 0 else poses_to_se3(poses)
    if len(t) != len(T):
        raise ValueError(f"timestamps and poses must have the same length, got {len(t)} and {len(T)}")
    if not np.all(np.isfinite(t)) or not np.all(np.isfinite(T)):
        raise ValueError("timestamps and poses must be finite")
    with atomic_write(path, "w") as fh:
        if header is not None:
            for line in header.splitlines():
                fh.write(f"# {line}\n")
            fh.write(f"# {TUM_COLUMNS}\n")
        for ti, Ti in zip(t, T):
            fh.write(format_tum_line(ti, Ti) + "\n")


def read_tum(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray]:
    """Read a TUM trajectory: (timestamps (N,), poses (N, 4, 4)). ``#`` lines and blank lines are skipped;
    fields may be separated by spaces, tabs or commas (as the TUM tools accept).
    Raises OSError if missing, ValueError (with the path and line number) on a malformed line."""
    p = Path(path)
    if not p.is_file():
        raise OSError(f"path: TUM trajectory {str(p)!r} does not exist or is not a file")
    ts, Ts = [], []
    # errors="replace": a binary file gives a malformed-line error with its line number, not a decode error.
    with open(p, "r", encoding="utf-8", errors="replace") as fh:
        for lineno, line in enumerate(fh, start=1):
            s = line.strip()
            if not s or s.startswith("#"):
                continue
            parts = s.replace(",", " ").split()
            if len(parts) != 8:
                raise ValueError(f"{p}: line {lineno}: TUM pose needs 8 fields (t x y z qx qy qz qw), "
                                 f"got {len(parts)}")
            try:
                v = [float(x) for x in parts]
            except ValueError:
                raise ValueError(f"{p}: line {lineno}: TUM pose fields must be numbers, got {s!r}") from None
            if not math.isfinite(v[0]):
                raise ValueError(f"{p}: line {lineno}: non-finite timestamp")
            try:
                T = tum_to_matrix(v[1:])
            except ValueError:
                raise ValueError(f"{p}: line {lineno}: non-finite values or a zero quaternion") from None
            ts.append(v[0])
            Ts.append(T)
    return np.asarray(ts), np.asarray(Ts).reshape(-1, 4, 4)
