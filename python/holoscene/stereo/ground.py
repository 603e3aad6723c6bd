r"""Ground-plane estimation from a disparity map with the v-disparity method (Labayrade et al., 2002).

The v-disparity image has one row per image row and one column per integer disparity; cell (v, d) counts the
pixels of row v whose disparity rounds to d. A flat road seen by a rectified stereo camera at height ``h`` with
pitch ``theta`` (positive = tilted down toward the road), focal ``f`` (px), baseline ``b`` (m) and principal
row ``cy`` has, in every row v below the horizon,

.. math::  d(v) + d_{offs} = \frac{b}{h}\,\bigl((v - c_y)\cos\theta + f\sin\theta\bigr)

which is a straight line ``d = slope * v + intercept`` in the v-disparity image (``d_offs`` is Middlebury's
principal-point offset ``cx_right - cx_left``, 0 for the usual rectification). Hence

* ``horizon_row = -(intercept + d_offs) / slope`` (the row at infinite distance),
* ``pitch = atan((cy - horizon_row) / f)`` and ``height = b * cos(pitch) / slope``.

Obstacles standing on the road are near-vertical segments (constant disparity over their rows) and every visible
point of a row is at least as close as the road seen in that row, so the road is the dominant *lower envelope*
(smallest disparity) line with positive slope. :func:`estimate_ground` finds candidate lines with OpenCV's Hough
transform on the thresholded v-disparity image, keeps the one with the most support and the fewest cells
below it, and refines it by an iteratively re-weighted (Tukey) least-squares fit of the mean disparity of the
supporting cells. It raises ValueError, naming why, when there is no such line; it never makes one up.
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

from .. import _core
from .._validation import disparity_map
from ..config import Config, ConfigError, option

__all__ = [
    "GroundConfig",
    "GroundEstimate",
    "estimate_ground",
    "v_disparity",
    "u_disparity",
    "UNKNOWN",
    "ROAD",
    "OBSTACLE",
]

#: Pixel labels returned by :meth:`GroundEstimate.label_pixels`.
UNKNOWN, ROAD, OBSTACLE = 0, 1, 2

#: The per-pixel kernels (C++; :mod:`.ground_reference` holds their numpy reference, same signatures).
_K = _core.stereo


# ------------------------------------------------------------------------------------------ histograms
def _bins(disp: np.ndarray, max_disparity: int | None) -> tuple[np.ndarray, np.ndarray, int]:
    """Integer bin (nearest integer) of every pixel, the mask of pixels inside [0, max_disparity], and D."""
    finite = np.isfinite(disp)
    if max_disparity is None:
        max_disparity = int(math.ceil(float(disp[finite].max()))) if finite.any() else 0
        max_disparity = max(max_disparity, 0)
    elif not _is_real(max_disparity) or int(max_disparity) != max_disparity or max_disparity < 0:
        raise ValueError(f"max_disparity must be a non-negative integer, got {max_disparity!r}")
    n_bins = int(max_disparity) + 1
    b = np.full(disp.shape, -1, dtype=np.int64)
    b[finite] = np.rint(disp[finite]).astype(np.int64)
    inside = finite & (b >= 0) & (b < n_bins)
    return b, inside, n_bins


def v_disparity(disparity: np.ndarray, max_disparity: int | None = None) -> np.ndarray:
    """v-disparity histogram, int64 (H, D): cell (v, d) counts the pixels of row v whose disparity rounds to d.

    NaN/inf pixels and disparities outside ``[-0.5, max_disparity + 0.5)`` are ignored; ``D = max_disparity + 1``
    (default: the largest valid disparity, rounded up)."""
    disp = disparity_map(disparity)
    counts, _ = _v_disparity_sums(disp, max_disparity)
    return counts


def _v_disparity_sums(disp: np.ndarray, max_disparity: int | None,
                      top: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(counts int64 (H, D), sums of the binned disparities float64 (H, D)); binning as :func:`_bins`
    (``top``: the map's largest finite disparity when the caller has it)."""
    if max_disparity is None:
        top = _K.max_finite(disp) if top is None else top
        max_disparity = max(int(math.ceil(top)), 0) if top > -math.inf else 0
    elif not _is_real(max_disparity) or int(max_disparity) != max_disparity or max_disparity < 0:
        raise ValueError(f"max_disparity must be a non-negative integer, got {max_disparity!r}")
    if max_disparity >= 1 << 24:
        raise ValueError(f"max_disparity must be < 2^24 for a v-disparity histogram, got {max_disparity}")
    return _K.v_disparity_sums(np.ascontiguousarray(disp), int(max_disparity) + 1)


