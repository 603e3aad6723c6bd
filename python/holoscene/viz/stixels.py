"""Stixels drawn over an image, coloured by depth (near = red, far = blue)."""
from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["stixel_overlay"]


def stixel_overlay(image: np.ndarray, stixels: Any, alpha: float = 0.5, max_depth: float | None = None,
                   min_depth: float = 0.0) -> np.ndarray:
    """Blend every stixel (columns ``col0..col1``, rows ``top_row..bottom_row``) over an RGB or grey uint8
    image with OpenCV's TURBO colour of its depth (``min_depth`` = red, ``max_depth`` = blue; default: the
    farthest stixel), and mark its base row (the free-space boundary) with a white line. ``stixels`` is a
    :class:`holoscene.detect.stixels.Stixels` (read by attribute: viz imports no algorithm module)."""
    import cv2

    img = np.asarray(image)
    if img.dtype != np.uint8 or not (img.ndim == 2 or (img.ndim == 3 and img.shape[2] == 3)) or img.size == 0:
        raise ValueError(f"image must be an (H, W) or (H, W, 3) uint8 array, got {img.dtype} {img.shape}")
    if img.ndim == 2:
        img = np.repeat(img[:, :, None], 3, axis=2)
    shape = tuple(getattr(stixels, "image_shape", ()))
    if shape != img.shape[:2]:
        raise ValueError(f"stixels must come from an image of shape {img.shape[:2]}, got image_shape {shape or None}")
    if not 0.0 <= alpha <= 1.0:
        raise ValueError(f"alpha must be in [0, 1], got {alpha}")
    out = img.astype(np.float32)
    k = np.flatnonzero(np.asarray(stixels.valid))
    if k.size == 0:
        return img.copy()
    z = np.asarray(stixels.depth, np.float64)[k]
    hi = float(z.max()) if max_depth is None else float(max_depth)
    lo = float(min_depth)
    if not (np.isfinite(hi) and np.isfinite(lo) and hi > lo):
        raise ValueError(f"max_depth must be finite and > min_depth={lo}, got {hi}")
    level = np.clip((hi - z) / (hi - lo) * 255.0 + 0.5, 0, 255).astype(np.uint8)  # near = 255 = red
    colours = cv2.applyColorMap(level[:, None], cv2.COLORMAP_TURBO)[:, 0, ::-1].astype(np.float32)
    h = img.shape[0]
    for i, col in zip(k, colours):
        x0, x1 = int(stixels.col0[i]), int(stixels.col1[i])
        y0, y1 = int(stixels.top_row[i]), int(stixels.bottom_row[i]) + 1
        out[y0:y1, x0:x1] = (1.0 - alpha) * out[y0:y1, x0:x1] + alpha * col
        base = int(stixels.base_row[i])
        if 0 <= base < h:
            out[base, int(stixels.u0[i]):int(stixels.u1[i])] = 255.0
    return np.clip(out + 0.5, 0, 255).astype(np.uint8)
