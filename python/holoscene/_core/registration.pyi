"""
2D kd-tree and ICP scan matching (private; use holoscene.registration)
"""
from __future__ import annotations
import numpy
import numpy.typing
import typing
__all__: list[str] = ['ICP2DConfig', 'ICPTarget', 'KdTree2D', 'icp2d', 'voxel_downsample']
class KdTree2D:
    """
    Static 2D kd-tree over (N, 2) float64 points.
    """
    def __init__(self, points: numpy.ndarray, leaf_size: typing.SupportsInt | typing.SupportsIndex = 8) -> None:
        ...
    def __len__(self) -> int:
        ...
    def knn(self, queries: numpy.ndarray, k: typing.SupportsInt | typing.SupportsIndex) -> tuple[numpy.typing.NDArray[numpy.int64], numpy.typing.NDArray[numpy.float64]]:
        """
        k nearest points of every query, sorted: (index (M, k), distance (M, k)), -1/inf padding.
        """
    def nearest(self, queries: numpy.ndarray, max_distance: typing.SupportsFloat | typing.SupportsIndex = ...) -> tuple[numpy.typing.NDArray[numpy.int64], numpy.typing.NDArray[numpy.float64]]:
        """
        Nearest point of every query: (index int64 (M,), distance (M,)); -1/inf when none within max_distance.
        """
class ICPTarget:
    """
    A prepared ICP target (kd-tree + optional PCA normals), reusable across sources.
    """
    def __init__(self, points: numpy.ndarray, normal_neighbors: typing.SupportsInt | typing.SupportsIndex = 8) -> None:
        ...
    def __len__(self) -> int:
        ...
    def normal_valid(self) -> numpy.typing.NDArray[numpy.bool]:
        """
        Whether each point's neighbourhood is line-like enough for a normal (N,) bool.
        """
    def normals(self) -> numpy.typing.NDArray[numpy.float64]:
        """
        Unit normals (N, 2).
        """
    @property
    def has_normals(self) -> bool:
        ...
class ICP2DConfig:
    method: str
    def __init__(self) -> None:
        ...
    def validate(self) -> None:
        """
        Raise ValueError naming the first field out of its range.
        """
    @property
    def max_correspondence_distance(self) -> float:
        ...
    @max_correspondence_distance.setter
    def max_correspondence_distance(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def max_iterations(self) -> int:
        ...
    @max_iterations.setter
    def max_iterations(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def max_rmse(self) -> float:
        ...
    @max_rmse.setter
    def max_rmse(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def min_degeneracy(self) -> float:
        ...
    @min_degeneracy.setter
    def min_degeneracy(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def min_inlier_ratio(self) -> float:
        ...
    @min_inlier_ratio.setter
    def min_inlier_ratio(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def min_inliers(self) -> int:
        ...
    @min_inliers.setter
    def min_inliers(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def tolerance_rotation(self) -> float:
        ...
    @tolerance_rotation.setter
    def tolerance_rotation(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def tolerance_translation(self) -> float:
        ...
    @tolerance_translation.setter
    def tolerance_translation(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def trim_fraction(self) -> float:
        ...
    @trim_fraction.setter
    def trim_fraction(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
def icp2d(source: numpy.ndarray, target: ICPTarget, T_init: numpy.ndarray, config: ICP2DConfig) -> dict:
    """
    2D ICP of source (N, 2) onto a prepared ICPTarget; returns a dict of results.
    """
def voxel_downsample(points: numpy.ndarray, voxel: typing.SupportsFloat | typing.SupportsIndex) -> numpy.typing.NDArray[numpy.float64]:
    """
    The first point of every voxel-sized square cell of points (N, 2), in input order (M, 2).
    """
