"""Laser odometry: scan matching of successive laser scans (scan-to-map over recent keyframes, or
scan-to-keyframe), with the initial guess from odometry increments or a constant-velocity model."""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from .. import _core
from ..config import Config, option
from .icp import ICPConfig, ICPResult, ICPTarget, icp2d
from .se2 import as_se2, check_rigid, se2, se2_params

__all__ = ["scan_to_points", "voxel_downsample", "ScanMatcher", "LaserOdometryConfig", "OdometryStep",
           "LaserOdometry"]


def scan_to_points(ranges, angles, max_range: float | None = None, min_range: float = 0.0) -> np.ndarray:
    """Laser frame points (K, 2) of the valid returns of a scan (x forward, y left).

    Drops no-returns (``range >= max_range`` when max_range is given), ranges ``<= min_range`` and
    non-finite values. Raises ValueError if ranges and angles differ in length or are not 1-D.
    """
    r = np.asarray(ranges, dtype=np.float64)
    a = np.asarray(angles, dtype=np.float64)
    if r.ndim != 1 or a.ndim != 1:
        raise ValueError(f"ranges and angles must be 1-D, got shapes {r.shape} and {a.shape}")
    if r.shape != a.shape:
        raise ValueError(f"ranges and angles must have the same length, got {r.size} and {a.size}")
    ok = np.isfinite(r) & np.isfinite(a) & (r > min_range)
    if max_range is not None:
        ok &= r < max_range
    r, a = r[ok], a[ok]
    out = np.empty((len(r), 2))  # filled in place: np.stack's copies cost as much as the trigonometry
    np.multiply(r, np.cos(a), out=out[:, 0])
    np.multiply(r, np.sin(a), out=out[:, 1])
    return out


def voxel_downsample(points: np.ndarray, voxel: float) -> np.ndarray:
    """Keep the first point of every ``voxel``-sized square cell (order preserved). ValueError for points that
    are not finite."""
    if voxel <= 0 or len(points) == 0:
        return points
    return _core.registration.voxel_downsample(np.ascontiguousarray(points, dtype=np.float64), float(voxel))


