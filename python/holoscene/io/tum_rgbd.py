"""TUM RGB-D dataset layout: writer and reader.

Layout (https://cvg.cit.tum.de/data/datasets/rgbd-dataset/file_formats)::

    DIR/rgb/<t>.png          8-bit colour PNG
    DIR/depth/<t>.png        16-bit PNG, depth in metres x ``depth_factor`` (5000), 0 = no measurement
    DIR/rgb.txt              "timestamp filename" lines, '#' comments
    DIR/depth.txt            "timestamp filename"
    DIR/groundtruth.txt      "timestamp tx ty tz qx qy qz qw": T_world_cam (camera optical frame, OpenCV axes)
    DIR/intrinsics.json      {"fx", "fy", "cx", "cy", "width", "height", "depth_factor"} (holoscene addition)

Timestamps are seconds written with 6 decimals; the ``<t>`` in file names is the same string.
"""
from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from ..config import Config, option
from .atomic import atomic_write, atomic_write_bytes
from .images import check_file_decode_budget
from .tum import format_timestamp, matrix_to_tum, read_tum, tum_to_matrix, write_tum

__all__ = [
    "Intrinsics",
    "TumFrame",
    "TumFrameIndex",
    "TumRgbdSequence",
    "TumRgbdWriter",
    "read_tum_rgbd",
    "read_file_list",
    "read_trajectory",
    "write_trajectory",
    "encode_depth",
    "decode_depth",
    "load_depth",
    "load_rgb",
    "matrix_to_tum",
    "tum_to_matrix",
    "format_timestamp",
]

DEPTH_FACTOR = 5000.0


@dataclass
class Intrinsics(Config):
    """Pinhole intrinsics + image size + depth PNG scale (TUM: 5000 = 0.2 mm per unit); ``intrinsics.json``
    holds these keys (``depth_factor`` optional)."""

    fx: float = option(525.0, gt=0)
    fy: float = option(525.0, gt=0)
    cx: float = 319.5
    cy: float = 239.5
    width: int = option(640, gt=0)
    height: int = option(480, gt=0)
    depth_factor: float = option(DEPTH_FACTOR, gt=0)

    @property
    def K(self) -> np.ndarray:
        """3x3 intrinsic matrix."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @classmethod
    def read(cls, path: str | os.PathLike) -> "Intrinsics":
        """``intrinsics.json``: every key but ``depth_factor`` is required (a file that leaves one out is
        wrong, not default)."""
        intr = cls.load(path)
        with open(path, encoding="utf-8") as fh:
            missing = {"fx", "fy", "cx", "cy", "width", "height"} - set(json.load(fh))
        if missing:
            raise ValueError(f"{path}: intrinsics are missing {sorted(missing)}")
        return intr


# ---- poses (TUM lines and quaternions: holoscene.io.tum) -------------------------------------------
def write_trajectory(path: str | os.PathLike, stamps, poses, comment: str = "ground truth T_world_cam") -> None:
    """Write "t tx ty tz qx qy qz qw" lines atomically, after ``# comment`` and the column line."""
    write_tum(path, list(stamps), list(poses), header=comment)


def read_trajectory(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray]:
    """Read a TUM trajectory: (stamps (N,), poses (N, 4, 4))."""
    return read_tum(path)


def read_file_list(path: str | os.PathLike) -> list[tuple[float, str]]:
    """Read rgb.txt / depth.txt: list of (timestamp, relative filename)."""
    out = []
    with open(path, encoding="utf-8", errors="replace") as fh:
        for n, line in enumerate(fh, 1):
            line = line.strip()
            if not line or line.startswith("#"):
                continue
            parts = line.split()
            if len(parts) < 2:
                raise ValueError(f"{path}:{n}: expected 'timestamp filename', got {line!r}")
            try:
                out.append((float(parts[0]), parts[1]))
            except ValueError:
                raise ValueError(f"{path}:{n}: bad timestamp {parts[0]!r}") from None
    return out


# ---- images --------------------------------------------------------------------------------------
def encode_depth(depth_m: np.ndarray, depth_factor: float = DEPTH_FACTOR) -> np.ndarray:
    """float depth in metres (NaN/inf/<=0 invalid) -> uint16 units of 1/depth_factor m (0 = invalid; values
    beyond the uint16 range become 0)."""
    d = np.asarray(depth_m, dtype=np.float64)
    if d.ndim != 2:
        raise ValueError(f"depth must have shape (H, W), got {d.shape}")
    v = np.where(np.isfinite(d) & (d > 0), np.rint(d * depth_factor), 0.0)
    v[v > 65535] = 0
    return v.astype(np.uint16)


