"""Writing RGB / grey images atomically."""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..io.atomic import atomic_write_bytes


def save_image(path: str | os.PathLike, image: np.ndarray) -> None:
    """Write an HxW or HxWx3 (RGB) uint8 image atomically; the format follows the extension (.png, .jpg...)."""
    import cv2

    img = np.asarray(image)
    if img.dtype != np.uint8:
        raise ValueError(f"image must be uint8, got {img.dtype}")
    if not (img.ndim == 2 or (img.ndim == 3 and img.shape[2] == 3)) or img.size == 0:
        raise ValueError(f"image must have shape (H, W) or (H, W, 3), got {img.shape}")
    ext = Path(path).suffix.lower()
    if not ext:
        raise ValueError(f"path: {str(path)!r} has no extension to choose the image format")
    bgr = img[:, :, ::-1] if img.ndim == 3 else img
    ok, buf = cv2.imencode(ext, np.ascontiguousarray(bgr))
    if not ok:
        raise ValueError(f"path: OpenCV cannot encode images as {ext!r} ({str(path)!r})")
    atomic_write_bytes(path, buf.tobytes())