def _transform(T: np.ndarray, pts: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(pts @ T[:2, :2].T + T[:2, 2])


def _pose_matrix(pose, name: str) -> np.ndarray:
    arr = np.asarray(pose, dtype=np.float64)
    if arr.shape == (3,):
        return se2(*arr.tolist())
    return check_rigid(as_se2(arr, name), name)


class ScanMatcher:
    """Registers one laser scan onto another (both given as ranges/angles), with an ICP config."""

    def __init__(self, config: ICPConfig | None = None, max_range: float | None = None, min_range: float = 0.0):
        self.config = config or ICPConfig()
        self.max_range = max_range
        self.min_range = min_range

    def match(self, source_ranges, source_angles, target_ranges, target_angles, T_init=None) -> ICPResult:
        """ICP of the source scan onto the target scan; ``T_target_source`` maps source-laser to target-laser."""
        src = scan_to_points(source_ranges, source_angles, self.max_range, self.min_range)
        tgt = scan_to_points(target_ranges, target_angles, self.max_range, self.min_range)
        if len(src) == 0 or len(tgt) == 0:
            raise ValueError(f"scans must have valid returns, got {len(src)} (source) and {len(tgt)} (target)")
        return icp2d(src, tgt, T_init, config=self.config)


@dataclass
class LaserOdometryConfig(Config):
    """Settings of :class:`LaserOdometry`."""

    icp: ICPConfig = field(default_factory=ICPConfig)
    mode: Literal["scan_to_map", "scan_to_scan"] = option(
        "scan_to_map", doc="scan_to_map (local map of recent keyframes) or scan_to_scan (last keyframe)")
    max_range: float | None = option(None, gt=0, allow_inf=True, doc="readings >= max_range are no-returns (dropped)")
    min_range: float = option(0.05, ge=0, doc="readings <= min_range are dropped")
    local_map_keyframes: int = option(10, ge=1, doc="keyframes kept in the local map (scan_to_map)")
    keyframe_distance: float = option(0.25, ge=0, doc="new keyframe after moving this far (m) ...")
    keyframe_angle: float = option(math.radians(10.0), ge=0, doc="... or turning this much (rad) since the last one")
    map_voxel: float = option(0.05, ge=0, doc="voxel (m) of the local map's downsampling (0: none)")
    max_correction_translation: float = option(
        1.0, gt=0, doc="an ICP result farther than this (m) from the prediction ...")
    max_correction_rotation: float = option(0.5, gt=0, doc="... or rotated more (rad) is rejected (prediction kept)")
    reset_after_failures: int = option(3, ge=0, doc="after this many ICP failures in a row the local map restarts "
                                                    "from the current scan at its predicted pose (0: never)")
    history: int | None = option(None, ge=1, doc="steps kept in .steps (null: all, as a log run needs; a robot "
                                                 "running for days bounds it: ~1 KB per scan otherwise)")


@dataclass
class OdometryStep:
    """Result of :meth:`LaserOdometry.update` for one scan."""

    index: int
    T_world_laser: np.ndarray  #: estimated 3x3 pose of the laser
    T_world_laser_predicted: np.ndarray  #: the initial guess (odometry increment / constant velocity)
    icp: ICPResult | None  #: None for the first scan or a scan without returns
    used_icp: bool  #: True if the pose comes from ICP (else from the prediction)
    keyframe: bool
    num_points: int
    timestamp: float | None = None

    @property
    def pose(self) -> tuple[float, float, float]:
        """(x, y, theta) of the laser."""
        return se2_params(self.T_world_laser)


class LaserOdometry:
    """Incremental laser odometry.

    ``update(ranges, angles, odom=...)`` registers the scan onto the local map (points of the last
    ``local_map_keyframes`` keyframes in the world frame) or onto the last keyframe, starting from the previous
    estimate moved by the odometry increment (``odom``: (x, y, theta) or 3x3 odometry pose of the laser) or, without
    odometry, by the last estimated motion. The first scan is placed at ``odom`` (or ``T_world_start``, identity).
    When ICP does not converge, or its correction of the prediction is implausibly large, the prediction is kept
    and the step says so (``used_icp=False``); after ``reset_after_failures`` failures in a row the local map is
    restarted from the current scan.
    """

    def __init__(self, config: LaserOdometryConfig | None = None, T_world_start=None) -> None:
        if config is not None and not isinstance(config, LaserOdometryConfig):
            raise ValueError(f"config must be a LaserOdometryConfig, got {type(config).__name__}")
        self.config = c = (config or LaserOdometryConfig()).validate()
        self._T_start = None if T_world_start is None else _pose_matrix(T_world_start, "T_world_start")
        self._keyframes: deque[np.ndarray] = deque(maxlen=1 if c.mode == "scan_to_scan" else c.local_map_keyframes)
        self._target: ICPTarget | None = None
        self._T_last: np.ndarray | None = None
        self._T_prev_last: np.ndarray | None = None
        self._odom_last: np.ndarray | None = None
        self._T_kf: np.ndarray | None = None
        self._T_kf_inv: np.ndarray | None = None
        self._failures = 0
        self._count = 0
        # every step, or the last ``history`` ones (memory stays flat on an endless stream; benchmarks/soak.py)
        self.steps: list[OdometryStep] | deque[OdometryStep] = [] if c.history is None else deque(maxlen=c.history)

    @property
    def poses(self) -> np.ndarray:
        """(K, 3, 3) laser poses of every scan so far (of the last ``config.history`` ones if bounded)."""
        return np.array([s.T_world_laser for s in self.steps]).reshape(-1, 3, 3)

    def local_map(self) -> np.ndarray:
        """Points (world frame) the next scan is matched against."""
        if not self._keyframes:
            return np.zeros((0, 2))
        if len(self._keyframes) == 1:
            return self._keyframes[0]
        # keyframes are stored downsampled: a cell's first point in the history is the first point of that cell
        # in its earliest keyframe, so this equals downsampling the raw history (each keyframe is done once)
        return voxel_downsample(np.concatenate(list(self._keyframes)), self.config.map_voxel)

    def _rebuild_target(self) -> None:
        pts = self.local_map()
        icp = self.config.icp
        self._target = ICPTarget(pts, icp.normal_neighbors if icp.method == "point_to_line" else 0) \
            if len(pts) >= 3 else None

    def _is_keyframe(self, T: np.ndarray) -> bool:
        if self._T_kf is None:
            return True
        D = self._T_kf_inv @ T
        x, y, th = se2_params(D)
        return math.hypot(x, y) >= self.config.keyframe_distance or abs(th) >= self.config.keyframe_angle

    def update(self, ranges, angles, odom=None, timestamp: float | None = None) -> OdometryStep:
        """Process one scan; returns its :class:`OdometryStep` (also appended to ``steps``)."""
        c = self.config
        pts = scan_to_points(ranges, angles, c.max_range, c.min_range)
        T_odom = None if odom is None else _pose_matrix(odom, "odom")
        # Prediction.
        if self._T_last is None:
            if T_odom is not None:
                T_pred = T_odom
            else:
                T_pred = np.eye(3) if self._T_start is None else self._T_start
        elif T_odom is not None and self._odom_last is not None:
            T_pred = self._T_last @ (np.linalg.inv(self._odom_last) @ T_odom)
        elif self._T_prev_last is not None:
            T_pred = self._T_last @ (np.linalg.inv(self._T_prev_last) @ self._T_last)
        else:
            T_pred = self._T_last
        T_pred = se2(*se2_params(T_pred))  # re-orthonormalise
        result = None
        used = False
        T = T_pred
        if self._target is not None and len(pts) > 0:
            result = icp2d(pts, self._target, T_pred, config=c.icp)
            if result.converged:
                D = np.linalg.inv(T_pred) @ result.T_target_source
                dx, dy, dth = se2_params(D)
                if math.hypot(dx, dy) <= c.max_correction_translation and abs(dth) <= c.max_correction_rotation:
                    T = result.T_target_source
                    used = True
        if used:
            self._failures = 0
        elif result is not None:  # ICP was tried and failed or was rejected
            self._failures += 1
        restart = (c.reset_after_failures > 0 and self._failures >= c.reset_after_failures and len(pts) >= 3)
        keyframe = len(pts) >= 3 and (self._target is None or restart or (used and self._is_keyframe(T)))
        if restart:
            self._keyframes.clear()  # the old map no longer matches: start a new one here
            self._failures = 0
        if keyframe:
            self._keyframes.append(voxel_downsample(_transform(T, pts), c.map_voxel))
            self._T_kf = T
            self._T_kf_inv = np.linalg.inv(T)  # once per keyframe, not per scan
            self._rebuild_target()
        step = OdometryStep(index=self._count, T_world_laser=T, T_world_laser_predicted=T_pred, icp=result,
                            used_icp=used, keyframe=keyframe, num_points=len(pts), timestamp=timestamp)
        self.steps.append(step)
        self._count += 1
        self._T_prev_last, self._T_last = self._T_last, T
        if T_odom is not None:
            self._odom_last = T_odom
        return step
