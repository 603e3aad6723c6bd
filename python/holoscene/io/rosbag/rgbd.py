"""RGB-D bags -> the frames the TUM RGB-D reader gives (:mod:`holoscene.io.tum_rgbd`), and a converter to the
TUM RGB-D layout.

* Colour: ``sensor_msgs/Image`` (rgb8, bgr8, rgba8, bgra8, mono8) or ``CompressedImage`` (``--rgb-topic``).
  Depth: ``sensor_msgs/Image`` 16UC1 (mm) or 32FC1 (m), or image_transport's ``compressedDepth``
  CompressedImage (PNG) (``--depth-topic``). With several image topics the first message's encoding (a
  CompressedImage: its format) tells colour from depth.
* Intrinsics: the first ``CameraInfo`` (``--camera-info-topic``; with several, the one in the colour topic's
  namespace), K and size; ``depth_factor`` stays TUM's 5000 (the factor of the PNGs a conversion writes).
* Poses (optional): ``geometry_msgs/PoseStamped``, ``PoseWithCovarianceStamped``, ``TransformStamped`` or
  ``nav_msgs/Odometry`` (``--pose-topic``) as T_world_cam of the colour camera's optical frame.
* Pairing as the TUM reader pairs: each colour frame takes the depth (and the pose) whose header stamp is
  nearest within ``max_dt`` (0.02 s); colour frames without depth in reach are skipped.

Integration hooks: :func:`tum_folder` turns a bag into a TUM RGB-D folder once (cached) and returns the folder
for a folder, so a pipeline written for the TUM layout (paths, ``rgb_path.stem`` names, ``--detections DIR``
keyed by the colour stamp) takes a bag with one line; :func:`open_rgbd` returns a :class:`BagRgbdSequence` for a bag and a
:class:`~holoscene.io.tum_rgbd.TumRgbdSequence` for a TUM folder; both have ``intrinsics``, ``frames[i]``
(``timestamp``, ``depth_timestamp``, ``T_world_cam``), ``len()``, ``rgb(i)`` and ``depth(i)`` (float32 m, NaN =
none), so a pipeline that reads one reads the other.
"""
from __future__ import annotations

import bisect
import os
from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..tum_rgbd import Intrinsics
from .messages import (CAMERA_INFO, COLOUR_ENCODINGS, COMPRESSED, DEPTH_ENCODINGS, IMAGE, POSE_TYPES,
                       camera_model, colour_image, compressed_depth_encoding, depth_image, is_compressed_depth,
                       pose_of)
from .reader import Bag, BagError, header_stamp, is_bag

__all__ = ["BagRgbdFrame", "BagRgbdSequence", "RgbdTopics", "select_rgbd_topics", "iter_rgbd_bag",
           "read_rgbd_bag", "open_rgbd", "bag_to_tum", "tum_folder", "POSE_TYPES"]

@dataclass
class BagRgbdFrame:
    """One associated RGB-D frame of a bag (the fields of :class:`~holoscene.io.tum_rgbd.TumFrame` but the
    paths, plus the pixels)."""

    timestamp: float  #: colour header stamp (s)
    depth_timestamp: float
    T_world_cam: np.ndarray | None
    rgb: np.ndarray = field(repr=False)  #: (H, W, 3) uint8 RGB
    depth: np.ndarray = field(repr=False)  #: (H, W) float32 metres, NaN = none


@dataclass
class RgbdTopics:
    """The topics of an RGB-D bag: colour, depth, camera info and (optional) pose."""
    rgb: str
    depth: str
    camera_info: str
    pose: str | None


@dataclass
class BagRgbdSequence:
    """A read RGB-D bag, with the interface of :class:`~holoscene.io.tum_rgbd.TumRgbdSequence`."""

    directory: Path  #: the bag
    intrinsics: Intrinsics
    topics: RgbdTopics
    frames: list[BagRgbdFrame] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.frames)

    def rgb(self, i: int) -> np.ndarray:
        """Colour image of frame ``i`` (H, W, 3) uint8."""
        return self.frames[i].rgb

    def depth(self, i: int) -> np.ndarray:
        """Depth image of frame ``i`` in metres (float32)."""
        return self.frames[i].depth


def _first_encodings(bag: Bag, topics: list[str]) -> dict[str, str]:
    """topic -> encoding of its first message ("compressed" for a colour CompressedImage, the depth encoding
    for a compressedDepth one)."""
    out: dict[str, str] = {}
    if topics:
        for topic, _, msg in bag.messages(topics):
            if topic not in out:
                if bag.topics[topic] != COMPRESSED:
                    out[topic] = str(msg.encoding)
                else:
                    out[topic] = compressed_depth_encoding(msg) if is_compressed_depth(msg) else "compressed"
            if len(out) == len(topics):
                break
    return out


def _namespace(topic: str) -> str:
    return topic.rstrip("/").rsplit("/", 1)[0]