def decode_depth(raw: np.ndarray, depth_factor: float = DEPTH_FACTOR) -> np.ndarray:
    """uint16 depth PNG -> float32 metres, NaN where the PNG holds 0."""
    raw = np.asarray(raw)
    if raw.dtype != np.uint16 or raw.ndim != 2:
        raise ValueError(f"depth image must be (H, W) uint16, got {raw.shape} {raw.dtype}")
    d = raw.astype(np.float32) / np.float32(depth_factor)
    d[raw == 0] = np.nan
    return d


def load_depth(path: str | os.PathLike, depth_factor: float = DEPTH_FACTOR) -> np.ndarray:
    """Read a 16-bit depth PNG as float32 metres (NaN = invalid)."""
    check_file_decode_budget(path, f"depth image {str(path)!r}")
    raw = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if raw is None:
        raise OSError(f"cannot read depth image {str(path)!r}")
    return decode_depth(raw, depth_factor)


def load_rgb(path: str | os.PathLike) -> np.ndarray:
    """Read a colour PNG as (H, W, 3) uint8 RGB."""
    check_file_decode_budget(path, f"image {str(path)!r}")
    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise OSError(f"cannot read image {str(path)!r}")
    return np.ascontiguousarray(bgr[:, :, ::-1])


def _png(img: np.ndarray) -> bytes:
    ok, buf = cv2.imencode(".png", img)
    if not ok:
        raise OSError("PNG encoding failed")
    return buf.tobytes()


# ---- writer --------------------------------------------------------------------------------------
class TumRgbdWriter:
    """Writes a sequence frame by frame; ``close()`` (or the context manager) writes the index files.

    >>> with TumRgbdWriter(out, Intrinsics()) as w:
    ...     w.add_frame(t, rgb, depth_m, T_world_cam)
    """

    def __init__(self, directory: str | os.PathLike, intrinsics: Intrinsics) -> None:
        self.dir = Path(directory)
        self.intrinsics = intrinsics
        (self.dir / "rgb").mkdir(parents=True, exist_ok=True)
        (self.dir / "depth").mkdir(parents=True, exist_ok=True)
        self.stamps: list[float] = []
        self.poses: list[np.ndarray] = []
        self._names: list[str] = []

    def add_frame(self, t: float, rgb: np.ndarray, depth_m: np.ndarray, T_world_cam: np.ndarray | None) -> str:
        """Write rgb/<t>.png and depth/<t>.png; returns the timestamp string."""
        h, w = self.intrinsics.height, self.intrinsics.width
        rgb = np.asarray(rgb)
        if rgb.shape != (h, w, 3) or rgb.dtype != np.uint8:
            raise ValueError(f"rgb must be ({h}, {w}, 3) uint8, got {rgb.shape} {rgb.dtype}")
        if np.asarray(depth_m).shape != (h, w):
            raise ValueError(f"depth must be ({h}, {w}), got {np.asarray(depth_m).shape}")
        if self.stamps and t <= self.stamps[-1]:
            raise ValueError(f"timestamps must increase, got {t} after {self.stamps[-1]}")
        name = format_timestamp(t)
        atomic_write_bytes(self.dir / "rgb" / f"{name}.png", _png(np.ascontiguousarray(rgb[:, :, ::-1])))
        atomic_write_bytes(self.dir / "depth" / f"{name}.png",
                           _png(encode_depth(depth_m, self.intrinsics.depth_factor)))
        self.stamps.append(float(t))
        self._names.append(name)
        if T_world_cam is not None:
            self.poses.append(np.asarray(T_world_cam, dtype=float))
        return name

    def close(self) -> None:
        """Write rgb.txt, depth.txt, groundtruth.txt (if poses were given) and intrinsics.json."""
        for kind, title in (("rgb", "color images"), ("depth", "depth maps")):
            lines = [f"# {title}", "# file: 'holoscene'", "# timestamp filename"]
            lines += [f"{n} {kind}/{n}.png" for n in self._names]
            with atomic_write(self.dir / f"{kind}.txt", "w") as fh:
                fh.write("\n".join(lines) + "\n")
        if self.poses:
            if len(self.poses) != len(self.stamps):
                raise ValueError(f"poses were given for {len(self.poses)} of {len(self.stamps)} frames")
            write_trajectory(self.dir / "groundtruth.txt", self.stamps, self.poses)
        with atomic_write(self.dir / "intrinsics.json", "w") as fh:
            json.dump(self.intrinsics.to_dict(), fh, indent=1)

    def __enter__(self) -> "TumRgbdWriter":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()


