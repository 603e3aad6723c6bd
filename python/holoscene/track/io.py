"""Tracks JSON, one file per frame::

    {"format": "holoscene.tracks", "version": 1, "frame": k, "timestamp": t, "frame_id": "world",
     "tracks": [{"id", "category", "box": [x0, y0, x1, y1], "position": [x, y], "velocity": [vx, vy],
                 "covariance": 4x4 over (x, y, vx, vy), "age" (s), "hits", "misses", "score", "detection"}]}

Positions and velocities are in the world frame on the ground plane (metres, m/s); ``frame_id`` names the
frame the ego poses came from ("world" for GT poses, "odometry" / "icp" for estimated ones). Written atomically
with sorted keys, so the same tracks give the same bytes.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

from ..io.atomic import atomic_write_bytes
from ..io.jsonfile import read_json
from .tracker import Track

__all__ = ["FORMAT", "VERSION", "tracks_to_dict", "tracks_from_dict", "write_tracks", "read_tracks"]

FORMAT = "holoscene.tracks"
VERSION = 1


def tracks_to_dict(frame: int, timestamp: float, tracks: list[Track], frame_id: str = "world") -> dict:
    """One frame's tracks as the versioned JSON document."""
    return {"format": FORMAT, "version": VERSION, "frame": int(frame), "timestamp": round(float(timestamp), 6),
            "frame_id": frame_id, "tracks": [t.to_dict() for t in tracks]}


def tracks_from_dict(d: dict, source: str = "tracks") -> tuple[int, float, list[Track]]:
    """(frame, timestamp, tracks); ValueError naming ``source`` if it is not a tracks record of a known version."""
    if not isinstance(d, dict) or d.get("format") != FORMAT:
        raise ValueError(f"{source}: not a {FORMAT} record (format {d.get('format') if isinstance(d, dict) else d!r})")
    if d.get("version") != VERSION:
        raise ValueError(f"{source}: version must be {VERSION}, got {d.get('version')!r}")
    rows = d.get("tracks")
    if not isinstance(rows, list):
        raise ValueError(f"{source}: 'tracks' must be a list, got {type(rows).__name__}")
    try:
        return int(d["frame"]), float(d["timestamp"]), [Track.from_dict(r) for r in rows]
    except (KeyError, ValueError) as exc:
        raise ValueError(f"{source}: {exc}") from None


def write_tracks(path: str | os.PathLike, frame: int, timestamp: float, tracks: list[Track],
                 frame_id: str = "world") -> Path:
    """Write one frame's tracks as JSON (atomically); returns the path."""
    p = Path(path)
    text = json.dumps(tracks_to_dict(frame, timestamp, tracks, frame_id), sort_keys=True, indent=1)
    atomic_write_bytes(p, (text + "\n").encode("utf-8"))
    return p


def read_tracks(path: str | os.PathLike) -> tuple[int, float, list[Track]]:
    """Read a tracks file: (frame, timestamp, tracks); ValueError naming the file."""
    p = Path(path)
    return tracks_from_dict(read_json(p, "tracks"), str(p))
