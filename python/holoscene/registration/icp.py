"""2D ICP: typed wrapper over the C++ kernel."""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Union

import numpy as np

from .. import _core
from .._validation import reject_unknown_fields

_reg = _core.registration

__all__ = ["ICPConfig", "ICPResult", "ICPTarget", "KdTree2D", "icp2d", "se2", "se2_params"]

METHODS = ("point_to_line", "point_to_point")


def se2(x: float, y: float, theta: float) -> np.ndarray:
    """3x3 homogeneous SE(2) matrix of a translation (x, y) and rotation theta (rad)."""
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s, x], [s, c, y], [0.0, 0.0, 1.0]])


def se2_params(T: np.ndarray) -> tuple[float, float, float]:
    """(x, y, theta) of a 3x3 SE(2) matrix."""
    T = np.asarray(T, dtype=np.float64)
    return float(T[0, 2]), float(T[1, 2]), math.atan2(T[1, 0], T[0, 0])


def _as_points(a, name: str, check_finite: bool = True) -> np.ndarray:
    try:
        arr = np.asarray(a, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be an (N, 2) array of numbers: {exc}") from None
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"{name} must have shape (N, 2), got {arr.shape}")
    if arr.shape[0] == 0:
        raise ValueError(f"{name} must not be empty, got shape {arr.shape}")
    if check_finite and not np.isfinite(arr).all():
        bad = int(np.flatnonzero(~np.all(np.isfinite(arr), axis=1))[0])
        raise ValueError(f"{name} must be finite, got NaN/inf at row {bad}")
    return arr if arr.flags.c_contiguous else np.ascontiguousarray(arr)


def _as_se2(T, name: str) -> np.ndarray:
    """Shape check here; the C++ side checks finiteness and rigidity (ValueError naming ``name``)."""
    arr = np.asarray(T, dtype=np.float64)
    if arr.shape != (3, 3):
        raise ValueError(f"{name} must be a 3x3 SE(2) matrix, got shape {arr.shape}")
    return arr if arr.flags.c_contiguous else np.ascontiguousarray(arr)


def _check_rigid(arr: np.ndarray, name: str) -> np.ndarray:
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite, got NaN/inf entries")
    R = arr[:2, :2]
    det = R[0, 0] * R[1, 1] - R[0, 1] * R[1, 0]
    if (np.abs(R.T @ R - np.eye(2)).max() > 1e-6 or abs(det - 1.0) > 1e-6
            or np.abs(arr[2] - [0.0, 0.0, 1.0]).max() > 1e-6):
        raise ValueError(f"{name} must be a rigid SE(2) transform (orthonormal rotation, det +1, last row 0 0 1), "
                         f"got {arr.tolist()}")
    return arr


class KdTree2D:
    """Static 2D kd-tree (C++). ``nearest(queries)`` and ``knn(queries, k)`` return (indices, distances)."""

    def __init__(self, points, leaf_size: int = 8) -> None:
        self.points = _as_points(points, "points")
        if leaf_size < 1:
            raise ValueError(f"leaf_size must be >= 1, got {leaf_size}")
        self._tree = _reg.KdTree2D(self.points, int(leaf_size))

    def __len__(self) -> int:
        return len(self._tree)

    def nearest(self, queries, max_distance: float = math.inf) -> tuple[np.ndarray, np.ndarray]:
        """Nearest neighbour of each query (M, 2): indices int64 (M,) (-1 if none within max_distance), distances."""
        q = np.ascontiguousarray(np.asarray(queries, dtype=np.float64))
        if q.ndim != 2 or q.shape[1] != 2:
            raise ValueError(f"queries must have shape (M, 2), got {q.shape}")
        return self._tree.nearest(q, float(max_distance))

    def knn(self, queries, k: int) -> tuple[np.ndarray, np.ndarray]:
        """k nearest neighbours of each query: indices (M, k), distances (M, k), sorted, padded with -1/inf."""
        q = np.ascontiguousarray(np.asarray(queries, dtype=np.float64))
        if q.ndim != 2 or q.shape[1] != 2:
            raise ValueError(f"queries must have shape (M, 2), got {q.shape}")
        return self._tree.knn(q, int(k))


class ICPTarget:
    """A prepared ICP target (kd-tree + PCA normals from ``normal_neighbors`` neighbours), reusable across
    many ``icp2d`` calls (scan-to-map)."""

    def __init__(self, points, normal_neighbors: int = 8) -> None:
        self.points = _as_points(points, "target")
        if normal_neighbors != 0 and not 3 <= normal_neighbors <= 64:
            raise ValueError(f"normal_neighbors must be 0 (no normals) or in 3..64, got {normal_neighbors}")
        self.normal_neighbors = int(normal_neighbors)
        self._target = _reg.ICPTarget(self.points, self.normal_neighbors)

    def __len__(self) -> int:
        return len(self._target)

    @property
    def has_normals(self) -> bool:
        return bool(self._target.has_normals)

    def normals(self) -> np.ndarray:
        """Unit normals (N, 2)."""
        return self._target.normals()

    def normal_valid(self) -> np.ndarray:
        """(N,) bool: which points have a line-like neighbourhood (usable normal)."""
        return self._target.normal_valid()


