"""Colour maps for disparity, disparity error and pixel labels (all return RGB uint8)."""
from __future__ import annotations

import numpy as np

__all__ = ["colorize_disparity", "error_map", "label_overlay", "ERROR_BINS"]


def _disp2d(disparity, name: str) -> np.ndarray:
    arr = np.asarray(disparity)
    if arr.ndim != 2 or arr.size == 0 or arr.dtype.kind not in "fiu":
        raise ValueError(f"{name} must be a non-empty real (H, W) array, got {arr.dtype} {arr.shape}")
    return arr.astype(np.float32, copy=False)


def colorize_disparity(
    disparity: np.ndarray,
    min_disparity: float | None = None,
    max_disparity: float | None = None,
    invalid_color: tuple[int, int, int] = (0, 0, 0),
) -> np.ndarray:
    """Map disparity to RGB with OpenCV's TURBO colour map (far = blue, near = red); NaN -> ``invalid_color``.

    The range defaults to the valid disparities' minimum and maximum."""
    import cv2

    disp = _disp2d(disparity, "disparity")
    valid = np.isfinite(disp)
    lo = float(disp[valid].min()) if min_disparity is None and valid.any() else float(min_disparity or 0.0)
    hi = float(disp[valid].max()) if max_disparity is None and valid.any() else float(max_disparity or 1.0)
    if hi <= lo:
        hi = lo + 1.0
    scaled = np.zeros(disp.shape, np.uint8)
    scaled[valid] = np.clip((disp[valid] - lo) / (hi - lo) * 255.0 + 0.5, 0, 255).astype(np.uint8)
    rgb = cv2.applyColorMap(scaled, cv2.COLORMAP_TURBO)[:, :, ::-1].copy()
    rgb[~valid] = invalid_color
    return rgb


#: Error map bins (absolute disparity error in px) and their RGB colours, blue (good) to red (bad), after the
#: KITTI development kit's disparity error image.
ERROR_BINS = (
    (0.0, 0.5, (49, 54, 149)),
    (0.5, 1.0, (69, 117, 180)),
    (1.0, 2.0, (116, 173, 209)),
    (2.0, 4.0, (253, 174, 97)),
    (4.0, 8.0, (244, 109, 67)),
    (8.0, np.inf, (215, 48, 39)),
)


def error_map(
    disparity: np.ndarray,
    ground_truth: np.ndarray,
    missing_color: tuple[int, int, int] = (255, 255, 255),
) -> np.ndarray:
    """RGB image of ``|disparity - ground_truth|`` in the bins of :data:`ERROR_BINS`.

    Pixels without ground truth are black; pixels with ground truth but no estimate get ``missing_color``."""
    disp = _disp2d(disparity, "disparity")
    gt = _disp2d(ground_truth, "ground_truth")
    if disp.shape != gt.shape:
        raise ValueError(f"disparity and ground_truth must have the same shape, got {disp.shape} and {gt.shape}")
    gt_ok = np.isfinite(gt)
    est_ok = np.isfinite(disp)
    err = np.abs(np.where(gt_ok & est_ok, disp - gt, 0.0))
    out = np.zeros(disp.shape + (3,), np.uint8)
    both = gt_ok & est_ok
    for lo, hi, color in ERROR_BINS:
        out[both & (err >= lo) & (err < hi)] = color
    out[gt_ok & ~est_ok] = missing_color
    return out


#: Label colours of :func:`label_overlay` (0 unknown, 1 road, 2 obstacle).
LABEL_COLORS = {1: (0, 200, 0), 2: (220, 30, 30)}


def label_overlay(image: np.ndarray, labels: np.ndarray, alpha: float = 0.45) -> np.ndarray:
    """Blend road (green) and obstacle (red) labels over an RGB or grey uint8 image; label 0 is left as is."""
    img = np.asarray(image)
    lab = np.asarray(labels)
    if img.dtype != np.uint8 or img.ndim not in (2, 3):
        raise ValueError(f"image must be an (H, W) or (H, W, 3) uint8 array, got {img.dtype} {img.shape}")
    if img.ndim == 2:
        img = np.repeat(img[:, :, None], 3, axis=2)
    if lab.shape != img.shape[:2]:
        raise ValueError(f"labels must have shape {img.shape[:2]}, got {lab.shape}")
    if not 0.0 <= alpha <= 1.0:
        raise ValueError(f"alpha must be in [0, 1], got {alpha}")
    out = img.astype(np.float32)
    for value, color in LABEL_COLORS.items():
        m = lab == value
        out[m] = (1.0 - alpha) * out[m] + alpha * np.asarray(color, np.float32)
    return np.clip(out + 0.5, 0, 255).astype(np.uint8)
