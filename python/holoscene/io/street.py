"""Street sequences (stereo + laser) for the ADAS pipeline, from the street simulator's folder layout or a ROS bag.

The folder (``holoscene sim street``, KITTI-like): ``image_2/`` and ``image_3/`` PNGs (left, right),
``calib.txt`` (``P2``/``P3``, ``baseline``, ``T_base_cam2``: the left camera on the vehicle), CARMEN
``laser.carmen.log``, ``times.txt`` (frame stamps; default 0, 1, 2, ...), and, for the evaluation only,
``labels/NNNNNN.json``, ``occupancy_gt.npz`` and ``poses.tum``. :func:`open_street` also takes a bag
(:class:`holoscene.io.rosbag.street.StreetBag`); both give the interface of :class:`StreetFolder`:
``calibration`` (focal, cx, cy, baseline, x_cam), ``laser`` (a CarmenLog), ``image_size``, ``len()``,
``frames(max_frames)`` (StreetFrame: name, timestamp, RGB left/right, labels or None), ``has_labels()``, the
left camera's ``K`` and ``T_base_cam`` (4x4 in the vehicle frame, None when unknown) and ``ground_truth`` (the
folder with the simulator's ground truth, None for a bag).
"""
from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["StreetFrame", "StreetFolder", "open_street"]


@dataclass
class StreetFrame:
    """One stereo frame of a street input: name, timestamp, the RGB pair and (folder only) the labels."""
    name: str  #: output name (``NNNNNN``: the image stem in a folder, the pair index in a bag)
    timestamp: float
    left: np.ndarray = field(repr=False)  #: (H, W, 3) uint8 RGB
    right: np.ndarray = field(repr=False)
    labels: dict | None = field(default=None, repr=False)  #: the simulator's labels (folder only)


def _need(path: Path, what: str) -> Path:
    if not path.exists():
        raise OSError(f"seq_dir: {what} {str(path)!r} does not exist (is this a `holoscene sim street` sequence?)")
    return path


class StreetFolder:
    """A street sequence folder (module doc). OSError naming the missing file."""

    def __init__(self, seq_dir: str | os.PathLike) -> None:
        from .carmen import read_carmen
        from .images import read_image
        from .kitti import read_stereo_calib

        seq = Path(seq_dir)
        if not seq.is_dir():
            raise OSError(f"seq_dir: {str(seq)!r} is not a directory")
        self.directory = self.ground_truth = seq
        path = _need(seq / "calib.txt", "calibration file")
        c = read_stereo_calib(path)
        self.K, self.T_base_cam = c.K, None
        for line in path.read_text().splitlines():
            if line.startswith("T_base_cam2:"):
                vals = np.array([float(v) for v in line.split(":", 1)[1].split()])
                if vals.size != 12:
                    raise ValueError(f"seq_dir: {path}: T_base_cam2 must be 12 numbers, got {vals.size}")
                self.T_base_cam = np.vstack([vals.reshape(3, 4), [0.0, 0.0, 0.0, 1.0]])
        x_cam = float(self.T_base_cam[0, 3]) if self.T_base_cam is not None else 0.0  # left camera's x on the vehicle
        self.calibration = {"focal": c.focal, "cx": c.cx, "cy": c.cy, "baseline": c.baseline, "x_cam": x_cam}
        left = _need(seq / "image_2", "left image folder")
        _need(seq / "image_3", "right image folder")
        self.names = sorted(p.stem for p in left.glob("*.png"))
        if not self.names:
            raise OSError(f"seq_dir: {str(left)!r} holds no PNG images")
        for n in self.names:
            _need(seq / "image_3" / f"{n}.png", "right image")
        self.stamps = self._times(len(self.names))
        self.laser = read_carmen(_need(seq / "laser.carmen.log", "CARMEN laser log"))
        if not self.laser.scans:
            raise ValueError(f"seq_dir: {seq / 'laser.carmen.log'} has no FLASER scans")
        h, w = read_image(left / f"{self.names[0]}.png", "grey").shape
        self.image_size = (w, h)

    def _times(self, n: int) -> np.ndarray:
        p = self.directory / "times.txt"
        if not p.exists():
            return np.arange(n, dtype=np.float64)
        t = np.loadtxt(p, ndmin=1)
        if len(t) < n:
            raise ValueError(f"seq_dir: times.txt has {len(t)} timestamps for {n} frames")
        return t[:n]

    def __len__(self) -> int:
        return len(self.names)

    def frames(self, max_frames: int | None = None) -> Iterator[StreetFrame]:
        """The frames in order (at most ``max_frames``), images read on demand."""
        from .images import read_image
        from .jsonfile import read_json

        for k, name in enumerate(self.names[:max_frames] if max_frames else self.names):
            lab = self.directory / "labels" / f"{name}.json"
            left = read_image(self.directory / "image_2" / f"{name}.png", "rgb")
            right = read_image(self.directory / "image_3" / f"{name}.png", "rgb")
            yield StreetFrame(name, float(self.stamps[k]), left, right,
                              read_json(lab, "street labels") if lab.exists() else None)

    def has_labels(self) -> bool:
        """Whether the folder has the simulator's ``labels/``."""
        return (self.directory / "labels").is_dir()


def open_street(path: str | os.PathLike, progress: bool = False, **topics):
    """A :class:`StreetFolder`, or for a ROS bag a :class:`~holoscene.io.rosbag.street.StreetBag` (``topics``:
    ``left_topic``, ``right_topic``, ``camera_info_topic``, ``scan_topic``, ``odom_topic``, ``max_dt``; a
    folder takes none; ``progress``: the bag's reading bars)."""
    from .rosbag.reader import is_bag

    if is_bag(path):
        from .rosbag.street import StreetBag

        return StreetBag(path, progress=progress, **topics)
    if topics:
        raise ValueError(f"seq_dir: {str(path)!r} is a folder, not a bag: the topic options "
                         f"({', '.join(sorted(topics))}) apply to bags only")
    return StreetFolder(path)
