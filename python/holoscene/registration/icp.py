"""2D ICP: typed wrapper over the C++ kernel."""
from __future__ import annotations

import dataclasses
import math
import typing
from dataclasses import dataclass, field
from typing import Any, Literal, Union

import numpy as np

from .. import _core
from .se2 import as_points as _as_points, as_se2 as _as_se2, se2, se2_params
from ..config import Config, ConfigError, fill_core, option

_reg = _core.registration

__all__ = ["ICPConfig", "ICPResult", "ICPTarget", "KdTree2D", "icp2d", "se2", "se2_params"]

ICPMethod = Literal["point_to_line", "point_to_point"]
METHODS = typing.get_args(ICPMethod)


def _count(value, name: str) -> int:
    """A positive int that fits the C++ int (larger ones reached pybind as a TypeError)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name} must be an int, got {type(value).__name__}")
    if not 1 <= value <= 2**31 - 1:
        raise ValueError(f"{name} must be in [1, 2147483647], got {value}")
    return int(value)


class KdTree2D:
    """Static 2D kd-tree (C++). ``nearest(queries)`` and ``knn(queries, k)`` return (indices, distances)."""

    def __init__(self, points, leaf_size: int = 8) -> None:
        self.points = _as_points(points, "points")
        leaf_size = _count(leaf_size, "leaf_size")
        self._tree = _reg.KdTree2D(self.points, leaf_size)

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
        return self._tree.knn(q, _count(k, "k"))  # the result size is checked against the memory limit


class ICPTarget:
    """A prepared ICP target (search grid + PCA normals from ``normal_neighbors`` neighbours), reusable across
    many ``icp2d`` calls (scan-to-map)."""

    def __init__(self, points, normal_neighbors: int = 8) -> None:
        self.points = _as_points(points, "target")
        self.normal_neighbors = int(normal_neighbors)
        self._target = _reg.ICPTarget(self.points, self.normal_neighbors)

    def __len__(self) -> int:
        return len(self._target)

    @property
    def has_normals(self) -> bool:
        """True if normals were estimated (needed by point-to-line)."""
        return bool(self._target.has_normals)

    def normals(self) -> np.ndarray:
        """Unit normals (N, 2)."""
        return self._target.normals()

    def normal_valid(self) -> np.ndarray:
        """(N,) bool: which points have a line-like neighbourhood (usable normal)."""
        return self._target.normal_valid()


@dataclass
class ICPConfig(Config):
    """Settings of :func:`icp2d` (see there). The C++ core owns the range rules and checks them when the
    config is built."""

    method: ICPMethod = "point_to_line"
    max_correspondence_distance: float = 0.5
    trim_fraction: float = 0.9
    max_iterations: int = 50
    tolerance_translation: float = 1e-4
    tolerance_rotation: float = 1e-4
    min_inlier_ratio: float = 0.3
    min_inliers: int = 10
    max_rmse: float | None = option(None, doc="converged needs rmse <= this (None: 0.4 * max_correspondence_distance)")
    min_degeneracy: float = 1e-2
    normal_neighbors: int = option(8, doc="neighbours of a target normal: 0 (none) or 3..64")

    def check(self) -> None:
        if self.normal_neighbors != 0 and not 3 <= self.normal_neighbors <= 64:
            raise ConfigError("normal_neighbors", f"must be 0 (no normals) or in 3..64, got {self.normal_neighbors}")
        self._to_core()

    def _to_core(self):
        """The C++ struct of these values (validated there), shared by configs with equal values: icp2d runs
        once per scan and builds its config each time."""
        key = tuple(self.__dict__.values())  # the field values (a dataclass keeps nothing else there)
        core = _CORE_CACHE.get(key)
        if core is None:
            core = fill_core(_reg.ICP2DConfig(), ((k, -1.0 if getattr(self, k) is None else getattr(self, k))
                                                  for k in _CORE_FIELDS))
            core.validate()
            if len(_CORE_CACHE) < 256:
                _CORE_CACHE[key] = core
        return core


_FIELDS = tuple(f.name for f in dataclasses.fields(ICPConfig))
_CORE_FIELDS = tuple(n for n in _FIELDS if n != "normal_neighbors")
_CORE_CACHE: dict[tuple, Any] = {}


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


def icp2d(source, target: TargetLike, T_init=None, method: str | None = None, *, config: ICPConfig | None = None,
          tolerance: float | None = None, **settings) -> ICPResult:
    """Register 2D points ``source`` (N, 2) onto ``target`` ((M, 2) array or a prepared :class:`ICPTarget`).

    Args:
        T_init: initial 3x3 SE(2) guess of ``T_target_source`` (e.g. from odometry); identity if None.
        method: ``"point_to_line"`` (Gauss-Newton on target normals from the PCA of ``normal_neighbors``
            neighbours) or ``"point_to_point"`` (closed-form 2D Umeyama per iteration); default: the config's.
        config: an :class:`ICPConfig` (default ``ICPConfig()``).
        tolerance: if given, sets both ``tolerance_translation`` (m) and ``tolerance_rotation`` (rad).
        **settings: any :class:`ICPConfig` field, overriding ``config``: ``max_correspondence_distance`` (pairs
            farther apart are rejected), ``trim_fraction`` (keep this fraction (0, 1] of the closest gated pairs
            each iteration), ``max_iterations``, ``min_inlier_ratio``, ``min_inliers``, ``max_rmse`` (None:
            0.4 * max_correspondence_distance), ``min_degeneracy``: the conditions ``converged`` requires
            besides a small final update.

    Raises ValueError for bad shapes, NaN, a non-rigid ``T_init`` or invalid settings (naming the argument).
    Hopeless inputs (no overlap, too few points, degenerate geometry) give ``converged=False``.

    Point-to-line needs target neighbourhoods that look like lines: the ``normal_neighbors`` nearest points must
    span clearly more than the range noise. Downsample very dense, noisy targets first (e.g.
    :func:`holoscene.registration.voxel_downsample`), otherwise few normals are usable and the result is
    (rightly) not converged. The GIL is released during the C++ call.
    """
    if config is not None and not isinstance(config, ICPConfig):
        raise ValueError(f"config must be an ICPConfig, got {type(config).__name__}")
    if method is not None:
        settings["method"] = method
    if tolerance is not None:
        settings["tolerance_translation"] = settings["tolerance_rotation"] = tolerance
    unknown = [k for k in settings if k not in _FIELDS]
    if unknown:
        raise ValueError(f"icp2d got unknown settings {unknown}; ICPConfig has {', '.join(_FIELDS)}")
    if config is None:
        c = ICPConfig(**settings)  # validated as it is built
    elif settings:
        c = dataclasses.replace(config, **settings)
    else:
        c = config.validate()  # its fields may have changed since it was built
    src = _as_points(source, "source", check_finite=False)  # C++ reports the first non-finite row
    if isinstance(target, ICPTarget):
        core_target = target._target
        if c.method == "point_to_line" and not target.has_normals:
            raise ValueError("target: point_to_line needs an ICPTarget built with normal_neighbors >= 3")
    else:
        k = c.normal_neighbors if c.method == "point_to_line" else 0
        core_target = _reg.ICPTarget(_as_points(target, "target"), int(k))
    T0 = np.eye(3) if T_init is None else _as_se2(T_init, "T_init")
    out = _reg.icp2d(src, core_target, T0, c._to_core())
    return ICPResult(T_target_source=np.asarray(out["T_target_source"]), iterations=int(out["iterations"]),
                     inlier_ratio=float(out["inlier_ratio"]), rmse=float(out["rmse"]),
                     converged=bool(out["converged"]), num_inliers=int(out["num_inliers"]),
                     degeneracy=float(out["degeneracy"]), status=str(out["status"]), config=c)
