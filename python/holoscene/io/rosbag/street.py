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

from ..street import StreetFolder, StreetFrame
from .laser import lookup, read_laser_bag
from .messages import colour_image
from .reader import Bag, BagError
from .stereo import read_stereo_bag, select_stereo_topics, stereo_calibration

__all__ = ["StreetBag", "write_street_bag"]


class StreetBag:
    """A stereo + laser bag with the interface of :class:`~holoscene.io.street.StreetFolder` (module doc)."""

    def __init__(self, path: str | os.PathLike, left_topic: str | None = None, right_topic: str | None = None,
                 camera_info_topic: str | None = None, scan_topic: str | None = None,
                 odom_topic: str | None = None, max_dt: float = 0.0, progress: bool = False) -> None:
        """``progress``: a bar while the laser scans are read (before the first frame)."""
        self.directory = Path(path)
        self.ground_truth = None
        self.max_dt = max_dt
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
        """Always False: a bag holds no simulator labels."""
        return False

    def frames(self, max_frames: int | None = None) -> Iterator[StreetFrame]:
        """The time-matched stereo pairs in order (at most ``max_frames``), read on demand."""
        # no reading bar here: the consumer (the ADAS pipeline) shows its own per frame
        pairs = read_stereo_bag(self.directory, self.topics.left, self.topics.right, self.topics.camera_info,
                                self.max_dt, False, colour=True)
        try:
            for k, pair in enumerate(pairs):
                if max_frames and k >= max_frames:
                    break
                yield StreetFrame(f"{k:06d}", pair.timestamp, pair.left, pair.right, None)
        finally:
            pairs.close()  # closes the bag


def _se2_4x4(x: float, y: float, th: float) -> np.ndarray:
    T = np.eye(4)
    c, s = np.cos(th), np.sin(th)
    T[:2, :2], T[:2, 3] = [[c, -s], [s, c]], (x, y)
    return T


def write_street_bag(seq_dir: str | os.PathLike, path: str | os.PathLike, fmt: str = "ros2",
                     compressed: bool = True, max_frames: int | None = None) -> dict:
    """Write a street folder as a bag (tests, benchmarks): ``/stereo/{left,right}/image_rect`` (the PNG files as
    ``CompressedImage``, or ``rgb8`` Images), their CameraInfo (the right one with ``P[0, 3] = -f B``), ``/scan``
    (the CARMEN scans as float32 over the log's field of view), ``/odom`` (the odometry base poses),
    ``/tf_static`` (``base_link`` -> ``camera_left`` = ``T_base_cam2``, ``base_link`` -> ``laser``: the log's
    mounting). Returns the topics written."""
    from ..carmen import fov_from_params
    from ..images import read_image
    from .writer import BagWriter

    seq = StreetFolder(seq_dir)
    cal, log = seq.calibration, seq.laser
    W, H = seq.image_size
    K = seq.K
    P_right = np.hstack([K, [[-cal["focal"] * cal["baseline"]], [0.0], [0.0]]])
    names = seq.names[:max_frames] if max_frames else seq.names
    t0 = min(float(seq.stamps[0]), log.scans[0].timestamp)
    rmax = float(log.max_range or 80.0)
    topics = {"left": "/stereo/left/image_rect", "right": "/stereo/right/image_rect", "scan": "/scan",
              "odom": "/odom"}
    with BagWriter(path, fmt) as w:
        if seq.T_base_cam is not None:
            w.static_tf(t0, "base_link", "camera_left", seq.T_base_cam)
        T_bl = np.eye(4)
        T_bl[:2, :2], T_bl[:2, 3] = log.T_base_laser()[:2, :2], log.T_base_laser()[:2, 2]
        w.static_tf(t0, "base_link", "laser", T_bl)
        w.camera_info("/stereo/left/camera_info", t0, K, W, H, frame_id="camera_left")
        w.camera_info("/stereo/right/camera_info", t0, K, W, H, P=P_right, frame_id="camera_right")
        events = [(float(seq.stamps[k]), 0, k) for k in range(len(names))]
        events += [(s.timestamp, 1, i) for i, s in enumerate(log.scans)]
        for t, kind, i in sorted(events):  # bag order = time order, as a recorder writes
            if kind == 0:
                for side, topic, frame in (("image_2", topics["left"], "camera_left"),
                                           ("image_3", topics["right"], "camera_right")):
                    f = seq.directory / side / f"{names[i]}.png"
                    if compressed:
                        w.compressed_image(topic, t, f.read_bytes(), "png", frame_id=frame)
                    else:
                        w.image(topic, t, read_image(f, "rgb"), "rgb8", frame_id=frame)
            else:
                s = log.scans[i]
                fov = fov_from_params(log.params, len(s.ranges))
                w.laser_scan(topics["scan"], t, s.ranges.astype(np.float32), -fov / 2, fov / (len(s.ranges) - 1),
                             0.0, rmax)
                w.odometry(topics["odom"], t, _se2_4x4(*s.odom_pose))
    return topics
