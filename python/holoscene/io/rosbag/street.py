"""Street (stereo + laser) bags for ``holoscene adas BAG``: the interface of :class:`holoscene.io.street.StreetFolder`
from a bag, so the ADAS pipeline reads a bag as it reads the simulator's folder.

* Images: two ``sensor_msgs/Image`` or ``CompressedImage`` topics (``--left-topic`` / ``--right-topic``, chosen
  as :func:`~holoscene.io.rosbag.stereo.select_stereo_topics` chooses), paired by header stamp within
  ``max_dt``, read as RGB (a PNG in a CompressedImage gives the pixels ``cv2.imread`` gives for the file).
  Frames are named by their index (``000000``, ...) and stamped by the left header.
* Calibration: the right camera's ``CameraInfo`` projection matrix (``--camera-info-topic``): focal, principal
  point, baseline ``-P[0, 3] / P[0, 0]``.
* Laser: ``sensor_msgs/LaserScan`` (+ ``nav_msgs/Odometry``, + the tf mounting) through
  :func:`~holoscene.io.rosbag.laser.read_laser_bag` (``--scan-topic``, ``--odom-topic``).
* The left camera on the vehicle (``T_base_cam``): tf from the base frame (the odometry's ``child_frame_id``,
  default ``base_link``) to the left image's ``frame_id`` (the optical frame: z forward, x right, y down),
  through any chain of transforms; None when tf does not connect them (the feedback then puts the camera at the
  base origin, and tracking, which needs the camera height, refuses).
* No ground truth: ``labels`` are None, ``ground_truth`` is None.
"""
from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from ..street import StreetFrame
from .laser import lookup, read_laser_bag
from .messages import colour_image
from .reader import Bag, BagError
from .stereo import read_stereo_bag, select_stereo_topics, stereo_calibration

__all__ = ["StreetBag"]


class StreetBag:
    """A stereo + laser bag with the interface of :class:`~holoscene.io.street.StreetFolder` (module doc)."""

    def __init__(self, path: str | os.PathLike, left_topic: str | None = None, right_topic: str | None = None,
                 camera_info_topic: str | None = None, scan_topic: str | None = None,
                 odom_topic: str | None = None, max_dt: float = 0.0, progress: bool = False) -> None:
        self.directory = Path(path)
        self.ground_truth = None
        self.max_dt, self.progress = max_dt, progress
        with Bag(path) as bag:
            self.topics = select_stereo_topics(bag, left_topic, right_topic, camera_info_topic)
            if self.topics.camera_info is None:
                raise BagError(f"{path}: no CameraInfo topic for the right camera (focal length and baseline come "
                               f"from its projection matrix; pass --camera-info-topic)")
            calib = stereo_calibration(bag, self.topics.camera_info)
            self._count = bag.counts.get(self.topics.left, 0)
            first = next((m for _, _, m in bag.messages([self.topics.left])), None)
            if first is None:
                raise BagError(f"{path}: topic {self.topics.left} has no image")
            left_frame = str(first.header.frame_id).lstrip("/")
            h, w = colour_image(first, bag.topics[self.topics.left], self.topics.left).shape[:2]
        self.image_size = (w, h)
        self.laser = read_laser_bag(path, scan_topic, odom_topic, progress)
        self.K = calib.K
        self.T_base_cam = lookup(self.laser.tf, self.laser.base_frame, left_frame) if self.laser.tf else None
        self.camera_frame = left_frame
        x_cam = float(self.T_base_cam[0, 3]) if self.T_base_cam is not None else 0.0
        self.calibration = {"focal": calib.focal, "cx": calib.cx, "cy": calib.cy, "baseline": calib.baseline,
                            "x_cam": x_cam}

    def __len__(self) -> int:
        """The number of left images (an upper bound of the pairs: unpaired ones are skipped)."""
        return self._count

    def has_labels(self) -> bool:
        return False

    def frames(self, max_frames: int | None = None) -> Iterator[StreetFrame]:
        pairs = read_stereo_bag(self.directory, self.topics.left, self.topics.right, self.topics.camera_info,
                                self.max_dt, self.progress, colour=True)
        try:
            for k, pair in enumerate(pairs):
                if max_frames and k >= max_frames:
                    break
                yield StreetFrame(f"{k:06d}", pair.timestamp, pair.left, pair.right, None)
        finally:
            pairs.close()  # closes the bag
