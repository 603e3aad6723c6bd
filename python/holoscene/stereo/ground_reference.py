"""The numpy reference of the ground fit's per-pixel kernels (:mod:`holoscene.stereo.ground` runs the C++ ones
in ``holoscene._core.stereo``). Same signatures as the ``_k_*`` functions there; the tests swap them in and
require identical results."""
from __future__ import annotations

import math

import numpy as np

__all__ = ["max_finite", "v_disparity_sums", "best_ground_line", "count_ground_inliers", "label_ground_pixels"]


def max_finite(disp: np.ndarray) -> float:
    """Largest finite disparity (-inf when none is finite)."""
    finite = np.isfinite(disp)
    return float(disp[finite].max()) if finite.any() else -math.inf


def _slope_consistent(disp: np.ndarray, k: int, slope: float, half_slope: float) -> np.ndarray:
    h = disp.shape[0]
    v = np.arange(h)
    a = np.clip(v - k, 0, h - 1 - 2 * k)
    with np.errstate(invalid="ignore"):
        g = (disp[a + 2 * k] - disp[a]) / np.float32(2 * k)
        return np.abs(g - np.float32(slope)) < np.float32(half_slope)


def v_disparity_sums(disp: np.ndarray, bins: int, k: int = 0, slope: float = 0.0, half_slope: float = 0.0):
    """v-disparity histogram (rows x bins), optionally only over pixels whose k-row slope is road-like."""
    if k > 0:
        disp = np.where(_slope_consistent(disp, k, slope, half_slope), disp, np.float32(np.nan))
    h = disp.shape[0]
    finite = np.isfinite(disp)
    b = np.full(disp.shape, -1, dtype=np.int64)
    b[finite] = np.rint(disp[finite]).astype(np.int64)
    inside = finite & (b >= 0) & (b < bins)
    rows = np.broadcast_to(np.arange(h, dtype=np.int64)[:, None], disp.shape)
    idx = rows[inside] * bins + b[inside]
    counts = np.bincount(idx, minlength=h * bins).reshape(h, bins)
    sums = np.bincount(idx, weights=disp[inside].astype(np.float64), minlength=h * bins).reshape(h, bins)
    return counts.astype(np.int64), sums


def best_ground_line(counts, slopes, intercepts, min_cell, band, violation_weight, min_slope, max_slope,
                     min_support_rows, min_span) -> int:
    """Index of the best-scoring Hough candidate line on the v-disparity counts (-1 when none qualifies)."""
    h, n_bins = counts.shape
    rows = np.arange(h, dtype=np.float64)
    cum = np.zeros((h, n_bins + 1), np.int64)
    np.cumsum(counts, axis=1, out=cum[:, 1:])
    strong_cum = np.zeros((h, n_bins + 1), np.int64)
    np.cumsum(counts >= min_cell, axis=1, out=strong_cum[:, 1:])
    row_idx = np.arange(h)
    best, best_score = -1, 0.0
    for j, (slope, intercept) in enumerate(zip(slopes, intercepts)):
        if not (min_slope <= slope <= max_slope):
            continue
        pred = slope * rows + intercept
        in_range = (pred >= 0) & (pred <= n_bins - 1)
        lo = np.clip(np.ceil(pred - band - 0.5), 0, n_bins).astype(np.int64)
        hi = np.clip(np.floor(pred + band + 0.5) + 1, 0, n_bins).astype(np.int64)
        support = int(np.where(in_range, cum[row_idx, hi] - cum[row_idx, lo], 0).sum())
        strong_rows = np.flatnonzero(in_range & (strong_cum[row_idx, hi] > strong_cum[row_idx, lo]))
        if strong_rows.size < min_support_rows:
            continue
        if slope * float(strong_rows[-1] - strong_rows[0]) < min_span:
            continue
        violation = int(np.where(in_range, cum[row_idx, lo], 0).sum())
        score = support - violation_weight * violation
        if best < 0 or score > best_score:
            best, best_score = j, score
    return best


def count_ground_inliers(disp, slope, intercept, horizon, band) -> tuple[int, int]:
    """(inliers, valid) pixels within ``band`` of the line below the horizon."""
    rows = np.arange(disp.shape[0], dtype=np.float64)
    finite = np.isfinite(disp)
    below_rows = (rows >= horizon)[:, None]
    with np.errstate(invalid="ignore"):
        resid = np.abs(disp.astype(np.float64) - (slope * rows + intercept)[:, None])
    return int((finite & below_rows).sum()), int((finite & below_rows & (resid <= band)).sum())


def label_ground_pixels(disp, slope, intercept, horizon, tolerance) -> np.ndarray:
    """Per-pixel labels (0 unknown, 1 road, 2 obstacle) from the ground line."""
    rows = np.arange(disp.shape[0], dtype=np.float64)
    expected = (slope * rows + intercept)[:, None]
    above = (rows < horizon)[:, None]
    valid = np.isfinite(disp)
    with np.errstate(invalid="ignore"):
        diff = disp.astype(np.float64) - expected
        road = valid & ~above & (np.abs(diff) <= tolerance)
        obstacle = valid & (above | (diff > tolerance))
    labels = np.zeros(disp.shape, np.uint8)
    labels[road] = 1
    labels[obstacle] = 2
    return labels
