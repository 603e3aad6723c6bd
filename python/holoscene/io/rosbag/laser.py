"""LaserScan bags -> a :class:`~holoscene.io.carmen.CarmenLog`, so ``holoscene laser-map`` runs on a bag
exactly as on a CARMEN log.

* Scans: ``sensor_msgs/LaserScan`` (``--scan-topic``). Beam ``k`` has angle ``angle_min + k *
  angle_increment``. Ranges as REP 117 defines them: ``+inf`` and readings above ``range_max`` are no
  return (holoscene: ``+inf``), ``NaN``, ``-inf`` and readings below ``range_min`` are invalid (the beam is
  left out). The log's maximum range is the scans' ``range_max``.
* Robot poses: ``nav_msgs/Odometry`` (``--odom-topic``), interpolated to each scan stamp (linear in x, y and
  yaw; held at the first/last message outside their span); without odometry every base pose is the origin
  and ``has_odometry`` is False (``laser-map`` then uses its constant-velocity guess).
* Mounting: ``/tf_static`` (and ``/tf``) transforms chaining the odometry's ``child_frame_id`` (default
  ``base_link``) to the scan's ``frame_id``, projected to SE(2); identity when tf does not connect them.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np

from ..carmen import CarmenLog, LaserScan
from .messages import transform_matrix
from .reader import Bag, BagError, header_stamp

__all__ = ["SCAN", "ODOMETRY", "TF", "BagLaserLog", "read_laser_bag", "tf_tree", "lookup"]

SCAN = "sensor_msgs/msg/LaserScan"
ODOMETRY = "nav_msgs/msg/Odometry"
TF = "tf2_msgs/msg/TFMessage"


@dataclass
class BagLaserLog(CarmenLog):
    """A CarmenLog read from a bag, with the topics it came from."""

    scan_topic: str = ""
    odom_topic: str | None = None
    has_odometry: bool = False
    scan_frame: str = ""
    base_frame: str = ""
    invalid_beams: int = 0  #: NaN / -inf / below range_min readings left out
    mounting_from_tf: bool = False
    tf: dict = field(default_factory=dict, repr=False)  #: the bag's tf tree (:func:`tf_tree`), for other sensors


def tf_tree(transforms) -> dict[str, tuple[str, np.ndarray]]:
    """child -> (parent, 4x4 T_parent_child) from TransformStamped messages (the first of each child wins:
    a mounting is static)."""
    tree: dict[str, tuple[str, np.ndarray]] = {}
    for tf in transforms:
        child = str(tf.child_frame_id).lstrip("/")
        if child not in tree:
            tree[child] = (str(tf.header.frame_id).lstrip("/"), transform_matrix(tf.transform))
    return tree


def _to_root(tree, frame: str) -> dict[str, np.ndarray]:
    """ancestor -> T_ancestor_frame for ``frame`` and every ancestor."""
    out = {frame: np.eye(4)}
    T, f, seen = np.eye(4), frame, {frame}
    while f in tree:
        parent, T_pf = tree[f]
        if parent in seen:
            break  # a cycle: stop
        T = T_pf @ T
        out[parent] = T
        seen.add(parent)
        f = parent
    return out


def lookup(tree, target: str, source: str) -> np.ndarray | None:
    """4x4 T_target_source through the common ancestor, None when not connected."""
    a, b = _to_root(tree, target), _to_root(tree, source)
    common = next((f for f in a if f in b), None)
    if common is None:
        return None
    return np.linalg.inv(a[common]) @ b[common]


def _quat_yaw(x: float, y: float, z: float, w: float) -> float:
    """Yaw (rotation about z of the x axis) of a quaternion, normalised or not; NaN for a zero quaternion."""
    n2 = x * x + y * y + z * z + w * w
    if not n2 > 1e-18:
        return math.nan
    return math.atan2(2.0 * (w * z + x * y) / n2, 1.0 - 2.0 * (y * y + z * z) / n2)


def _yaw(T: np.ndarray) -> float:
    return math.atan2(T[1, 0], T[0, 0])


def _interp_poses(stamps: np.ndarray, xyt: np.ndarray, t: np.ndarray) -> np.ndarray:
    yaw = np.unwrap(xyt[:, 2])
    out = np.column_stack([np.interp(t, stamps, xyt[:, 0]), np.interp(t, stamps, xyt[:, 1]),
                           np.interp(t, stamps, yaw)])
    out[:, 2] = (out[:, 2] + math.pi) % (2 * math.pi) - math.pi
    return out


def _compose(base: tuple[float, float, float], m: tuple[float, float, float]) -> tuple[float, float, float]:
    x, y, th = base
    c, s = math.cos(th), math.sin(th)
    a = th + m[2]
    if not -math.pi <= a <= math.pi:
        a = math.atan2(math.sin(a), math.cos(a))
    return (x + c * m[0] - s * m[1], y + s * m[0] + c * m[1], a)


def read_laser_bag(path: str | os.PathLike, scan_topic: str | None = None, odom_topic: str | None = None,
                   progress: bool = False) -> BagLaserLog:
    """Read the scans, odometry and laser mounting of a bag (see the module docs) as a CarmenLog."""
    with Bag(path) as bag:
        scan_topic = bag.select([SCAN], "--scan-topic", scan_topic, "laser scans")
        odom_topic = bag.select([ODOMETRY], "--odom-topic", odom_topic, "odometry", required=False)
        tf_topics = [t for t in bag.of_types([TF])]
        scans_raw, odom, transforms = [], [], []
        base_frame = None
        for topic, _, msg in bag.messages([scan_topic] + ([odom_topic] if odom_topic else []) + tf_topics,
                                          progress, "reading scans"):
            if topic == scan_topic:
                scans_raw.append(msg)
            elif topic == odom_topic:
                p, q = msg.pose.pose.position, msg.pose.pose.orientation
                yaw = _quat_yaw(q.x, q.y, q.z, q.w)
                if not (math.isfinite(yaw) and math.isfinite(p.x) and math.isfinite(p.y)):
                    raise BagError(f"topic {odom_topic}: odometry message #{len(odom) + 1} has a non-finite pose "
                                   f"({p.x}, {p.y}; quaternion {q.x}, {q.y}, {q.z}, {q.w})")
                odom.append((header_stamp(msg), p.x, p.y, yaw))
                base_frame = base_frame or str(msg.child_frame_id).lstrip("/")
            else:
                transforms.extend(msg.transforms)
    if not scans_raw:
        raise BagError(f"{path}: topic {scan_topic} has no LaserScan messages")
    log = BagLaserLog(scan_topic=scan_topic, odom_topic=odom_topic, has_odometry=bool(odom))
    first = scans_raw[0]
    log.scan_frame = str(first.header.frame_id).lstrip("/")
    log.base_frame = base_frame or "base_link"
    log.tf = tf_tree(transforms)
    T_bl = lookup(log.tf, log.base_frame, log.scan_frame) if transforms else None
    log.mounting_from_tf = T_bl is not None
    log.mounting = (float(T_bl[0, 3]), float(T_bl[1, 3]), _yaw(T_bl)) if T_bl is not None else (0.0, 0.0, 0.0)
    range_max = float(first.range_max)
    if not (math.isfinite(range_max) and range_max > 0):
        raise BagError(f"topic {scan_topic}: range_max must be finite and > 0, got {range_max}")
    log.params["robot_front_laser_max"] = repr(range_max)
    stamps = np.array([header_stamp(m) for m in scans_raw])
    if odom:
        o = np.array(sorted(odom))
        base = _interp_poses(o[:, 0], o[:, 1:], stamps)
    else:
        base = np.zeros((len(stamps), 3))
    sizes = {len(m.ranges) for m in scans_raw}
    if 0 in sizes:
        k = next(i for i, m in enumerate(scans_raw) if len(m.ranges) == 0)
        raise BagError(f"topic {scan_topic}: scan #{k + 1} has no ranges")
    # REP 117 on all scans at once (one array per beam count): NaN, -inf and < range_min are invalid (the
    # comparison is False), +inf and > range_max are no-returns
    R = {n: np.array([m.ranges for m in scans_raw if len(m.ranges) == n], dtype=np.float64) for n in sizes}
    row = {n: 0 for n in sizes}
    angle_cache: dict[tuple[float, float, int], np.ndarray] = {}
    for n, Rn in R.items():
        lim = np.array([(m.range_min, m.range_max) for m in scans_raw if len(m.ranges) == n], dtype=np.float64)
        far = Rn > lim[:, 1:2]
        Rn[far] = np.inf
        R[n] = (Rn, Rn >= lim[:, 0:1])
    for k, (msg, t) in enumerate(zip(scans_raw, stamps)):
        n = len(msg.ranges)
        Rn, valid_n = R[n]
        r, valid = Rn[row[n]], valid_n[row[n]]
        row[n] += 1
        key = (float(msg.angle_min), float(msg.angle_increment), n)
        angles = angle_cache.get(key)
        if angles is None:
            amin, inc = key[0], key[1]
            if not (math.isfinite(inc) and math.isfinite(amin)) or (n > 1 and inc == 0):
                raise BagError(f"topic {scan_topic}: scan #{k + 1} has angle_min {amin} and angle_increment {inc}")
            angles = angle_cache[key] = amin + inc * np.arange(n)
        if valid.all():
            r, a = r.copy(), angles.copy()
        else:
            log.invalid_beams += int(n - np.count_nonzero(valid))
            if not valid.any():
                raise BagError(f"topic {scan_topic}: scan #{k + 1} at {t:.6f} has no valid reading")
            r, a = r[valid], angles[valid]
        b = (float(base[k, 0]), float(base[k, 1]), float(base[k, 2]))
        log.scans.append(LaserScan(ranges=r, angles=a, laser_pose=_compose(b, log.mounting),
                                   odom_pose=b, timestamp=float(t), line_number=k + 1, host="rosbag"))
    return log
