"""Disparity maps on disk, in the ecosystem's two formats (chosen by the file extension):

* Middlebury PFM (``.pfm``): header ``Pf`` / ``width height`` / ``scale`` (negative = little endian), then
  float32 rows stored bottom-to-top. ``inf`` (Middlebury's marker) and NaN mean invalid; both read as NaN,
  and NaN is written as ``inf`` as Middlebury does.
* KITTI 16-bit PNG (``.png``): ``uint16 = round(disparity * 256)``, 0 = invalid. Disparities below 0 or above
  65535/256 (~255.996) cannot be stored and raise ValueError. A valid disparity that would round to 0 is
  stored as 1 (1/256 px) so it stays valid.

In memory a disparity map is float32 (H, W) with NaN = invalid (holoscene's convention). Writes are atomic.
Unreadable, missing or torn files raise OSError; an unknown extension or content that is not a disparity
map raises ValueError; both name the path.
"""
from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np

from .._validation import disparity_map
from .atomic import atomic_write_bytes

__all__ = [
    "disparity_format",
    "read_disparity",
    "write_disparity",
    "read_pfm",
    "write_pfm",
    "read_kitti_png",
    "write_kitti_png",
    "KITTI_MAX_DISPARITY",
]

#: Largest disparity a KITTI 16-bit PNG can hold (65535 / 256).
KITTI_MAX_DISPARITY = 65535.0 / 256.0

_PFM_HEADER = re.compile(rb"\A(P[fF])\s+(\d+)\s+(\d+)\s+(\S+)\s")


def disparity_format(path: str | os.PathLike) -> str:
    """``"pfm"`` or ``"png"`` from the extension of ``path``; ValueError naming the path otherwise."""
    ext = Path(path).suffix.lower()
    if ext == ".pfm":
        return "pfm"
    if ext == ".png":
        return "png"
    raise ValueError(
        f"path: unknown disparity file extension {Path(path).suffix!r} in {str(path)!r} "
        "(use .pfm for Middlebury PFM or .png for KITTI 16-bit PNG)"
    )


def read_disparity(path: str | os.PathLike) -> np.ndarray:
    """Read a disparity map (``.pfm`` or KITTI ``.png``) as float32 (H, W) with NaN = invalid."""
    fmt = disparity_format(path)
    return read_pfm(path) if fmt == "pfm" else read_kitti_png(path)


def write_disparity(path: str | os.PathLike, disparity: np.ndarray) -> None:
    """Write ``disparity`` (float (H, W), NaN = invalid) atomically, format chosen by the extension."""
    fmt = disparity_format(path)
    if fmt == "pfm":
        write_pfm(path, disparity)
    else:
        write_kitti_png(path, disparity)


def _read_bytes(path: str | os.PathLike) -> bytes:
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"disparity file {str(path)!r} does not exist")
    if p.is_dir():
        raise IsADirectoryError(f"disparity file {str(path)!r} is a directory")
    try:
        return p.read_bytes()
    except OSError as exc:
        raise OSError(f"cannot read disparity file {str(path)!r}: {exc.strerror or exc}") from exc


# ---------------------------------------------------------------------------------------------- PFM
def read_pfm(path: str | os.PathLike) -> np.ndarray:
    """Read a single-channel Middlebury PFM as float32 (H, W), top row first; inf/NaN -> NaN."""
    data = _read_bytes(path)
    m = _PFM_HEADER.match(data[:256])
    if m is None:
        if not data.startswith((b"Pf", b"PF")):
            raise OSError(f"{str(path)!r} is not a PFM file (no 'Pf' header)")
        raise OSError(f"{str(path)!r}: torn or malformed PFM header")
    magic, width, height = m.group(1), int(m.group(2)), int(m.group(3))
    if magic == b"PF":
        raise ValueError(f"{str(path)!r} is a 3-channel PFM ('PF'); a disparity map is single-channel 'Pf'")
    try:
        scale = float(m.group(4))
    except ValueError:
        raise OSError(f"{str(path)!r}: PFM scale {m.group(4).decode(errors='replace')!r} is not a number") from None
    if scale == 0.0 or not np.isfinite(scale):
        raise OSError(f"{str(path)!r}: PFM scale must be a non-zero finite number, got {scale}")
    if width == 0 or height == 0:
        raise ValueError(f"{str(path)!r}: PFM has an empty image ({width}x{height})")
    expected = width * height * 4
    payload = memoryview(data)[m.end():]
    if len(payload) != expected:
        raise OSError(
            f"{str(path)!r}: PFM {width}x{height} needs {expected} bytes of pixels, "
            f"file has {len(payload)} (torn or corrupt file)"
        )
    dtype = np.dtype("<f4") if scale < 0 else np.dtype(">f4")
    img = np.frombuffer(payload, dtype=dtype).reshape(height, width)[::-1]
    out = np.array(img, dtype=np.float32)  # a copy: a one-row view of the (read-only) file bytes needs no
    out[~np.isfinite(out)] = np.nan        # conversion, and ascontiguousarray then returned the view itself
    return out


