"""
2D kd-tree and ICP scan matching (private; use holoscene.registration)
"""
from __future__ import annotations
import numpy
import numpy.typing
import typing
__all__: list[str] = ['ICPTarget', 'KdTree2D', 'icp2d']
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
def icp2d(source: numpy.ndarray, target: ICPTarget, T_init: numpy.ndarray, method: str, max_correspondence_distance: typing.SupportsFloat | typing.SupportsIndex, trim_fraction: typing.SupportsFloat | typing.SupportsIndex, max_iterations: typing.SupportsInt | typing.SupportsIndex, tolerance_translation: typing.SupportsFloat | typing.SupportsIndex, tolerance_rotation: typing.SupportsFloat | typing.SupportsIndex, min_inlier_ratio: typing.SupportsFloat | typing.SupportsIndex, min_inliers: typing.SupportsInt | typing.SupportsIndex, max_rmse: typing.SupportsFloat | typing.SupportsIndex, min_degeneracy: typing.SupportsFloat | typing.SupportsIndex) -> dict:
    """
    2D ICP of source (N, 2) onto a prepared ICPTarget; returns a dict of results.
    """
