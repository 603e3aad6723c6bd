"""RGB-D odometry (system B, level 0): camera poses of a sequence without ground truth.

:class:`RgbdOdometry` aligns each frame to the last keyframe with OpenCV's contrib rgbd module (C++ core,
``cpp/src/rgbd``), starting from a constant-velocity guess, and takes a new keyframe when the camera moved
``keyframe_translation`` or turned ``keyframe_rotation_deg`` away from it (or the keyframe was lost).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..config import Config, option

__all__ = ["RgbdOdometryConfig", "RgbdOdometry", "odometry_available"]


def odometry_available() -> bool:
    """True when the core was built with OpenCV's rgbd module."""
    from .._core import rgbd as _r

    return bool(_r.odometry_available())


@dataclass
class RgbdOdometryConfig(Config):
    """Settings of :class:`RgbdOdometry` (holoscene/rgbd/odometry.hpp)."""

    method: Literal["icp", "rgbd", "rgbd_icp"] = option("icp", doc="depth ICP, photometric (weak on plain walls), or both")
    min_depth: float = option(0.3, gt=0)
    max_depth: float = option(6.0, gt=0)
    max_depth_diff: float = option(0.07, gt=0, doc="correspondence gate along z (m)")
    max_points_part: float = option(0.07, gt=0, le=1, doc="share of the pixels used")
    keyframe_translation: float = option(0.25, gt=0, doc="new keyframe after this motion (m) ...")
    keyframe_rotation_deg: float = option(15.0, gt=0, doc="... or this rotation (deg)")


class RgbdOdometry:
    """Poses T_first_cam of consecutive RGB-D frames (the first frame is the identity)."""

    def __init__(self, K: np.ndarray, config: RgbdOdometryConfig | None = None) -> None:
        from .._core import rgbd as _r

        self.config = config or RgbdOdometryConfig()
        c = _r.RgbdOdometryConfig()
        for k, v in self.config.to_dict().items():
            setattr(c, k, v)
        self._odo = _r.RgbdOdometry(np.asarray(K, dtype=np.float64).reshape(3, 3), c)
        self.failures = 0

    def track(self, rgb: np.ndarray, depth: np.ndarray) -> np.ndarray:
        """Add a frame ((H, W, 3) RGB or (H, W) grey uint8, depth (H, W) metres) and return T_first_cam."""
        img = np.asarray(rgb)
        if img.ndim == 3:
            import cv2

            img = cv2.cvtColor(np.ascontiguousarray(img), cv2.COLOR_RGB2GRAY)
        T, ok, _ = self._odo.track(np.ascontiguousarray(img, dtype=np.uint8),
                                   np.ascontiguousarray(depth, dtype=np.float32))
        self.failures += 0 if ok else 1
        return np.asarray(T)

    @property
    def keyframes(self) -> int:
        """Number of keyframes so far."""
        return int(self._odo.keyframes)
