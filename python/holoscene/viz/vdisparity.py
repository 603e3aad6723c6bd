"""The v-disparity image (rows = image rows, columns = disparity) with a fitted ground line drawn on it."""
from __future__ import annotations

import numpy as np

__all__ = ["v_disparity_image"]


def v_disparity_image(
    histogram: np.ndarray,
    line: tuple[float, float] | None = None,
    column_scale: int = 4,
    line_color: tuple[int, int, int] = (255, 40, 40),
) -> np.ndarray:
    """Render a v-disparity histogram (H, D) as RGB (H, D * column_scale), log-scaled grey, white = many pixels.

    ``line = (slope, intercept)`` draws ``d = slope * v + intercept`` (e.g. from a ``GroundEstimate``).
    Columns are widened by ``column_scale`` so the narrow disparity axis is readable."""
    import cv2

    hist = np.asarray(histogram)
    if hist.ndim != 2 or hist.size == 0 or hist.dtype.kind not in "iuf":
        raise ValueError(f"histogram must be a non-empty (H, D) array, got {hist.dtype} {hist.shape}")
    if isinstance(column_scale, bool) or not isinstance(column_scale, int) or column_scale < 1:
        raise ValueError(f"column_scale must be an int >= 1, got {column_scale!r}")
    logh = np.log1p(np.maximum(hist.astype(np.float64), 0.0))
    top = logh.max()
    grey = (logh / top * 255.0 + 0.5).astype(np.uint8) if top > 0 else np.zeros(hist.shape, np.uint8)
    grey = np.repeat(grey, column_scale, axis=1)
    rgb = np.ascontiguousarray(np.repeat(grey[:, :, None], 3, axis=2))
    if line is not None:
        slope, intercept = float(line[0]), float(line[1])
        if not (np.isfinite(slope) and np.isfinite(intercept)):
            raise ValueError(f"line must be finite (slope, intercept), got {line!r}")
        h, width = hist.shape[0], rgb.shape[1]
        shift = 4  # sub-pixel drawing precision: 1/16 px
        v0, v1 = 0.0, float(h - 1)
        if slope != 0.0:  # keep only the part of the line inside the image (cv2 needs int32 coordinates)
            va = (-1.0 / column_scale - 0.5 - intercept) / slope
            vb = ((width + 1.0) / column_scale - 0.5 - intercept) / slope
            v0, v1 = max(v0, min(va, vb)), min(v1, max(va, vb))
        elif not -1.0 <= (intercept + 0.5) * column_scale <= width + 1.0:
            v0, v1 = 1.0, 0.0
        if v0 <= v1:
            def px(v: float) -> tuple[int, int]:
                x = ((slope * v + intercept) + 0.5) * column_scale
                return int(round(x * (1 << shift))), int(round(v * (1 << shift)))

            cv2.line(rgb, px(v0), px(v1), line_color, 1, cv2.LINE_AA, shift)
    return rgb
