"""Reading images of any format OpenCV decodes, as holoscene's arrays: RGB (H, W, 3) or grey (H, W) uint8."""
from __future__ import annotations

import os
from pathlib import Path
from typing import Literal

import numpy as np

__all__ = ["read_image"]


def read_image(path: str | os.PathLike, mode: Literal["rgb", "grey"] = "rgb") -> np.ndarray:
    """The image at ``path`` as C-contiguous uint8: (H, W, 3) RGB or (H, W) grey. OSError naming the path when
    it is missing or not an image OpenCV can decode."""
    import cv2

    if mode not in ("rgb", "grey"):
        raise ValueError(f"mode must be 'rgb' or 'grey', got {mode!r}")
    p = Path(path)
    if not p.is_file():
        raise OSError(f"cannot read image {str(path)!r}: {'a directory' if p.is_dir() else 'no such file'}")
    try:
        img = cv2.imread(str(p), cv2.IMREAD_GRAYSCALE if mode == "grey" else cv2.IMREAD_COLOR)
    except cv2.error as exc:  # e.g. a header claiming more pixels than OpenCV allows
        raise OSError(f"cannot read image {str(path)!r}: {_cv_message(exc)}") from None
    if img is None:
        raise OSError(f"cannot read image {str(path)!r}: not an image OpenCV can decode")
    return np.ascontiguousarray(img if mode == "grey" else img[:, :, ::-1])


def _cv_message(exc: Exception) -> str:
    """The one-line reason of a cv2.error (its text spans several lines with the source location)."""
    lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
    return lines[-1].lstrip("> ").strip() if lines else "OpenCV could not decode it"