def select_rgbd_topics(bag: Bag, rgb_topic: str | None = None, depth_topic: str | None = None,
                       camera_info_topic: str | None = None, pose_topic: str | None = None) -> RgbdTopics:
    """The colour, depth, camera-info and pose topics (see the module docs); BagError listing the candidates
    and the flag when the choice is not clear."""
    images = bag.of_types([IMAGE, COMPRESSED])
    enc = _first_encodings(bag, [t for t in images if t not in (rgb_topic, depth_topic)])
    colour = [t for t in images if enc.get(t) in COLOUR_ENCODINGS or enc.get(t) == "compressed"]
    depth = [t for t in images if enc.get(t) in DEPTH_ENCODINGS]
    rgb = bag.select([IMAGE, COMPRESSED], "--rgb-topic", rgb_topic, "the colour images", colour)
    dep = bag.select([IMAGE, COMPRESSED], "--depth-topic", depth_topic, "the depth images", depth)
    infos = bag.of_types([CAMERA_INFO])
    if camera_info_topic is None and len(infos) > 1:
        near = [t for t in infos if _namespace(t) == _namespace(rgb)]
        infos = near if len(near) == 1 else infos
    info = bag.select([CAMERA_INFO], "--camera-info-topic", camera_info_topic, "the colour camera's CameraInfo",
                      infos if camera_info_topic is None else None)
    pose = bag.select(POSE_TYPES, "--pose-topic", pose_topic, "the camera poses", required=False)
    return RgbdTopics(rgb, dep, info, pose)


def _nearest(stamps, t: float) -> int:
    """Index of the stamp nearest to t in sorted ``stamps`` (ties to the earlier one: the TUM reader's rule)."""
    i = bisect.bisect_left(stamps, t)
    cands = [j for j in (i - 1, i) if 0 <= j < len(stamps)]
    return min(cands, key=lambda j: abs(stamps[j] - t))


def _intrinsics(bag: Bag, topics: RgbdTopics) -> Intrinsics:
    for _, _, msg in bag.messages([topics.camera_info]):
        cam = camera_model(msg, topics.camera_info)
        K = cam.K if cam.K[0, 0] > 0 else cam.P[:, :3]
        try:
            return Intrinsics(fx=float(K[0, 0]), fy=float(K[1, 1]), cx=float(K[0, 2]), cy=float(K[1, 2]),
                              width=cam.width, height=cam.height)
        except ValueError as exc:
            raise BagError(f"topic {topics.camera_info}: {exc}") from None
    raise BagError(f"topic {topics.camera_info}: no CameraInfo message")


def iter_rgbd_bag(path: str | os.PathLike, rgb_topic: str | None = None, depth_topic: str | None = None,
                  camera_info_topic: str | None = None, pose_topic: str | None = None, max_dt: float = 0.02,
                  progress: bool = False, info: dict | None = None) -> Iterator[BagRgbdFrame]:
    """Stream the associated frames of a bag in colour order, holding only the frames still waiting for
    their depth. ``info`` (a dict, optional) receives ``intrinsics`` and ``topics`` before the first frame."""
    if not max_dt >= 0:
        raise ValueError(f"max_dt must be >= 0, got {max_dt}")
    with Bag(path) as bag:
        topics = select_rgbd_topics(bag, rgb_topic, depth_topic, camera_info_topic, pose_topic)
        intr = _intrinsics(bag, topics)
        if info is not None:
            info.update(intrinsics=intr, topics=topics)
        rgb_type, depth_type = bag.topics[topics.rgb], bag.topics[topics.depth]
        pose_type = bag.topics.get(topics.pose or "")
        size = (intr.height, intr.width)
        pending: deque[tuple[float, np.ndarray]] = deque()  # colour frames waiting for a later depth / pose
        depths: deque[tuple[float, np.ndarray]] = deque()
        pose_t: list[float] = []
        poses: list[np.ndarray] = []
        last = {"depth": -np.inf, "pose": -np.inf if topics.pose else np.inf}

        def pose_at(t: float) -> np.ndarray | None:
            if not pose_t:
                return None
            k = _nearest(pose_t, t)
            return poses[k] if abs(pose_t[k] - t) <= max_dt else None

        def resolve(final: bool) -> Iterator[BagRgbdFrame]:
            while pending and (final or pending[0][0] + max_dt < min(last["depth"], last["pose"])):
                t, rgb = pending.popleft()
                ds = [d for d, _ in depths]
                if ds:
                    j = _nearest(ds, t)
                    if abs(ds[j] - t) <= max_dt:
                        yield BagRgbdFrame(t, float(ds[j]), pose_at(t), rgb, depths[j][1])
                while depths and pending and depths[0][0] < pending[0][0] - max_dt:
                    depths.popleft()

        # one pass over colour, depth and poses (a second pass would re-read every chunk of a ROS 1 bag)
        read = [topics.rgb, topics.depth] + ([topics.pose] if topics.pose else [])
        for topic, _, msg in bag.messages(read, progress, "reading RGB-D"):
            t = header_stamp(msg)
            if topic == topics.rgb:
                img = colour_image(msg, rgb_type, topic)
                if img.shape[:2] != size:
                    raise BagError(f"topic {topic}: image at {t:.6f} is {img.shape[1]}x{img.shape[0]}, the "
                                   f"CameraInfo on {topics.camera_info} says {size[1]}x{size[0]}")
                pending.append((t, img))
                while depths and depths[0][0] < pending[0][0] - max_dt:
                    depths.popleft()
            elif topic == topics.depth:
                d = depth_image(msg, depth_type, topic)
                if d.shape != size:
                    raise BagError(f"topic {topic}: depth at {t:.6f} is {d.shape[1]}x{d.shape[0]}, the colour "
                                   f"camera is {size[1]}x{size[0]} (depth must be registered to colour)")
                depths.append((t, d))
                last["depth"] = max(last["depth"], t)
            else:
                try:
                    T = pose_of(msg, pose_type)
                except ValueError as exc:
                    raise BagError(f"topic {topic}: pose #{len(poses) + 1}: {exc}") from None
                if pose_t and t < pose_t[-1]:  # keep them sorted for the nearest-stamp look-up
                    k = bisect.bisect_right(pose_t, t)
                    pose_t.insert(k, t)
                    poses.insert(k, T)
                else:
                    pose_t.append(t)
                    poses.append(T)
                last["pose"] = max(last["pose"], t)
            yield from resolve(False)
        yield from resolve(True)