def u_disparity(disparity: np.ndarray, max_disparity: int | None = None) -> np.ndarray:
    """u-disparity histogram, int64 (D, W): cell (d, u) counts the pixels of column u whose disparity rounds to d.

    Same binning and invalid-pixel rules as :func:`v_disparity`."""
    disp = disparity_map(disparity)
    h, w = disp.shape
    b, inside, n_bins = _bins(disp, max_disparity)
    cols = np.broadcast_to(np.arange(w, dtype=np.int64)[None, :], disp.shape)
    idx = b[inside] * w + cols[inside]
    return np.bincount(idx, minlength=n_bins * w).reshape(n_bins, w).astype(np.int64)


# ------------------------------------------------------------------------------------------ result
@dataclass(frozen=True)
class GroundEstimate:
    """A ground line ``d = slope * v + intercept`` in the v-disparity image (d in px, v = row index).

    ``horizon_row`` is the row at infinite distance (where ``d + doffs = 0``; ``d = 0`` when ``doffs = 0``).
    ``pitch`` (rad, positive = camera tilted down) and ``height`` (m, in the baseline's unit) are set only
    when focal length and baseline were given. ``inlier_fraction`` is the fraction of the valid pixels below
    the horizon whose disparity lies within the final fit band of the line; ``votes`` the Hough accumulator
    count of the chosen line."""

    slope: float
    intercept: float
    horizon_row: float
    inlier_fraction: float
    votes: int
    pitch: float | None = None
    height: float | None = None
    doffs: float = 0.0

    def expected_disparity(self, rows) -> np.ndarray:
        """Road disparity (float64) at the given row indices (scalar or array)."""
        return self.slope * np.asarray(rows, dtype=np.float64) + self.intercept

    def label_pixels(self, disparity: np.ndarray, tolerance: float = 1.0) -> np.ndarray:
        """Label every pixel: 0 unknown/invalid, 1 road, 2 obstacle (uint8, same shape as ``disparity``).

        Below the horizon a valid pixel is road when ``|d - d_road(v)| <= tolerance`` (px), obstacle when
        ``d > d_road(v) + tolerance`` (closer than the road seen in that row), and unknown when it is clearly
        farther than the road (physically impossible for a flat road: a matching error). Valid pixels above the
        horizon are obstacles."""
        disp = disparity_map(disparity)
        if not (_is_real(tolerance) and tolerance >= 0):
            raise ValueError(f"tolerance must be a finite number >= 0, got {tolerance!r}")
        return _K.label_ground_pixels(np.ascontiguousarray(disp), float(self.slope), float(self.intercept),
                                      float(self.horizon_row), float(tolerance))

    def obstacle_map(
        self, disparity: np.ndarray, tolerance: float = 1.0, max_disparity: int | None = None
    ) -> np.ndarray:
        """u-disparity (D, W) of the obstacle pixels only (label 2 of :meth:`label_pixels`)."""
        disp = disparity_map(disparity)
        labels = self.label_pixels(disp, tolerance)
        if max_disparity is None:
            finite = np.isfinite(disp)
            max_disparity = max(int(math.ceil(float(disp[finite].max()))), 0) if finite.any() else 0
        masked = np.where(labels == OBSTACLE, disp, np.float32(np.nan))
        return u_disparity(masked, max_disparity)


