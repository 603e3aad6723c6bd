"""Writing ROS bags with rosbags: the test fixtures, the benchmark and ``holoscene convert`` write sequences
as bags through this one writer (ROS 1 ``.bag``, ROS 2 SQLite folder, ROS 2 MCAP folder)."""
from __future__ import annotations

import os
from pathlib import Path
from typing import Literal

import numpy as np

from ..tum import quaternion_from_matrix
from .reader import require_rosbags

__all__ = ["BagWriter", "BAG_FORMATS"]

BAG_FORMATS = ("ros1", "ros2", "mcap")


def _ns(t: float) -> int:
    return int(round(float(t) * 1e9))


class BagWriter:
    """``BagWriter(path, "ros1" | "ros2" | "mcap")``; then ``laser_scan``, ``odometry``, ``image``,
    ``camera_info``, ``pose``, ``static_tf`` messages (bag time = header stamp); ``close()`` or use as a
    context manager. The path must not exist (rosbags only creates new bags)."""

    def __init__(self, path: str | os.PathLike, fmt: Literal["ros1", "ros2", "mcap"] = "ros2") -> None:
        require_rosbags()
        from rosbags.typesys import Stores, get_typestore

        if fmt not in BAG_FORMATS:
            raise ValueError(f"fmt must be one of {', '.join(BAG_FORMATS)}, got {fmt!r}")
        self.path, self.fmt = Path(path), fmt
        if self.path.exists():
            raise OSError(f"bag {str(self.path)!r} exists already (rosbags writes new bags only)")
        self.ros1 = fmt == "ros1"
        self.store = get_typestore(Stores.ROS1_NOETIC if self.ros1 else Stores.ROS2_HUMBLE)
        if "tf2_msgs/msg/TFMessage" not in self.store.types:  # rosbags' Noetic store leaves tf2_msgs out
            from rosbags.typesys import get_types_from_msg

            self.store.register(get_types_from_msg("geometry_msgs/TransformStamped[] transforms",
                                                   "tf2_msgs/msg/TFMessage"))
        if self.ros1:
            from rosbags.rosbag1 import Writer

            self._w = Writer(self.path)
        else:
            from rosbags.rosbag2 import StoragePlugin, Writer

            plugin = StoragePlugin.MCAP if fmt == "mcap" else StoragePlugin.SQLITE3
            self._w = Writer(self.path, version=8, storage_plugin=plugin)
        self._w.open()
        self._conns: dict[str, object] = {}
        self._seq = 0
        self.T = self.store.types

    # -- plumbing ---------------------------------------------------------------------------------
    def _conn(self, topic: str, msgtype: str):
        if topic not in self._conns:
            self._conns[topic] = self._w.add_connection(topic, msgtype, typestore=self.store)
        return self._conns[topic]

    def write(self, topic: str, msg, t: float) -> None:
        """Serialise and write ``msg`` at bag time ``t`` (s)."""
        msgtype = msg.__msgtype__
        raw = (self.store.serialize_ros1(msg, msgtype) if self.ros1 else self.store.serialize_cdr(msg, msgtype))
        self._w.write(self._conn(topic, msgtype), _ns(t), raw)

    def header(self, t: float, frame_id: str):
        """A std_msgs Header at time ``t`` (seconds) in ``frame_id``."""
        ns = _ns(t)
        stamp = self.T["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
        if self.ros1:
            self._seq += 1
            return self.T["std_msgs/msg/Header"](seq=self._seq, stamp=stamp, frame_id=frame_id)
        return self.T["std_msgs/msg/Header"](stamp=stamp, frame_id=frame_id)

    def _pose(self, T: np.ndarray):
        T = np.asarray(T, dtype=np.float64)
        q = quaternion_from_matrix(T[:3, :3])
        P = self.T["geometry_msgs/msg/Point"](x=float(T[0, 3]), y=float(T[1, 3]), z=float(T[2, 3]))
        Q = self.T["geometry_msgs/msg/Quaternion"](x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3]))
        return self.T["geometry_msgs/msg/Pose"](position=P, orientation=Q)

    def _transform(self, T: np.ndarray):
        p = self._pose(T)
        V = self.T["geometry_msgs/msg/Vector3"](x=p.position.x, y=p.position.y, z=p.position.z)
        return self.T["geometry_msgs/msg/Transform"](translation=V, rotation=p.orientation)

    # -- messages ---------------------------------------------------------------------------------
    def laser_scan(self, topic: str, t: float, ranges, angle_min: float, angle_increment: float,
                   range_min: float, range_max: float, frame_id: str = "laser") -> None:
        """Write a sensor_msgs/LaserScan."""
        r = np.asarray(ranges, dtype=np.float32)
        msg = self.T["sensor_msgs/msg/LaserScan"](
            header=self.header(t, frame_id), angle_min=float(angle_min),
            angle_max=float(angle_min + angle_increment * (r.size - 1)), angle_increment=float(angle_increment),
            time_increment=0.0, scan_time=0.0, range_min=float(range_min), range_max=float(range_max),
            ranges=r, intensities=np.zeros(0, np.float32))
        self.write(topic, msg, t)

    def odometry(self, topic: str, t: float, T_odom_base: np.ndarray, frame_id: str = "odom",
                 child_frame_id: str = "base_link") -> None:
        """Write a nav_msgs/Odometry of the 4x4 pose ``T_odom_base`` (zero twist)."""
        cov = np.zeros(36)
        pose = self.T["geometry_msgs/msg/PoseWithCovariance"](pose=self._pose(T_odom_base), covariance=cov)
        zero = self.T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
        twist = self.T["geometry_msgs/msg/TwistWithCovariance"](
            twist=self.T["geometry_msgs/msg/Twist"](linear=zero, angular=zero), covariance=cov)
        self.write(topic, self.T["nav_msgs/msg/Odometry"](header=self.header(t, frame_id),
                                                          child_frame_id=child_frame_id, pose=pose, twist=twist), t)

    def pose(self, topic: str, t: float, T_world_x: np.ndarray, frame_id: str = "world") -> None:
        """Write a geometry_msgs/PoseStamped of the 4x4 pose ``T_world_x``."""
        self.write(topic, self.T["geometry_msgs/msg/PoseStamped"](header=self.header(t, frame_id),
                                                                  pose=self._pose(T_world_x)), t)

    def static_tf(self, t: float, parent: str, child: str, T_parent_child: np.ndarray,
                  topic: str = "/tf_static") -> None:
        """Write one static transform parent -> child to ``topic``."""
        ts = self.T["geometry_msgs/msg/TransformStamped"](header=self.header(t, parent), child_frame_id=child,
                                                          transform=self._transform(T_parent_child))
        self.write(topic, self.T["tf2_msgs/msg/TFMessage"](transforms=[ts]), t)

    def image(self, topic: str, t: float, pixels: np.ndarray, encoding: str, frame_id: str = "camera") -> None:
        """``pixels`` stored as given (rows packed): uint8 (H, W[, C]), uint16 or float32 (H, W)."""
        a = np.ascontiguousarray(pixels)
        h, w = a.shape[:2]
        data = a.view(np.uint8).reshape(-1)
        msg = self.T["sensor_msgs/msg/Image"](header=self.header(t, frame_id), height=h, width=w,
                                              encoding=encoding, is_bigendian=0, step=data.size // h, data=data)
        self.write(topic, msg, t)

    def compressed_image(self, topic: str, t: float, data: bytes, fmt: str = "png",
                         frame_id: str = "camera") -> None:
        """Write a sensor_msgs/CompressedImage of encoded bytes ``data``."""
        msg = self.T["sensor_msgs/msg/CompressedImage"](header=self.header(t, frame_id), format=fmt,
                                                        data=np.frombuffer(data, np.uint8))
        self.write(topic, msg, t)

    def camera_info(self, topic: str, t: float, K: np.ndarray, width: int, height: int,
                    P: np.ndarray | None = None, frame_id: str = "camera") -> None:
        """Write a sensor_msgs/CameraInfo (no distortion; P defaults to [K | 0])."""
        K = np.asarray(K, dtype=np.float64).reshape(3, 3)
        P = np.hstack([K, np.zeros((3, 1))]) if P is None else np.asarray(P, dtype=np.float64).reshape(3, 4)
        roi = self.T["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
        arrays = {"d": np.zeros(5), "k": K.ravel(), "r": np.eye(3).ravel(), "p": P.ravel()}
        if self.ros1:
            arrays = {k.upper(): v for k, v in arrays.items()}
        msg = self.T["sensor_msgs/msg/CameraInfo"](header=self.header(t, frame_id), height=int(height),
                                                   width=int(width), distortion_model="plumb_bob", binning_x=0,
                                                   binning_y=0, roi=roi, **arrays)
        self.write(topic, msg, t)

    def close(self) -> None:
        """Finish and close the bag."""
        self._w.close()

    def __enter__(self) -> "BagWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
