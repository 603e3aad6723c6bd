"""ROS messages -> holoscene arrays: images (Image / CompressedImage), depth, CameraInfo, poses, transforms.

Image encodings: ``rgb8``, ``bgr8``, ``rgba8``, ``bgra8``, ``mono8``/``8UC1`` (colour / grey, uint8) and, for
depth, ``16UC1``/``mono16`` (millimetres, 0 = none) and ``32FC1`` (metres; 0, NaN, inf = none), raw or as
image_transport's ``compressedDepth`` CompressedImage (format ``"16UC1; compressedDepth png"``: a 12-byte header
-- int32 compression format, float32 quantisation A and B -- then a 16-bit PNG: millimetres for 16UC1, for
32FC1 quantised inverse depth, ``depth = A / (q - B)``, q = 0: none). Depth comes out as float32 metres with
NaN = no measurement (holoscene's convention). Anything else, or a ``data`` size
that disagrees with ``height x step``, is a BagError naming the topic.
"""
from __future__ import annotations

import sys

import numpy as np

from ..images import check_decode_budget
from .reader import BagError

__all__ = ["IMAGE", "COMPRESSED", "CAMERA_INFO", "COLOUR_ENCODINGS", "DEPTH_ENCODINGS", "image_array",
           "colour_image", "grey_image", "depth_image", "CameraModel", "camera_model", "pose_matrix",
           "transform_matrix", "POSE_TYPES", "pose_of", "is_compressed_depth", "compressed_depth_encoding"]

IMAGE = "sensor_msgs/msg/Image"
COMPRESSED = "sensor_msgs/msg/CompressedImage"
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"
#: message types that carry a stamped pose (camera poses, trajectories)
POSE_TYPES = ("geometry_msgs/msg/PoseStamped", "geometry_msgs/msg/PoseWithCovarianceStamped",
              "geometry_msgs/msg/TransformStamped", "nav_msgs/msg/Odometry")
COLOUR_ENCODINGS = ("rgb8", "bgr8", "rgba8", "bgra8", "mono8", "8UC1", "8UC3")
DEPTH_ENCODINGS = ("16UC1", "mono16", "32FC1")
_LAYOUT = {"rgb8": (np.uint8, 3), "bgr8": (np.uint8, 3), "8UC3": (np.uint8, 3), "rgba8": (np.uint8, 4),
           "bgra8": (np.uint8, 4), "mono8": (np.uint8, 1), "8UC1": (np.uint8, 1), "16UC1": (np.uint16, 1),
           "mono16": (np.uint16, 1), "32FC1": (np.float32, 1)}


def image_array(msg, topic: str) -> tuple[np.ndarray, str]:
    """(pixels as stored, encoding) of a sensor_msgs/Image: (H, W) or (H, W, C) in the message's dtype."""
    enc = str(msg.encoding)
    if enc not in _LAYOUT:
        raise BagError(f"topic {topic}: image encoding {enc!r} is not supported "
                       f"(supported: {', '.join(_LAYOUT)})")
    dtype, ch = _LAYOUT[enc]
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    item = np.dtype(dtype).itemsize
    data = np.asarray(msg.data, dtype=np.uint8)
    if h <= 0 or w <= 0 or step < w * ch * item or data.size != h * step:
        raise BagError(f"topic {topic}: {enc} image of {w}x{h} with step {step} needs {h * step} bytes "
                       f"(step >= {w * ch * item}), got {data.size}")
    rows = np.ascontiguousarray(data.reshape(h, step)[:, :w * ch * item])
    shape = (h, w, ch) if ch > 1 else (h, w)
    big = bool(msg.is_bigendian) and item > 1
    if big != (sys.byteorder == "big") and item > 1:
        px = rows.view(np.dtype(dtype).newbyteorder()).astype(dtype)  # swap to native
    else:
        px = rows.view(dtype)  # the canonical dtype object (the bindings compare dtypes by identity)
    return px.reshape(shape), enc


def _compressed(msg, topic: str, flags: int) -> np.ndarray:
    import cv2

    data = np.asarray(msg.data, dtype=np.uint8)
    check_decode_budget(data[:65536].tobytes(), f"topic {topic}: CompressedImage")
    img = cv2.imdecode(data, flags)
    if img is None:
        raise BagError(f"topic {topic}: CompressedImage ({msg.format!r}, {len(msg.data)} bytes) cannot be decoded")
    return img


