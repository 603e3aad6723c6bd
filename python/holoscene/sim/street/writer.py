"""Writers for the simulated sequences, in the ecosystem's layouts (all outputs atomic).

* KITTI stereo: ``image_2/NNNNNN.png`` (left), ``image_3/NNNNNN.png`` (right), ``disp_gt/NNNNNN.png``
  (16-bit PNG, disparity * 256, 0 = invalid), ``calib.txt`` (``P2:``/``P3:`` 3x4 rows, plus ``baseline:``
  and ``focal:`` lines).
* CARMEN laser logs: :class:`holoscene.io.carmen.CarmenWriter`.
* TUM trajectories: :func:`holoscene.io.tum.write_tum`.
* Per-frame labels: JSON.
"""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Iterable

import cv2
import numpy as np

from ...io.atomic import atomic_write_bytes
from ...io.disparity import KITTI_MAX_DISPARITY
from ...io.disparity import read_kitti_png as read_kitti_disparity  # noqa: F401  (the one KITTI PNG reader)

__all__ = ["write_png", "write_kitti_disparity", "read_kitti_disparity", "write_calib", "write_json"]


def write_png(path: str | os.PathLike, image: np.ndarray) -> None:
    """Write an RGB (H, W, 3) or grey (H, W) uint8 image (or uint16 grey) as PNG, atomically."""
    img = np.asarray(image)
    if img.ndim == 3:
        if img.shape[2] != 3:
            raise ValueError(f"image must have shape (H, W) or (H, W, 3), got {img.shape}")
        img = cv2.cvtColor(img, cv2.COLOR_RGB2BGR)
    ok, buf = cv2.imencode(".png", img, [cv2.IMWRITE_PNG_COMPRESSION, 1])
    if not ok:
        raise OSError(f"could not encode PNG for {path}")
    atomic_write_bytes(path, buf.tobytes())


def write_kitti_disparity(path: str | os.PathLike, disparity: np.ndarray) -> None:
    """KITTI disparity PNG: uint16 round(d * 256), 0 = invalid. NaN, d <= 0 and d >= 65535/256 are invalid
    (unlike :func:`holoscene.io.disparity.write_kitti_png`, which raises on out-of-range values; and PNG
    compression level 1, fast, for the simulator)."""
    d = np.asarray(disparity, dtype=np.float64)
    if d.ndim != 2:
        raise ValueError(f"disparity must have shape (H, W), got {d.shape}")
    valid = np.isfinite(d) & (d > 0) & (d < KITTI_MAX_DISPARITY)
    out = np.zeros(d.shape, np.uint16)
    out[valid] = np.clip(np.round(d[valid] * 256.0), 1, 65535).astype(np.uint16)
    write_png(path, out)


def _row(values: Iterable[float]) -> str:
    return " ".join(f"{v:.12e}" for v in values)


def write_calib(path: str | os.PathLike, K: np.ndarray, baseline: float, extra: dict | None = None) -> None:
    """KITTI-style calib.txt of a rectified pair whose reference frame is the LEFT camera (cam 2):
    ``P2 = K [I | 0]``, ``P3 = K [I | (-baseline, 0, 0)]``, then ``baseline:`` (m) and ``focal:`` (px)
    lines, and one ``key: values`` line per entry of ``extra`` (lists flattened)."""
    K = np.asarray(K, np.float64)
    P2 = np.c_[K, np.zeros(3)]
    P3 = np.c_[K, K @ np.array([-baseline, 0.0, 0.0])]
    lines = [f"P2: {_row(P2.ravel())}", f"P3: {_row(P3.ravel())}", f"baseline: {baseline:.12e}",
             f"focal: {K[0, 0]:.12e}"]
    for key, val in (extra or {}).items():
        lines.append(f"{key}: {_row(np.ravel(val))}")
    atomic_write_bytes(path, ("\n".join(lines) + "\n").encode())


def write_json(path: str | os.PathLike, obj) -> None:
    """Deterministic JSON (sorted keys, one line), atomically."""
    atomic_write_bytes(path, (json.dumps(obj, sort_keys=True, separators=(",", ":")) + "\n").encode())


def ensure_dir(path: str | os.PathLike) -> Path:
    p = Path(path)
    p.mkdir(parents=True, exist_ok=True)
    return p