def read_rgbd_bag(path: str | os.PathLike, rgb_topic: str | None = None, depth_topic: str | None = None,
                  camera_info_topic: str | None = None, pose_topic: str | None = None, max_dt: float = 0.02,
                  progress: bool = False) -> BagRgbdSequence:
    """All associated frames of an RGB-D bag in memory (see :func:`iter_rgbd_bag` to stream)."""
    info: dict = {}
    frames = list(iter_rgbd_bag(path, rgb_topic, depth_topic, camera_info_topic, pose_topic, max_dt, progress,
                                info))
    if not frames:
        raise BagError(f"{path}: no colour frame on {info['topics'].rgb} has a depth frame on "
                       f"{info['topics'].depth} within max_dt = {max_dt} s")
    return BagRgbdSequence(Path(path), info["intrinsics"], info["topics"], frames)


def open_rgbd(path: str | os.PathLike, max_dt: float = 0.02, **topics):
    """A bag (:func:`read_rgbd_bag`, ``topics`` = ``rgb_topic=``, ...) or a TUM RGB-D folder (read_tum_rgbd)."""
    if is_bag(path):
        return read_rgbd_bag(path, max_dt=max_dt, **topics)
    from ..tum_rgbd import read_tum_rgbd

    return read_tum_rgbd(path, max_dt=max_dt)


def bag_to_tum(path: str | os.PathLike, out_dir: str | os.PathLike, progress: bool = False,
               max_dt: float = 0.02, **topics) -> dict:
    """Write an RGB-D bag as a TUM RGB-D folder (streaming): ``rgb/<t>.png``, ``depth/<t>.png`` (uint16 x 5000)
    named by the colour stamp (so ``--detections`` files keyed by the colour stamp match), ``rgb.txt``,
    ``depth.txt``, ``intrinsics.json``, and ``groundtruth.txt`` when every frame has a pose, all or nothing (built
    in a temporary folder beside ``out_dir``, moved into place at the end). Returns a summary."""
    from ..atomic import atomic_directory
    from ..tum_rgbd import TumRgbdWriter

    out = Path(out_dir)
    if out.exists() and any(out.iterdir()):
        raise OSError(f"OUT_DIR {str(out)!r} exists and is not empty")
    info: dict = {}
    it = iter_rgbd_bag(path, max_dt=max_dt, progress=progress, info=info, **topics)
    frames = 0
    posed = 0
    writer = None
    poses = []
    with atomic_directory(out) as tmp:  # all or nothing: the folder appears complete at the end, or not at all
        for f in it:
            if writer is None:
                writer = TumRgbdWriter(tmp, info["intrinsics"])
            writer.add_frame(f.timestamp, f.rgb, f.depth, None)
            poses.append(f.T_world_cam)
            frames += 1
            posed += f.T_world_cam is not None
        if writer is None:
            raise BagError(f"{path}: no colour frame has a depth frame within max_dt = {max_dt} s")
        if posed == frames:
            writer.poses = [np.asarray(p) for p in poses]
        writer.close()
    return {"frames": frames, "with_pose": posed, "topics": info["topics"], "out": out,
            "groundtruth": posed == frames}


def tum_folder(sequence: str | os.PathLike, work_dir: str | os.PathLike | None = None, progress: bool = False,
               max_dt: float = 0.02, **topics) -> Path:
    """``sequence`` itself when it is not a bag; for a bag, the TUM RGB-D folder :func:`bag_to_tum` writes into
    ``work_dir`` (default: ``<bag>.tum`` beside the bag), reused when it is complete and newer than the bag."""
    p = Path(sequence)
    if not is_bag(p):
        return p
    out = Path(work_dir) if work_dir is not None else p.with_name(p.name + ".tum")
    if (out / "rgb.txt").is_file() and (out / "intrinsics.json").is_file() and \
            (out / "intrinsics.json").stat().st_mtime >= p.stat().st_mtime:
        return out
    bag_to_tum(p, out, progress=progress, max_dt=max_dt, **topics)
    return out