@dataclass
class GroundConfig(Config):
    """Parameters of :func:`estimate_ground`."""

    #: Largest disparity binned in the v-disparity image (None: the largest valid disparity).
    max_disparity: int | None = option(None, ge=1)
    #: A v-disparity cell enters the Hough image when it holds at least this fraction of its row's maximum ...
    cell_fraction: float = option(0.25, ge=0, le=1)
    #: ... and at least this many pixels (None: max(3, W / 100)).
    min_cell_count: int | None = option(None, ge=1)
    #: Minimum Hough votes of a candidate line (None: max(10, H / 20)).
    hough_threshold: int | None = option(None, ge=1)
    #: Hough angle resolution (rad).
    theta_resolution: float = option(math.pi / 1800.0, gt=0)
    #: Number of Hough candidates scored.
    max_candidates: int = option(256, ge=1)
    #: Half-width (px) of the band around a candidate line whose cells support it.
    band: float = option(2.0, gt=0)
    #: Weight of the pixels clearly below (farther than) a candidate line in its score.
    violation_weight: float = option(2.0, ge=0)
    #: Accepted slope range (px of disparity per row).
    min_slope: float = option(1e-3, gt=0)
    max_slope: float = option(10.0, gt=0)
    #: A candidate's strong supporting cells (and the refined line's inliers) must span at least this many px of
    #: disparity (None: max(4, 2 * band + 1, D / 10));
    #: this rejects the near-vertical lines of obstacles and far background.
    min_disparity_span: float | None = option(None, ge=0)
    #: A ground line needs supporting cells in at least this many rows.
    min_support_rows: int = option(10, ge=2)
    #: Refit only on pixels whose vertical disparity profile matches the road's slope (rejects obstacle bases).
    slope_filter: bool = True
    #: Iterations of the robust (Tukey) refit.
    refine_iterations: int = option(6, ge=1)
    #: Smallest band (px) of the refit.
    min_band: float = option(0.75, gt=0)

    def check(self) -> None:
        if self.min_slope >= self.max_slope:
            raise ConfigError("min_slope", f"must be < max_slope={self.max_slope}, got {self.min_slope}")


def _is_real(value) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(float(value))


def _tukey(r: np.ndarray, c: float) -> np.ndarray:
    u = r / c
    w = (1.0 - u * u) ** 2
    w[np.abs(u) >= 1.0] = 0.0
    return w