@dataclass
class ICPConfig:
    """Settings of :func:`icp2d` (see there)."""

    method: str = "point_to_line"
    max_correspondence_distance: float = 0.5
    trim_fraction: float = 0.9
    max_iterations: int = 50
    tolerance_translation: float = 1e-4
    tolerance_rotation: float = 1e-4
    min_inlier_ratio: float = 0.3
    min_inliers: int = 10
    max_rmse: float | None = None
    min_degeneracy: float = 1e-2
    normal_neighbors: int = 8

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "ICPConfig":
        reject_unknown_fields(cls, d)
        return cls(**d)


@dataclass
class ICPResult:
    """Outcome of :func:`icp2d`. ``converged`` is True only if the last update fell below the tolerance AND
    there are enough inliers (count and ratio) AND the rmse is at most ``max_rmse`` AND (point-to-line) the
    geometry constrains all three degrees of freedom; ``status`` says which test failed otherwise."""

    T_target_source: np.ndarray
    iterations: int
    inlier_ratio: float
    rmse: float
    converged: bool
    num_inliers: int
    degeneracy: float = 1.0
    status: str = ""
    config: ICPConfig = field(default_factory=ICPConfig, repr=False)

    @property
    def xytheta(self) -> tuple[float, float, float]:
        """(x, y, theta) of ``T_target_source``."""
        return se2_params(self.T_target_source)


TargetLike = Union[np.ndarray, ICPTarget]


def icp2d(source, target: TargetLike, T_init=None, method: str = "point_to_line", *,
          max_correspondence_distance: float = 0.5, trim_fraction: float = 0.9, max_iterations: int = 50,
          tolerance: float | None = None, tolerance_translation: float = 1e-4, tolerance_rotation: float = 1e-4,
          min_inlier_ratio: float = 0.3, min_inliers: int = 10, max_rmse: float | None = None,
          min_degeneracy: float = 1e-2, normal_neighbors: int = 8,
          config: ICPConfig | None = None) -> ICPResult:
    """Register 2D points ``source`` (N, 2) onto ``target`` ((M, 2) array or a prepared :class:`ICPTarget`).

    Args:
        T_init: initial 3x3 SE(2) guess of ``T_target_source`` (e.g. from odometry); identity if None.
        method: ``"point_to_line"`` (Gauss-Newton on target normals from the PCA of ``normal_neighbors``
            neighbours) or ``"point_to_point"`` (closed-form 2D Umeyama per iteration).
        max_correspondence_distance: pairs farther apart (m) are rejected.
        trim_fraction: keep this fraction (0, 1] of the closest gated pairs each iteration.
        tolerance: if given, sets both ``tolerance_translation`` (m) and ``tolerance_rotation`` (rad).
        min_inlier_ratio, min_inliers, max_rmse (None: 0.4 * max_correspondence_distance), min_degeneracy:
            the conditions ``converged`` requires besides a small final update.
        config: an :class:`ICPConfig` overriding all the keyword settings.

    Raises ValueError for bad shapes, NaN, a non-rigid ``T_init`` or invalid settings (naming the argument).
    Hopeless inputs (no overlap, too few points, degenerate geometry) give ``converged=False``.

    Point-to-line needs target neighbourhoods that look like lines: the ``normal_neighbors`` nearest points must
    span clearly more than the range noise. Downsample very dense, noisy targets first (e.g.
    :func:`holoscene.registration.voxel_downsample`), otherwise few normals are usable and the result is
    (rightly) not converged. The GIL is released during the C++ call.
    """
    if config is None:
        if tolerance is not None:
            tolerance_translation = tolerance_rotation = float(tolerance)
        config = ICPConfig(method=method, max_correspondence_distance=max_correspondence_distance,
                           trim_fraction=trim_fraction, max_iterations=max_iterations,
                           tolerance_translation=tolerance_translation, tolerance_rotation=tolerance_rotation,
                           min_inlier_ratio=min_inlier_ratio, min_inliers=min_inliers, max_rmse=max_rmse,
                           min_degeneracy=min_degeneracy, normal_neighbors=normal_neighbors)
    c = config
    if c.method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {c.method!r}")
    src = _as_points(source, "source", check_finite=False)  # C++ reports the first non-finite row
    if isinstance(target, ICPTarget):
        core_target = target._target
        if c.method == "point_to_line" and not target.has_normals:
            raise ValueError("target: point_to_line needs an ICPTarget built with normal_neighbors >= 3")
    else:
        k = c.normal_neighbors if c.method == "point_to_line" else 0
        if k != 0 and not 3 <= k <= 64:
            raise ValueError(f"normal_neighbors must be 0 (no normals) or in 3..64, got {k}")
        core_target = _reg.ICPTarget(_as_points(target, "target"), int(k))
    T0 = np.eye(3) if T_init is None else _as_se2(T_init, "T_init")
    if isinstance(c.max_iterations, bool) or int(c.max_iterations) != c.max_iterations:
        raise ValueError(f"max_iterations must be an int, got {c.max_iterations!r}")
    out = _reg.icp2d(src, core_target, T0, c.method, float(c.max_correspondence_distance), float(c.trim_fraction),
                     int(c.max_iterations), float(c.tolerance_translation), float(c.tolerance_rotation),
                     float(c.min_inlier_ratio), int(c.min_inliers), -1.0 if c.max_rmse is None else float(c.max_rmse),
                     float(c.min_degeneracy))
    return ICPResult(T_target_source=np.asarray(out["T_target_source"]), iterations=int(out["iterations"]),
                     inlier_ratio=float(out["inlier_ratio"]), rmse=float(out["rmse"]),
                     converged=bool(out["converged"]), num_inliers=int(out["num_inliers"]),
                     degeneracy=float(out["degeneracy"]), status=str(out["status"]), config=c)
