"""2D scan registration: kd-tree, ICP (point-to-point / point-to-line) and laser odometry.

The hot loops run in C++ (``holoscene._core.registration``) with the GIL released; this package owns the
typed public API::

    from holoscene.registration import icp2d, scan_to_points, LaserOdometry

    res = icp2d(source_xy, target_xy, T_init=T_odom, method="point_to_line", max_correspondence_distance=0.5)
    if res.converged:
        T_target_source = res.T_target_source
"""
from __future__ import annotations

from .icp import ICPConfig, ICPResult, ICPTarget, KdTree2D, icp2d, se2, se2_params
from .odometry import LaserOdometry, LaserOdometryConfig, OdometryStep, ScanMatcher, scan_to_points, voxel_downsample

__all__ = [
    "ICPConfig",
    "ICPResult",
    "ICPTarget",
    "KdTree2D",
    "icp2d",
    "se2",
    "se2_params",
    "scan_to_points",
    "voxel_downsample",
    "LaserOdometry",
    "LaserOdometryConfig",
    "OdometryStep",
    "ScanMatcher",
]