def _slope_filtered_sums(disp: np.ndarray, slope: float, n_bins: int) -> tuple[np.ndarray, np.ndarray]:
    """v-disparity sums of the pixels whose disparity changes along the column like a road of this slope: the
    difference over 2k rows (k chosen so that the road changes by ~4 px, one-sided at the image borders) is
    within half of the road's change, so a constant-disparity (obstacle) profile is rejected."""
    h = disp.shape[0]
    k = int(np.clip(round(2.0 / slope), 1, (h - 1) // 2)) if h >= 3 else 0
    return _K.v_disparity_sums(np.ascontiguousarray(disp), n_bins, k, slope, 0.5 * slope)


def estimate_ground(
    disparity: np.ndarray,
    focal: float | None = None,
    baseline: float | None = None,
    cy: float | None = None,
    *,
    doffs: float = 0.0,
    config: GroundConfig | None = None,
) -> GroundEstimate:
    """Fit the ground line of ``disparity`` (float (H, W), NaN = invalid) in its v-disparity image.

    With ``focal`` (px) and ``baseline`` (m) the camera ``pitch`` and ``height`` are derived (``cy`` defaults
    to the image centre ``(H - 1) / 2``; ``doffs`` is the principal-point offset between the two cameras, e.g.
    Middlebury's, 0 for standard rectification). Raises ValueError when no ground line can be found."""
    cfg = config or GroundConfig()
    disp = disparity_map(disparity)
    h, w = disp.shape
    if (focal is None) != (baseline is None):
        raise ValueError(f"focal and baseline must be given together, got focal={focal!r}, baseline={baseline!r}")
    if focal is not None:
        for name, val in (("focal", focal), ("baseline", baseline)):
            if not (_is_real(val) and val > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {val!r}")
        if cy is None:
            cy = (h - 1) / 2.0
        if not _is_real(cy):
            raise ValueError(f"cy must be a finite number, got {cy!r}")
    if not _is_real(doffs):
        raise ValueError(f"doffs must be a finite number, got {doffs!r}")

    disp = np.ascontiguousarray(disp)
    top = _K.max_finite(disp)
    if top == -math.inf:
        raise ValueError("no ground line: disparity has no valid (finite) pixels")
    counts, sums = _v_disparity_sums(disp, cfg.max_disparity, top)
    n_bins = counts.shape[1]
    if n_bins < 2:
        raise ValueError(f"no ground line: the disparity range is empty (max disparity {n_bins - 1})")

    # Hough image: cells that are strong within their row.
    min_cell = cfg.min_cell_count if cfg.min_cell_count is not None else max(3, w // 100)
    row_max = counts.max(axis=1, keepdims=True)
    binary = ((counts >= np.maximum(min_cell, cfg.cell_fraction * row_max)) & (counts > 0)).astype(np.uint8) * 255
    threshold = cfg.hough_threshold if cfg.hough_threshold is not None else max(10, h // 20)
    if not binary.any():
        raise ValueError("no ground line: no v-disparity cell passes the threshold (too few valid pixels per row)")

    import cv2

    # Lines with positive slope have theta in (pi/2, pi) (slope = -tan(theta)). A line too steep in the image
    # (slope < min_span / H) cannot span min_span px of disparity inside it: those near-vertical lines belong
    # to obstacles and far background and would crowd the candidate list, so they are not searched.
    min_span = (cfg.min_disparity_span if cfg.min_disparity_span is not None
                else max(4.0, 2.0 * cfg.band + 1.0, 0.1 * (n_bins - 1)))
    slope_lo = max(cfg.min_slope, min_span / h)
    if slope_lo > cfg.max_slope:
        raise ValueError(
            f"no ground line: {h} rows cannot hold a ground line spanning {min_span:g} px of disparity with slope "
            f"<= max_slope={cfg.max_slope}"
        )
    lines = cv2.HoughLinesWithAccumulator(
        binary, 1.0, cfg.theta_resolution, int(threshold),
        min_theta=math.pi - math.atan(cfg.max_slope), max_theta=math.pi - math.atan(slope_lo),
    )
    if lines is None or len(lines) == 0:
        raise ValueError(
            f"no ground line: the Hough transform found no line with positive slope and >= {threshold} votes "
            "in the v-disparity image"
        )
    lines = np.asarray(lines, dtype=np.float64).reshape(-1, 3)[: cfg.max_candidates]
    rows = np.arange(h, dtype=np.float64)
    bin_centres = np.arange(n_bins, dtype=np.float64)[None, :]

    # Score every candidate with prefix sums over the disparity axis (O(H) per line): support = pixels in the
    # band, violation = pixels clearly below (farther than) the line; strong rows measure the line's span.
    slopes = [-math.tan(theta) for theta in lines[:, 1].tolist()]
    intercepts = [rho / math.cos(theta) for rho, theta in lines[:, :2].tolist()]
    j = _K.best_ground_line(counts, slopes, intercepts, int(min_cell), float(cfg.band), float(cfg.violation_weight),
                            float(cfg.min_slope), float(cfg.max_slope), int(cfg.min_support_rows), float(min_span))
    best = None if j < 0 else (None, slopes[j], intercepts[j], int(lines[j, 2]))
    if best is None:
        raise ValueError(
            f"no ground line: none of the {min(len(lines), cfg.max_candidates)} Hough lines has a slope in "
            f"[{cfg.min_slope}, {cfg.max_slope}] px per row with support spanning >= {min_span:g} px of disparity "
            f"over >= {cfg.min_support_rows} rows"
        )
    _, slope, intercept, votes = best

    # Robust refit on the supporting cells (mean disparity of each cell, weighted by its pixel count). The
    # cells are rebuilt from the pixels whose vertical disparity profile has the road's slope: near the base of
    # an obstacle its pixels fall inside the band but their disparity is constant over rows (slope 0).
    band = cfg.band
    fit_counts, fit_sums = counts, sums
    for it in range(max(1, cfg.refine_iterations)):
        if cfg.slope_filter and it < 2:
            c2, s2 = _slope_filtered_sums(disp, slope, n_bins)
            if np.count_nonzero(c2.any(axis=1)) >= cfg.min_support_rows:
                fit_counts, fit_sums = c2, s2
        counts_it, sums_it = fit_counts, fit_sums
        pred = (slope * rows + intercept)[:, None]
        in_range = ((pred[:, 0] >= -0.5) & (pred[:, 0] <= n_bins - 0.5))[:, None]
        sel = in_range & (np.abs(bin_centres - pred) <= band + 0.5) & (counts_it > 0)
        vv = np.broadcast_to(rows[:, None], counts_it.shape)[sel]
        n = counts_it[sel].astype(np.float64)
        m = sums_it[sel] / n
        n_rows = int(np.count_nonzero(sel.any(axis=1)))  # distinct rows of vv (row-major selection)
        if n_rows < cfg.min_support_rows:
            raise ValueError(
                f"no ground line: the best candidate is supported by {n_rows} rows, "
                f"fewer than min_support_rows={cfg.min_support_rows}"
            )
        r = m - (slope * vv + intercept)
        sigma = 1.4826 * float(np.median(np.abs(r))) + 1e-3
        wts = n * _tukey(r, max(4.685 * sigma, cfg.min_band))
        inlier_rows = vv[wts > 0]  # ascending (row-major selection)
        if wts.sum() <= 0 or inlier_rows.size == 0 or inlier_rows[0] == inlier_rows[-1]:
            raise ValueError("no ground line: the robust refit has no inliers")
        a = np.stack([vv, np.ones_like(vv)], axis=1)
        sw = np.sqrt(wts)
        (slope, intercept), *_ = np.linalg.lstsq(a * sw[:, None], m * sw, rcond=None)
        slope, intercept = float(slope), float(intercept)
        band = float(np.clip(3.0 * sigma, cfg.min_band, cfg.band))
    if not (math.isfinite(slope) and math.isfinite(intercept) and cfg.min_slope <= slope <= cfg.max_slope):
        raise ValueError(
            f"no ground line: the refined line has slope {slope:.4g} px per row, outside "
            f"[{cfg.min_slope}, {cfg.max_slope}] (a ground plane has disparity growing toward the bottom rows)"
        )
    span = slope * float(inlier_rows[-1] - inlier_rows[0])
    if span < min_span:
        raise ValueError(
            f"no ground line: the refined line's inliers span {span:.2f} px of disparity, less than {min_span:g} "
            "(a near-constant disparity is a fronto-parallel surface, not the ground)"
        )

    horizon = -(intercept + doffs) / slope
    n_below, n_in = _K.count_ground_inliers(disp, slope, intercept, horizon, band)
    inlier_fraction = n_in / n_below if n_below else 0.0

    pitch = height = None
    if focal is not None:
        pitch = math.atan((float(cy) - horizon) / float(focal))
        height = float(baseline) * math.cos(pitch) / slope
    return GroundEstimate(
        slope=slope,
        intercept=intercept,
        horizon_row=float(horizon),
        inlier_fraction=float(inlier_fraction),
        votes=int(votes),
        pitch=pitch,
        height=height,
        doffs=float(doffs),
    )
