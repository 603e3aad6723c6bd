"""Rigid-transform helpers shared by the simulated worlds (4x4 homogeneous poses, z up)."""
from __future__ import annotations

import math

import numpy as np

__all__ = ["rot_z", "pose", "pose_xy_yaw", "look_at"]


def rot_z(yaw: float) -> np.ndarray:
    """3x3 rotation by ``yaw`` radians about +z."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def pose(R: np.ndarray | None = None, t=(0.0, 0.0, 0.0)) -> np.ndarray:
    """4x4 pose from a rotation (None: identity) and a translation."""
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    T[:3, 3] = t
    return T


def pose_xy_yaw(x: float, y: float, yaw: float, z: float = 0.0) -> np.ndarray:
    """4x4 pose at (x, y, z) rotated by ``yaw`` about +z."""
    return pose(rot_z(yaw), (x, y, z))


def look_at(position, target, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """T_world_cam (OpenCV camera: x right, y down, z forward) at ``position`` looking at ``target``."""
    p, t = np.asarray(position, float), np.asarray(target, float)
    z = t - p
    z /= np.linalg.norm(z)
    x = np.cross(z, np.asarray(up, float))
    if np.linalg.norm(x) < 1e-9:
        x = np.array([1.0, 0.0, 0.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, y, z])
    T[:3, 3] = p
    return T
