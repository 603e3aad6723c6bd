"""Detections drawn over their image: one colour per category (stable across runs), box, label and score."""
from __future__ import annotations

import zlib
from typing import Iterable

import cv2
import numpy as np

from ..detect.detection import Detection

__all__ = ["draw_detections", "category_color"]


def category_color(category: str) -> tuple[int, int, int]:
    """A saturated RGB colour that depends only on the category's name."""
    hue = zlib.crc32(category.encode("utf-8")) % 180
    hsv = np.uint8([[[hue, 220, 255]]])
    return tuple(int(v) for v in cv2.cvtColor(hsv, cv2.COLOR_HSV2RGB)[0, 0])


def draw_detections(image: np.ndarray, detections: Iterable[Detection], thickness: int = 2) -> np.ndarray:
    """RGB (H, W, 3) uint8 copy of ``image`` (grey or RGB uint8) with every detection's box and
    ``category score`` (plus ``#tag_id``) drawn on it."""
    img = np.asarray(image)
    if img.dtype != np.uint8 or img.ndim not in (2, 3) or (img.ndim == 3 and img.shape[2] != 3):
        raise ValueError(f"image must be (H, W) or (H, W, 3) uint8, got {img.dtype} {img.shape}")
    out = np.ascontiguousarray(np.repeat(img[:, :, None], 3, axis=2) if img.ndim == 2 else img.copy())
    for d in detections:
        color = category_color(d.category)
        x0, y0, x1, y1 = (int(round(v)) for v in d.box)
        cv2.rectangle(out, (x0, y0), (max(x0, x1 - 1), max(y0, y1 - 1)), color, thickness)
        text = f"{d.category} {d.score:.2f}" + (f" #{d.tag_id}" if d.tag_id is not None else "")
        (tw, th), base = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, 0.45, 1)
        ty = max(y0, th + base + 1)
        cv2.rectangle(out, (x0, ty - th - base - 1), (x0 + tw + 2, ty), color, -1)
        cv2.putText(out, text, (x0 + 1, ty - base), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
    return out