def colour_image(msg, msgtype: str, topic: str) -> np.ndarray:
    """(H, W, 3) uint8 RGB of an Image (colour or grey encodings) or a CompressedImage."""
    import cv2

    if msgtype == COMPRESSED:
        bgr = _compressed(msg, topic, cv2.IMREAD_COLOR)
        return np.ascontiguousarray(bgr[:, :, ::-1])
    px, enc = image_array(msg, topic)
    if enc in ("rgb8", "8UC3"):
        return np.array(px)  # a writable copy, not a view of the message's buffer
    if enc == "bgr8":
        return np.ascontiguousarray(px[:, :, ::-1])
    if enc in ("rgba8", "bgra8"):
        rgb = px[:, :, :3] if enc == "rgba8" else px[:, :, 2::-1]
        return np.ascontiguousarray(rgb)
    if enc in ("mono8", "8UC1"):
        return np.ascontiguousarray(np.repeat(px[:, :, None], 3, axis=2))
    raise BagError(f"topic {topic}: encoding {enc!r} is not a colour image (expected one of "
                   f"{', '.join(COLOUR_ENCODINGS)})")


def grey_image(msg, msgtype: str, topic: str) -> np.ndarray:
    """(H, W) uint8 grey of an Image or CompressedImage; colour is converted as ``cv2.imread(...,
    IMREAD_GRAYSCALE)`` converts a colour file (OpenCV's BGR -> grey)."""
    import cv2

    if msgtype == COMPRESSED:
        return _compressed(msg, topic, cv2.IMREAD_GRAYSCALE)
    px, enc = image_array(msg, topic)
    if enc in ("mono8", "8UC1"):
        return np.array(px)
    if enc in ("16UC1", "mono16", "32FC1"):
        raise BagError(f"topic {topic}: encoding {enc!r} is depth, not a grey or colour image")
    rgb = colour_image(msg, msgtype, topic)
    return cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)


def is_compressed_depth(msg) -> bool:
    """Is this CompressedImage image_transport's compressedDepth (format ``"<encoding>; compressedDepth ..."``)?"""
    return "compresseddepth" in str(msg.format).lower()


def compressed_depth_encoding(msg) -> str:
    """The depth encoding a compressedDepth message holds (``16UC1`` / ``32FC1``: the format's first word)."""
    return str(msg.format).split(";")[0].strip()


def _compressed_depth(msg, topic: str) -> np.ndarray:
    import cv2

    fmt, enc = str(msg.format), compressed_depth_encoding(msg)
    if "rvl" in fmt.lower():
        raise BagError(f"topic {topic}: compressedDepth format {fmt!r}: RVL is not supported (only PNG)")
    if enc not in ("16UC1", "mono16", "32FC1"):
        raise BagError(f"topic {topic}: compressedDepth format {fmt!r}: encoding {enc!r} is not depth "
                       f"(16UC1 or 32FC1)")
    data = np.asarray(msg.data, dtype=np.uint8)
    check_decode_budget(data[12:65548].tobytes(), f"topic {topic}: compressedDepth")
    q = cv2.imdecode(data[12:], cv2.IMREAD_UNCHANGED) if data.size > 12 else None
    if q is None or q.dtype != np.uint16 or q.ndim != 2:
        raise BagError(f"topic {topic}: compressedDepth ({fmt!r}, {data.size} bytes) is not a 12-byte header and "
                       f"a 16-bit grey PNG")
    if enc != "32FC1":
        d = q.astype(np.float32) * np.float32(0.001)
        d[q == 0] = np.nan
        return d
    a, b = np.frombuffer(data[4:12].tobytes(), dtype="<f4").astype(np.float32)
    with np.errstate(divide="ignore", invalid="ignore"):
        d = a / (q.astype(np.float32) - b)  # float32, as image_transport decodes it
    d[(q == 0) | ~np.isfinite(d) | (d <= 0)] = np.nan
    return d


