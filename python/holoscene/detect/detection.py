"""The one detection type every detector produces and every later stage reads, and its per-frame JSON.

A frame's detections file is a JSON list of records ``{"category", "score", "box": [x0, y0, x1, y1], ...}``
(pixels, x1/y1 exclusive, score in [0, 1]); the optional keys appear only when set: ``source`` (which detector),
``depth`` (m, along the optical axis), ``box3d`` (``{"center": [x, y, z], "size": [l, w, h], "yaw": rad}`` in
the camera frame), ``tag_id`` and ``T_camera_tag`` (4x4, AprilTags). Written with one-space indentation and
the keys in that order, so the same detections give the same bytes.
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

import numpy as np

__all__ = ["Detection", "read_detections", "write_detections", "detections_to_json", "detections_from_json"]


def _finite_box(box: Any, where: str) -> tuple[float, float, float, float]:
    try:
        b = tuple(float(v) for v in box)
    except (TypeError, ValueError):
        raise ValueError(f"{where}box must be 4 numbers [x0, y0, x1, y1], got {box!r}") from None
    if len(b) != 4 or not all(math.isfinite(v) for v in b):
        raise ValueError(f"{where}box must be 4 finite numbers [x0, y0, x1, y1], got {list(box)!r}")
    if b[2] < b[0] or b[3] < b[1]:
        raise ValueError(f"{where}box must have x1 >= x0 and y1 >= y0, got {list(b)}")
    return b


@dataclass
class Detection:
    """One detected object in one image (see the module docstring for the JSON record)."""

    category: str
    score: float
    box: tuple[float, float, float, float]
    source: str = ""
    depth: float | None = None
    box3d: dict | None = None
    tag_id: int | None = None
    T_camera_tag: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if not isinstance(self.category, str) or not self.category:
            raise ValueError(f"category must be a non-empty string, got {self.category!r}")
        if isinstance(self.score, bool) or not isinstance(self.score, (int, float, np.integer, np.floating)):
            raise ValueError(f"score must be a number in [0, 1], got {self.score!r}")
        self.score = float(self.score)
        if not 0.0 <= self.score <= 1.0:
            raise ValueError(f"score must be in [0, 1], got {self.score}")
        self.box = _finite_box(self.box, "")
        if self.depth is not None:
            self.depth = float(self.depth)
            if not (math.isfinite(self.depth) and self.depth > 0):
                raise ValueError(f"depth must be finite and > 0 (or None), got {self.depth}")
        if self.T_camera_tag is not None:
            T = np.asarray(self.T_camera_tag, dtype=np.float64)
            if T.shape != (4, 4) or not np.isfinite(T).all():
                raise ValueError(f"T_camera_tag must be a finite 4x4 matrix, got shape {T.shape}")
            self.T_camera_tag = T
        if self.tag_id is not None:
            if isinstance(self.tag_id, bool) or int(self.tag_id) != self.tag_id:
                raise ValueError(f"tag_id must be an int, got {self.tag_id!r}")
            self.tag_id = int(self.tag_id)

    @property
    def width(self) -> float:
        """Box width (x1 - x0, pixels)."""
        return self.box[2] - self.box[0]

    @property
    def height(self) -> float:
        """Box height (y1 - y0, pixels)."""
        return self.box[3] - self.box[1]

    def to_dict(self) -> dict:
        """The JSON record (score to 6 decimals, box to 3)."""
        d: dict[str, Any] = {"category": self.category, "score": round(self.score, 6),
                             "box": [round(v, 3) for v in self.box]}
        if self.source:
            d["source"] = self.source
        if self.depth is not None:
            d["depth"] = round(self.depth, 4)
        if self.box3d is not None:
            d["box3d"] = self.box3d
        if self.tag_id is not None:
            d["tag_id"] = self.tag_id
        if self.T_camera_tag is not None:
            d["T_camera_tag"] = np.round(self.T_camera_tag, 6).tolist()
        return d

    @classmethod
    def from_dict(cls, d: Any, where: str = "") -> "Detection":
        """A record back; ValueError names the record (``where``) and the key."""
        if not isinstance(d, dict):
            raise ValueError(f"{where}a detection must be an object, got {d!r}")
        unknown = set(d) - {"category", "score", "box", "source", "depth", "box3d", "tag_id", "T_camera_tag"}
        if unknown:
            raise ValueError(f"{where}unknown keys {sorted(unknown)}")
        for k in ("category", "score", "box"):
            if k not in d:
                raise ValueError(f"{where}missing key {k!r}")
        try:
            return cls(category=d["category"], score=d["score"], box=d["box"], source=d.get("source", ""),
                       depth=d.get("depth"), box3d=d.get("box3d"), tag_id=d.get("tag_id"),
                       T_camera_tag=d.get("T_camera_tag"))
        except (ValueError, TypeError) as exc:
            raise ValueError(f"{where}{exc}") from None


def detections_to_json(detections: Iterable[Detection]) -> str:
    """The per-frame file's text: a JSON list, one-space indentation, keys in record order."""
    return json.dumps([d.to_dict() for d in detections], indent=1)


def detections_from_json(text: str, source: str = "detections") -> list[Detection]:
    """Detections from the JSON text of :func:`detections_to_json`; ValueError naming ``source``."""
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{source}: not valid JSON ({exc})") from None
    if not isinstance(data, list):
        raise ValueError(f"{source}: expected a JSON list of detections, got {type(data).__name__}")
    return [Detection.from_dict(r, f"{source}[{i}]: ") for i, r in enumerate(data)]


def write_detections(path: str | os.PathLike, detections: Iterable[Detection]) -> Path:
    """Write a frame's detections file atomically; returns the path."""
    from ..io.atomic import atomic_write_bytes

    p = Path(path)
    atomic_write_bytes(p, detections_to_json(detections).encode("utf-8"))
    return p


def read_detections(path: str | os.PathLike) -> list[Detection]:
    """Read a frame's detections file (OSError if unreadable, ValueError naming the record if malformed)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise OSError(f"cannot read detections {str(p)!r}: {getattr(exc, 'strerror', None) or exc}") from None
    return detections_from_json(text, str(p))