# ---- reader --------------------------------------------------------------------------------------
@dataclass
class TumFrame:
    """One associated RGB-D frame (rgb and depth timestamps within ``max_dt``), with its pose if known."""

    timestamp: float
    rgb_path: Path
    depth_path: Path
    depth_timestamp: float
    T_world_cam: np.ndarray | None = None


class TumFrameIndex(Sequence):
    """The associated frames of a sequence, each :class:`TumFrame` made when it is asked for (a sequence is
    streamed: a long one keeps per frame only its stamps, its two file names and two indices, about 200 bytes,
    never a list of frame objects with their paths and poses; slices are index views of the same kind)."""

    def __init__(self, directory: Path, stamps: np.ndarray, rgb: list[str], depth_stamps: np.ndarray,
                 depth: list[str], depth_of: np.ndarray, poses: np.ndarray, pose_of: np.ndarray) -> None:
        self.directory, self._t, self._rgb, self._dt, self._depth = directory, stamps, rgb, depth_stamps, depth
        self._depth_of, self._poses, self._pose_of = depth_of, poses, pose_of

    def __len__(self) -> int:
        return len(self._t)

    def __getitem__(self, i):
        if isinstance(i, slice):
            return TumFrameIndex(self.directory, self._t[i], self._rgb[i], self._dt, self._depth, self._depth_of[i],
                                 self._poses, self._pose_of[i])
        i = range(len(self))[i]  # IndexError, negative indices
        j, k = int(self._depth_of[i]), int(self._pose_of[i])
        return TumFrame(float(self._t[i]), self.directory / self._rgb[i], self.directory / self._depth[j],
                        float(self._dt[j]), self._poses[k].copy() if k >= 0 else None)

    @property
    def has_poses(self) -> bool:
        """Every frame has a ground-truth pose."""
        return bool((self._pose_of >= 0).all())


@dataclass
class TumRgbdSequence:
    """A read TUM RGB-D directory; ``frames`` a :class:`TumFrameIndex` (or any sequence of TumFrame)."""

    directory: Path
    intrinsics: Intrinsics
    frames: Sequence[TumFrame] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.frames)

    def rgb(self, i: int) -> np.ndarray:
        """Colour image of frame ``i`` (H, W, 3) uint8 RGB."""
        return load_rgb(self.frames[i].rgb_path)

    def depth(self, i: int) -> np.ndarray:
        """Depth of frame i in metres (float32, NaN = invalid)."""
        return load_depth(self.frames[i].depth_path, self.intrinsics.depth_factor)


def _nearest(stamps: np.ndarray, t: float) -> int:
    i = int(np.searchsorted(stamps, t))
    cands = [j for j in (i - 1, i) if 0 <= j < len(stamps)]
    return min(cands, key=lambda j: abs(stamps[j] - t))


def read_tum_rgbd(directory: str | os.PathLike, max_dt: float = 0.02,
                  intrinsics: Intrinsics | None = None) -> TumRgbdSequence:
    """Read a TUM RGB-D directory, associating each rgb frame with the nearest depth frame (and pose) within
    ``max_dt`` seconds. Intrinsics come from intrinsics.json, else ``intrinsics`` (default: TUM's 525 model)."""
    d = Path(directory)
    for f in ("rgb.txt", "depth.txt"):
        if not (d / f).is_file():
            raise OSError(f"{str(d)!r} is not a TUM RGB-D directory: {f} is missing")
    if (d / "intrinsics.json").is_file():
        intr = Intrinsics.read(d / "intrinsics.json")
    else:
        intr = intrinsics or Intrinsics()
    rgb = read_file_list(d / "rgb.txt")
    depth = read_file_list(d / "depth.txt")
    if not depth:
        raise ValueError(f"{d / 'depth.txt'} lists no frames")
    dstamps = np.array([t for t, _ in depth])
    gt_stamps, gt_poses = (read_trajectory(d / "groundtruth.txt") if (d / "groundtruth.txt").is_file()
                           else (np.zeros(0), np.zeros((0, 4, 4))))
    stamps, names, depth_of, pose_of = [], [], [], []
    for t, name in rgb:
        j = _nearest(dstamps, t)
        if abs(dstamps[j] - t) > max_dt:
            continue
        k = -1
        if len(gt_stamps):
            k = _nearest(gt_stamps, t)
            if abs(gt_stamps[k] - t) > max_dt:
                k = -1
        stamps.append(t)
        names.append(name)
        depth_of.append(j)
        pose_of.append(k)
    frames = TumFrameIndex(d, np.array(stamps, dtype=np.float64), names, dstamps, [n for _, n in depth],
                           np.array(depth_of, dtype=np.int64), np.asarray(gt_poses, dtype=np.float64),
                           np.array(pose_of, dtype=np.int64))
    return TumRgbdSequence(d, intr, frames)
