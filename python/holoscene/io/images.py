"""Reading images of any format OpenCV decodes, as holoscene's arrays: RGB (H, W, 3) or grey (H, W) uint8."""
from __future__ import annotations

import os
from pathlib import Path
from typing import Literal

import numpy as np

__all__ = ["read_image", "check_png"]

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def check_png(data: bytes, name: str) -> tuple[int, int]:
    """(width, height) of a PNG after checking its chunk structure, before OpenCV sees it: OpenCV's decoder
    spent a minute and 4 GB on 20 bytes whose first chunk claimed 4 GB. IHDR must come first (13 bytes),
    every chunk must fit in the file, and IEND must end it; OSError naming ``name`` otherwise."""
    if not data.startswith(PNG_SIGNATURE):
        raise OSError(f"{name} is not a PNG file")
    pos, first, size = 8, True, (0, 0)
    while True:
        if pos + 12 > len(data):
            raise OSError(f"{name}: PNG ends inside a chunk header at byte {pos} (torn file)")
        length, kind = int.from_bytes(data[pos:pos + 4], "big"), data[pos + 4:pos + 8]
        if length > len(data) - pos - 12:
            raise OSError(f"{name}: PNG chunk {kind!r} at byte {pos} claims {length} bytes, the file has "
                          f"{len(data) - pos - 12} left (torn or corrupt file)")
        if first:
            if kind != b"IHDR" or length != 13:
                raise OSError(f"{name}: PNG must start with a 13-byte IHDR chunk, got {kind!r} of {length} bytes")
            size = (int.from_bytes(data[pos + 8:pos + 12], "big"), int.from_bytes(data[pos + 12:pos + 16], "big"))
            first = False
        pos += 12 + length
        if kind == b"IEND":
            return size


def read_image(path: str | os.PathLike, mode: Literal["rgb", "grey"] = "rgb") -> np.ndarray:
    """The image at ``path`` as C-contiguous uint8: (H, W, 3) RGB or (H, W) grey. OSError naming the path when
    it is missing or not an image OpenCV can decode."""
    import cv2

    if mode not in ("rgb", "grey"):
        raise ValueError(f"mode must be 'rgb' or 'grey', got {mode!r}")
    p = Path(path)
    if not p.is_file():
        raise OSError(f"cannot read image {str(path)!r}: {'a directory' if p.is_dir() else 'no such file'}")
    with open(p, "rb") as fh:
        head = fh.read(8)
    if head == PNG_SIGNATURE:
        w, h = check_png(p.read_bytes(), f"image {str(path)!r}")
        from .. import get_memory_limit

        if w * h * 4 > get_memory_limit():  # decoded RGB + the RGB flip, before OpenCV allocates it
            raise ValueError(f"image {str(path)!r}: PNG header claims {w} x {h} pixels, which would need "
                             f"{w * h * 4} bytes, over the memory limit of {get_memory_limit()} bytes")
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
