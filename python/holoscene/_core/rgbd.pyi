"""
RGB-D odometry (private; use holoscene.rgbd)
"""
from __future__ import annotations
import numpy
import numpy.typing
import typing
__all__: list[str] = ['RgbdOdometry', 'RgbdOdometryConfig', 'odometry_available']
class RgbdOdometryConfig:
    """
    Settings of RgbdOdometry (holoscene/rgbd/odometry.hpp).
    """
    method: str
    def __init__(self) -> None:
        ...
    @property
    def keyframe_rotation_deg(self) -> float:
        ...
    @keyframe_rotation_deg.setter
    def keyframe_rotation_deg(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def keyframe_translation(self) -> float:
        ...
    @keyframe_translation.setter
    def keyframe_translation(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def max_depth(self) -> float:
        ...
    @max_depth.setter
    def max_depth(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def max_depth_diff(self) -> float:
        ...
    @max_depth_diff.setter
    def max_depth_diff(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def max_points_part(self) -> float:
        ...
    @max_points_part.setter
    def max_points_part(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def min_depth(self) -> float:
        ...
    @min_depth.setter
    def min_depth(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
class RgbdOdometry:
    """
    Frame-to-keyframe RGB-D odometry; poses T_first_cam.
    """
    def __init__(self, K: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 3]"], config: RgbdOdometryConfig) -> None:
        ...
    def track(self, grey: numpy.ndarray, depth: numpy.ndarray) -> tuple[typing.Annotated[numpy.typing.NDArray[numpy.float64], "[4, 4]"], bool, bool]:
        """
        Adds a frame: (T_first_cam 4x4, aligned, new keyframe).
        """
    @property
    def frames(self) -> int:
        ...
    @property
    def keyframes(self) -> int:
        ...
def odometry_available() -> bool:
    """
    True when built with OpenCV's rgbd module.
    """
