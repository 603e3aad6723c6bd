"""KITTI-style stereo calibration (``calib.txt``): ``P2:``/``P3:`` 3x4 projection rows of the rectified left and
right cameras (optional ``baseline:`` and ``focal:`` lines, as holoscene's street simulator writes)."""
from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["StereoCalibration", "read_stereo_calib"]


@dataclass
class StereoCalibration:
    """Rectified pair: focal length (px), principal point (px), baseline (m)."""

    focal: float
    cx: float
    cy: float
    baseline: float

    @property
    def K(self) -> np.ndarray:
        """3x3 intrinsic matrix of the left camera."""
        return np.array([[self.focal, 0.0, self.cx], [0.0, self.focal, self.cy], [0.0, 0.0, 1.0]])


def read_stereo_calib(path: str | os.PathLike) -> StereoCalibration:
    """Read ``calib.txt``; the baseline is ``-P3[0, 3] / P3[0, 0]`` relative to P2 when no ``baseline:`` line is
    given. OSError if unreadable, ValueError naming the file and the key if malformed."""
    p = Path(path)
    try:
        lines = p.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise OSError(f"cannot read calibration {str(p)!r}: {getattr(exc, 'strerror', None) or exc}") from None
    rows: dict[str, np.ndarray] = {}
    for n, line in enumerate(lines, 1):
        if not line.strip() or ":" not in line:
            continue
        key, _, rest = line.partition(":")
        try:
            rows[key.strip()] = np.array([float(v) for v in rest.split()], np.float64)
        except ValueError:
            raise ValueError(f"{p}:{n}: {key.strip()} must be numbers, got {rest.strip()[:60]!r}") from None
    for key in ("P2", "P3"):
        if key not in rows or rows[key].size != 12 or not np.isfinite(rows[key]).all():
            raise ValueError(f"{p}: {key} must be 12 finite numbers (a 3x4 projection)")
    P2, P3 = rows["P2"].reshape(3, 4), rows["P3"].reshape(3, 4)
    focal, cx, cy = P2[0, 0], P2[0, 2], P2[1, 2]
    if not focal > 0:
        raise ValueError(f"{p}: P2 focal length must be > 0, got {focal}")
    if "baseline" in rows and rows["baseline"].size == 1:
        baseline = float(rows["baseline"][0])
    else:
        baseline = (P2[0, 3] - P3[0, 3]) / focal
    if not (math.isfinite(baseline) and baseline > 0):
        raise ValueError(f"{p}: baseline must be finite and > 0, got {baseline}")
    return StereoCalibration(float(focal), float(cx), float(cy), float(baseline))