def depth_image(msg, msgtype: str, topic: str) -> np.ndarray:
    """float32 (H, W) metres, NaN = no measurement, of a 16UC1/mono16 (mm) or 32FC1 (m) Image, or of a
    compressedDepth CompressedImage."""
    if msgtype == COMPRESSED and is_compressed_depth(msg):
        return _compressed_depth(msg, topic)
    if msgtype != IMAGE:
        raise BagError(f"topic {topic}: depth must be a sensor_msgs/Image (16UC1 or 32FC1) or a compressedDepth "
                       f"CompressedImage, got {msgtype}" + (f" with format {str(msg.format)!r}"
                                                             if msgtype == COMPRESSED else ""))
    px, enc = image_array(msg, topic)
    if enc in ("16UC1", "mono16"):
        d = px.astype(np.float32) * np.float32(0.001)
        d[px == 0] = np.nan
        return d
    if enc == "32FC1":
        d = np.array(px, dtype=np.float32)
        d[~np.isfinite(d) | (d <= 0)] = np.nan
        return d
    raise BagError(f"topic {topic}: encoding {enc!r} is not depth (expected 16UC1 in mm or 32FC1 in m)")


class CameraModel:
    """From a CameraInfo: K (3x3), P (3x4), size; the focal length and the baseline of a rectified right
    camera from its projection matrix, ``P[0, 3] = -fx * baseline``."""

    def __init__(self, K: np.ndarray, P: np.ndarray, width: int, height: int, frame_id: str = "") -> None:
        self.K, self.P, self.width, self.height, self.frame_id = K, P, width, height, frame_id

    @property
    def fx(self) -> float:
        """Focal length in x (from P, else K)."""
        return float(self.P[0, 0] if self.P[0, 0] > 0 else self.K[0, 0])

    @property
    def baseline(self) -> float:
        """Baseline in metres from P (0 for a left / monocular camera)."""
        return float(-self.P[0, 3] / self.P[0, 0]) if self.P[0, 0] > 0 else 0.0


def camera_model(msg, topic: str) -> CameraModel:
    """The CameraModel of a CameraInfo (ROS 1 spells its fields K/P, ROS 2 k/p)."""
    k = msg.k if hasattr(msg, "k") else msg.K
    p = msg.p if hasattr(msg, "p") else msg.P
    K = np.asarray(k, dtype=np.float64).reshape(3, 3) if len(k) == 9 else None
    P = np.asarray(p, dtype=np.float64).reshape(3, 4) if len(p) == 12 else None
    if K is None or P is None or not (np.isfinite(K).all() and np.isfinite(P).all()):
        raise BagError(f"topic {topic}: CameraInfo needs 9 finite K and 12 finite P values, got {len(k)} "
                       f"and {len(p)}")
    if not (K[0, 0] > 0 or P[0, 0] > 0):
        raise BagError(f"topic {topic}: CameraInfo has no focal length (K[0] = {K[0, 0]}, P[0] = {P[0, 0]})")
    return CameraModel(K, P, int(msg.width), int(msg.height), str(msg.header.frame_id))


def _quat(q) -> np.ndarray:
    from ..tum import matrix_from_quaternion

    v = np.array([q.x, q.y, q.z, q.w], dtype=np.float64)
    if not np.isfinite(v).all() or np.linalg.norm(v) < 1e-9:
        raise ValueError(f"quaternion must be finite and non-zero, got {v.tolist()}")
    return matrix_from_quaternion(v)


def pose_matrix(pose) -> np.ndarray:
    """4x4 of a geometry_msgs/Pose (position + orientation)."""
    T = np.eye(4)
    T[:3, :3] = _quat(pose.orientation)
    T[:3, 3] = [pose.position.x, pose.position.y, pose.position.z]
    return T


def transform_matrix(tf) -> np.ndarray:
    """4x4 of a geometry_msgs/Transform (translation + rotation)."""
    T = np.eye(4)
    T[:3, :3] = _quat(tf.rotation)
    T[:3, 3] = [tf.translation.x, tf.translation.y, tf.translation.z]
    return T


def pose_of(msg, msgtype: str) -> np.ndarray:
    """4x4 pose of a message of one of POSE_TYPES (ValueError for a zero or non-finite quaternion)."""
    if msgtype == "geometry_msgs/msg/TransformStamped":
        return transform_matrix(msg.transform)
    if msgtype == "geometry_msgs/msg/PoseStamped":
        return pose_matrix(msg.pose)
    return pose_matrix(msg.pose.pose)  # PoseWithCovarianceStamped, Odometry
