"""
3D boxes and gravity from RGB-D frames (private; use holoscene.cloud)
"""
from __future__ import annotations
import numpy
import numpy.typing
import typing
__all__: list[str] = ['GravityConfig', 'ObjectBoxConfig', 'estimate_gravity', 'fit_object_boxes']
class ObjectBoxConfig:
    """
    Settings of fit_object_boxes (holoscene/cloud/object_box.hpp).
    """
    one_owner: bool
    def __init__(self) -> None:
        ...
    @property
    def centre_fraction(self) -> float:
        ...
    @centre_fraction.setter
    def centre_fraction(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def cluster_spacing(self) -> float:
        ...
    @cluster_spacing.setter
    def cluster_spacing(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def cluster_tolerance(self) -> float:
        ...
    @cluster_tolerance.setter
    def cluster_tolerance(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def floor_fraction(self) -> float:
        ...
    @floor_fraction.setter
    def floor_fraction(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def max_depth(self) -> float:
        ...
    @max_depth.setter
    def max_depth(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def max_points(self) -> int:
        ...
    @max_points.setter
    def max_points(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def max_walls(self) -> int:
        ...
    @max_walls.setter
    def max_walls(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def min_cluster_points(self) -> int:
        ...
    @min_cluster_points.setter
    def min_cluster_points(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def min_depth(self) -> float:
        ...
    @min_depth.setter
    def min_depth(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def min_plane_fraction(self) -> float:
        ...
    @min_plane_fraction.setter
    def min_plane_fraction(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def outlier_neighbours(self) -> int:
        ...
    @outlier_neighbours.setter
    def outlier_neighbours(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def outlier_stddev(self) -> float:
        ...
    @outlier_stddev.setter
    def outlier_stddev(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def plane_band(self) -> float:
        ...
    @plane_band.setter
    def plane_band(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def refit_bridge(self) -> int:
        ...
    @refit_bridge.setter
    def refit_bridge(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def wall_band(self) -> float:
        ...
    @wall_band.setter
    def wall_band(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def wall_band_quadratic(self) -> float:
        ...
    @wall_band_quadratic.setter
    def wall_band_quadratic(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def wall_front(self) -> float:
        ...
    @wall_front.setter
    def wall_front(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def wall_min_fraction(self) -> float:
        ...
    @wall_min_fraction.setter
    def wall_min_fraction(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def wall_outside(self) -> float:
        ...
    @wall_outside.setter
    def wall_outside(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
class GravityConfig:
    """
    Settings of estimate_gravity (holoscene/cloud/gravity.hpp).
    """
    def __init__(self) -> None:
        ...
    @property
    def distance_threshold(self) -> float:
        ...
    @distance_threshold.setter
    def distance_threshold(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def iterations(self) -> int:
        ...
    @iterations.setter
    def iterations(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def max_depth(self) -> float:
        ...
    @max_depth.setter
    def max_depth(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def max_planes(self) -> int:
        ...
    @max_planes.setter
    def max_planes(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def max_points(self) -> int:
        ...
    @max_points.setter
    def max_points(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def max_tilt_deg(self) -> float:
        ...
    @max_tilt_deg.setter
    def max_tilt_deg(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def min_depth(self) -> float:
        ...
    @min_depth.setter
    def min_depth(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def min_inlier_fraction(self) -> float:
        ...
    @min_inlier_fraction.setter
    def min_inlier_fraction(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def seed(self) -> int:
        ...
    @seed.setter
    def seed(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
def estimate_gravity(depth: numpy.ndarray, K: numpy.ndarray, prior_up_cam: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[3, 1]"], config: GravityConfig) -> dict:
    """
    Up direction in the camera frame from the horizontal planes of a depth image: dict of valid, up_cam, floor_height, inlier_fraction, planes.
    """
def fit_object_boxes(depth: numpy.ndarray, rgb: typing.Any, K: numpy.ndarray, T_world_cam: numpy.ndarray, boxes: numpy.ndarray, config: ObjectBoxConfig) -> dict:
    """
    Upright world boxes of the 2D boxes (N, 4): dict of valid, center, size, yaw, mean_rgb, points arrays.
    """