def write_pfm(path: str | os.PathLike, disparity: np.ndarray, little_endian: bool = True) -> None:
    """Write a single-channel Middlebury PFM atomically; invalid (NaN/inf) pixels are stored as ``inf``."""
    arr = disparity_map(disparity)
    arr = np.where(np.isfinite(arr), arr, np.float32(np.inf)).astype(np.float32)
    h, w = arr.shape
    dtype = np.dtype("<f4") if little_endian else np.dtype(">f4")
    header = f"Pf\n{w} {h}\n{-1.0 if little_endian else 1.0}\n".encode("ascii")
    atomic_write_bytes(path, header + np.ascontiguousarray(arr[::-1], dtype=dtype).tobytes())


# ------------------------------------------------------------------------------------------ KITTI PNG
def read_kitti_png(path: str | os.PathLike) -> np.ndarray:
    """Read a KITTI 16-bit disparity PNG as float32 (H, W) = value / 256, NaN where the value is 0."""
    import cv2

    data = _read_bytes(path)
    from .images import check_png

    w, h = check_png(data, repr(str(path)))  # chunk structure first: OpenCV choked on bogus chunk lengths
    need = w * h * (2 + 4 + 1)  # uint16 image + float32 disparity + mask, before OpenCV allocates them
    from .. import get_memory_limit

    if need > get_memory_limit():
        raise ValueError(f"{str(path)!r}: PNG header claims {w} x {h} pixels, which would need {need} bytes, "
                         f"over the memory limit of {get_memory_limit()} bytes (holoscene.set_memory_limit)")
    try:
        img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    except cv2.error as exc:  # a header claiming more pixels than OpenCV allows, and other decoder errors
        from .images import _cv_message

        raise OSError(f"{str(path)!r}: cannot decode PNG: {_cv_message(exc)}") from None
    if img is None:
        raise OSError(f"{str(path)!r}: cannot decode PNG (corrupt file)")
    if img.dtype != np.uint16:
        raise ValueError(f"{str(path)!r}: a KITTI disparity PNG must be 16-bit (uint16), got {img.dtype}")
    if img.ndim != 2:
        raise ValueError(f"{str(path)!r}: a KITTI disparity PNG must be single-channel, got shape {img.shape}")
    out = img.astype(np.float32) / np.float32(256.0)
    out[img == 0] = np.nan
    return out


def write_kitti_png(path: str | os.PathLike, disparity: np.ndarray) -> None:
    """Write a KITTI 16-bit disparity PNG atomically (NaN/inf -> 0 = invalid)."""
    import cv2

    arr = disparity_map(disparity)
    valid = np.isfinite(arr)
    if valid.any():
        lo, hi = float(arr[valid].min()), float(arr[valid].max())
        if lo < 0.0:
            raise ValueError(f"disparity: KITTI PNG cannot store negative disparities, got minimum {lo}")
        if hi > KITTI_MAX_DISPARITY:
            raise ValueError(
                f"disparity: KITTI PNG stores at most {KITTI_MAX_DISPARITY:.4f} px, got maximum {hi}"
            )
    q = np.zeros(arr.shape, np.uint16)
    q[valid] = np.clip(np.rint(arr[valid].astype(np.float64) * 256.0), 1, 65535).astype(np.uint16)
    ok, buf = cv2.imencode(".png", q)
    if not ok:  # pragma: no cover - OpenCV always encodes uint16 PNG
        raise OSError(f"cannot encode {str(path)!r} as PNG")
    atomic_write_bytes(path, buf.tobytes())
