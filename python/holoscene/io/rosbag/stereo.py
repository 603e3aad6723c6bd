"""Stereo bags: two rectified image topics (``sensor_msgs/Image`` or ``CompressedImage``) + the right camera's
``CameraInfo`` -> grey pairs and the calibration holoscene's stereo stages need.

* Topics: ``--left-topic`` / ``--right-topic``; by default the only image topic whose name contains "left"
  (resp. "right"), depth encodings excluded.
* Calibration from the right camera's projection matrix (``--camera-info-topic``; by default the only
  CameraInfo with ``P[0, 3] != 0``, else the one in the right topic's namespace): focal ``fx = P[0, 0]``,
  principal point ``(P[0, 2], P[1, 2])``, baseline ``-P[0, 3] / P[0, 0]`` (ROS: ``Tx = -fx * B``).
* Pairs: each left image takes the right image whose header stamp is nearest within ``max_dt`` (default
  0: stereo drivers stamp both halves of a pair alike); left images without a partner are skipped.
* Grey: mono8 as is, colour converted with OpenCV (RGB -> grey), CompressedImage decoded as
  ``cv2.imread(..., IMREAD_GRAYSCALE)`` reads the same file (so a PNG in a bag gives the pixels the file gives).
"""
from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from ..kitti import StereoCalibration
from .messages import (CAMERA_INFO, COMPRESSED, DEPTH_ENCODINGS, IMAGE, camera_model, colour_image, grey_image,
                       is_compressed_depth)
from .reader import Bag, BagError, header_stamp

__all__ = ["StereoTopics", "StereoPair", "select_stereo_topics", "read_stereo_bag", "stereo_calibration"]


@dataclass
class StereoTopics:
    """The topics of a stereo bag: left, right and (optional) camera info."""
    left: str
    right: str
    camera_info: str | None


@dataclass
class StereoPair:
    """One time-matched stereo pair (grey images) with the left stamp."""
    timestamp: float  #: left header stamp
    left: np.ndarray  #: (H, W) uint8 grey, or (H, W, 3) RGB when read with ``colour``
    right: np.ndarray


def _image_topics(bag: Bag) -> list[str]:
    """The Image / CompressedImage topics whose first message is not depth (a depth encoding, compressedDepth)."""
    topics = bag.of_types([IMAGE, COMPRESSED])
    depth: dict[str, bool] = {}
    if topics:
        for topic, _, msg in bag.messages(topics):
            if topic not in depth:
                depth[topic] = (is_compressed_depth(msg) if bag.topics[topic] == COMPRESSED
                                else str(msg.encoding) in DEPTH_ENCODINGS)
            if len(depth) == len(topics):
                break
    return [t for t in topics if not depth.get(t, False)]


def _namespace(topic: str) -> str:
    parts = topic.strip("/").split("/")
    return "/".join(parts[:-1])


def select_stereo_topics(bag: Bag, left_topic: str | None = None, right_topic: str | None = None,
                         camera_info_topic: str | None = None) -> StereoTopics:
    """The stereo topics of ``bag``: the given ones, else the only candidates; BagError when ambiguous."""
    images = _image_topics(bag)
    left = bag.select([IMAGE, COMPRESSED], "--left-topic", left_topic, "the left images",
                      [t for t in images if "left" in t.lower()] or images)
    right = bag.select([IMAGE, COMPRESSED], "--right-topic", right_topic, "the right images",
                       [t for t in images if "right" in t.lower() and t != left] or
                       [t for t in images if t != left])
    if left == right:
        raise BagError(f"--left-topic and --right-topic are the same topic {left}")
    infos = bag.of_types([CAMERA_INFO])
    info = camera_info_topic
    if info is None and infos:
        with_tx: list[str] = []
        seen: set[str] = set()
        for topic, _, msg in bag.messages(infos):  # first message of each CameraInfo topic
            if topic in seen:
                continue
            seen.add(topic)
            if camera_model(msg, topic).baseline != 0.0:
                with_tx.append(topic)
            if len(seen) == len(infos):
                break
        near = [t for t in infos if _namespace(t) == _namespace(right)]
        cands = sorted(set(with_tx)) if with_tx else near
        info = bag.select([CAMERA_INFO], "--camera-info-topic", None, "the right camera's CameraInfo", cands,
                          required=False)
    elif info is not None:
        info = bag.select([CAMERA_INFO], "--camera-info-topic", info, "the right camera's CameraInfo")
    return StereoTopics(left, right, info)


def stereo_calibration(bag: Bag, topic: str) -> StereoCalibration:
    """The rectified stereo calibration from the first right camera_info on ``topic``."""
    for _, _, msg in bag.messages([topic]):
        cam = camera_model(msg, topic)
        if not cam.baseline > 0:
            raise BagError(f"topic {topic}: the right camera's P[0, 3] = {cam.P[0, 3]} gives baseline "
                           f"{cam.baseline} m (must be > 0: P[0, 3] = -fx * baseline)")
        return StereoCalibration(cam.fx, float(cam.P[0, 2]), float(cam.P[1, 2]), cam.baseline)
    raise BagError(f"topic {topic}: no CameraInfo message")


def read_stereo_bag(path: str | os.PathLike, left_topic: str | None = None, right_topic: str | None = None,
                    camera_info_topic: str | None = None, max_dt: float = 0.0, progress: bool = False,
                    info: dict | None = None, colour: bool = False) -> Iterator[StereoPair]:
    """Stream the stereo pairs of a bag (see the module docs): grey, or RGB with ``colour`` (as
    ``cv2.imread(..., IMREAD_COLOR)`` reads a file, then BGR -> RGB). ``info`` receives ``topics`` and
    ``calibration`` (None without a CameraInfo) before the first pair."""
    if not max_dt >= 0:
        raise ValueError(f"max_dt must be >= 0, got {max_dt}")
    decode = colour_image if colour else grey_image
    with Bag(path) as bag:
        topics = select_stereo_topics(bag, left_topic, right_topic, camera_info_topic)
        calib = stereo_calibration(bag, topics.camera_info) if topics.camera_info else None
        if info is not None:
            info.update(topics=topics, calibration=calib)
        types = {topics.left: bag.topics[topics.left], topics.right: bag.topics[topics.right]}
        lefts: list[tuple[float, np.ndarray]] = []
        rights: list[tuple[float, np.ndarray]] = []
        last_right = -np.inf

        def ready(final: bool) -> Iterator[StereoPair]:
            while lefts and (final or lefts[0][0] + max_dt < last_right):
                t, img = lefts.pop(0)
                best = min(rights, key=lambda r: abs(r[0] - t), default=None)
                if best is not None and abs(best[0] - t) <= max_dt:
                    if best[1].shape != img.shape:
                        raise BagError(f"topics {topics.left} and {topics.right}: the pair at {t:.6f} has sizes "
                                       f"{img.shape[1]}x{img.shape[0]} and {best[1].shape[1]}x{best[1].shape[0]}")
                    yield StereoPair(t, img, best[1])
                while rights and lefts and rights[0][0] < lefts[0][0] - max_dt:
                    rights.pop(0)

        for topic, _, msg in bag.messages([topics.left, topics.right], progress, "reading stereo"):
            t = header_stamp(msg)
            img = decode(msg, types[topic], topic)
            if topic == topics.left:
                lefts.append((t, img))
            else:
                rights.append((t, img))
                last_right = max(last_right, t)
            yield from ready(False)
        yield from ready(True)
