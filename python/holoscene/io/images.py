"""Reading images of any format OpenCV decodes, as holoscene's arrays: RGB (H, W, 3) or grey (H, W) uint8."""
from __future__ import annotations

import os
from pathlib import Path
from typing import Literal

import numpy as np

__all__ = ["read_image", "check_png", "decoded_size", "check_decode_budget",
           "check_file_decode_budget"]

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


_PNG_CHANNELS = {0: 1, 2: 3, 3: 3, 4: 2, 6: 4}  # colour type -> channels OpenCV decodes (palette -> BGR)
_JPEG_SOF = {0xC0, 0xC1, 0xC2, 0xC3, 0xC5, 0xC6, 0xC7, 0xC9, 0xCA, 0xCB, 0xCD, 0xCE, 0xCF}


def decoded_size(head: bytes) -> tuple[int, int, int] | None:
    """(width, height, bytes per pixel once decoded) from a PNG's IHDR or a JPEG's frame header in the first
    bytes of a file; None for other formats or when the header is not there (the decoder then decides)."""
    if head.startswith(PNG_SIGNATURE) and len(head) >= 26 and head[12:16] == b"IHDR":
        w, h = int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")
        return w, h, _PNG_CHANNELS.get(head[25], 4) * (2 if head[24] == 16 else 1)
    if head.startswith(b"\xff\xd8"):
        pos = 2
        while pos + 9 < len(head) and head[pos] == 0xFF:
            marker, length = head[pos + 1], int.from_bytes(head[pos + 2:pos + 4], "big")
            if marker in _JPEG_SOF:
                h, w = int.from_bytes(head[pos + 5:pos + 7], "big"), int.from_bytes(head[pos + 7:pos + 9], "big")
                return w, h, max(head[pos + 9], 1) if pos + 9 < len(head) else 3
            pos += 2 + length
    return None


def check_decode_budget(head: bytes, name: str) -> None:
    """ValueError naming ``name`` and the bytes when the image a header announces (decoded, plus one copy for
    the channel flip or the depth conversion) is over the memory budget, before OpenCV allocates it."""
    from .._validation import check_memory

    size = decoded_size(head)
    if size is not None:
        w, h, px = size
        check_memory(f"{name}: its header claims {w} x {h} pixels, which decoded", 2.0 * w * h * px)


def check_file_decode_budget(path: str | os.PathLike, name: str) -> None:
    """:func:`check_decode_budget` on the first 64 KiB of a file (a missing file is left to the decoder)."""
    try:
        with open(path, "rb") as fh:
            head = fh.read(65536)
    except OSError:
        return
    check_decode_budget(head, name)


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
        check_png(p.read_bytes(), f"image {str(path)!r}")
    check_file_decode_budget(p, f"image {str(path)!r}")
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
