"""3D occupancy with OctoMap (Debian liboctomap through the C++ core); `.bt` files octovis can open."""
from __future__ import annotations

import contextlib
import os
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from .. import _core
from .._validation import number as _number
from .sensor_model import SensorProbabilities

__all__ = ["OctoMapConfig", "OctoMap3D"]


@dataclass
class OctoMapConfig(SensorProbabilities):
    """OctoMap's sensor model (the probabilities and defaults the 2D grid's
    :class:`~holoscene.grid.SensorModel` uses too) and occupancy threshold; the C++ core checks the rules
    when the config is built."""

    _CORE: ClassVar[Any] = _core.grid.OctoMapConfig

    occupancy_threshold: float = 0.5


def _points3(points, name: str) -> np.ndarray:
    p = np.ascontiguousarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"{name} must have shape (N, 3), got {p.shape}")
    return p


class OctoMap3D:
    """A 3D probabilistic occupancy octree (OctoMap OcTree); ``resolution`` (the voxel size in metres) in
    [1e-6, 1e6]."""

    def __init__(self, resolution: float, config: OctoMapConfig | None = None):
        resolution = _number(resolution, "resolution")
        self._config = config if config is not None else OctoMapConfig()
        self._m = _core.grid.OctoMap3D(resolution, self._config.validate()._to_core())

    @classmethod
    def load(cls, path: str | os.PathLike, config: OctoMapConfig | None = None) -> "OctoMap3D":
        """Read a binary `.bt` file (OSError if it cannot be read). A `.bt` file stores no sensor model: the
        map gets ``config`` (default: OctoMap's defaults)."""
        obj = cls(0.1, config)
        obj.read(path)
        return obj

    def read(self, path: str | os.PathLike) -> None:
        """Replace this map's tree by a `.bt` file's contents, keeping this map's sensor model (OSError if
        it cannot be read)."""
        self._m.read(os.fspath(path))

    def write(self, path: str | os.PathLike) -> None:
        """Write a binary `.bt` file atomically (OcTree::writeBinary; octovis-compatible)."""
        from ..io.atomic import commit, temporary_path

        tmp = temporary_path(path)  # named so that a later write removes it if this process dies
        try:
            self._m.write(os.fspath(tmp))
            commit(tmp, path)
        except BaseException:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
            raise

    def insert_cloud(self, points, sensor_origin, max_range: float = -1.0) -> None:
        """Insert a point cloud (N, 3) seen from ``sensor_origin``: free along the rays, occupied at the
        end points; rays longer than ``max_range`` (> 0) only clear space up to it. The tree nodes the cloud
        can add are checked against the memory budget first (:meth:`check_insert_cloud`)."""
        self._m.insert_cloud(_points3(points, "points"), np.asarray(sensor_origin, dtype=np.float64),
                             float(max_range))

    def check_insert_cloud(self, points, sensor_origin, max_range: float = -1.0) -> None:
        """Raise what :meth:`insert_cloud` would raise for this cloud, without inserting it: ValueError for
        bad points, origin or range, or when the voxels it can touch (at most the voxels its rays step
        through, at most its bounding box of voxels) with their tree nodes would need more than the memory
        budget (``holoscene.set_memory_limit``), naming the bytes."""
        self._m.check_insert(_points3(points, "points"), np.asarray(sensor_origin, dtype=np.float64),
                             float(max_range))

    def insert_ray(self, origin, end, max_range: float = -1.0) -> None:
        """Insert one ray: free up to ``end``, occupied at ``end`` (``max_range`` as OctoMap's insertRay;
        <= 0: no limit; NaN, or an origin or reached end outside OctoMap's key range, is a ValueError)."""
        self._m.insert_ray(np.asarray(origin, dtype=np.float64), np.asarray(end, dtype=np.float64), float(max_range))

    def occupancy(self, points) -> np.ndarray:
        """Occupancy probability of the voxel at each point (N,), NaN where unknown."""
        return self._m.occupancy(_points3(points, "points"))

    def is_occupied(self, points) -> np.ndarray:
        """(N,) bool: known and above the occupancy threshold."""
        p = self.occupancy(points)
        return np.nan_to_num(p, nan=0.0) > self._m.occupancy_threshold

    def is_free(self, points) -> np.ndarray:
        """(N,) bool: known and at or below the occupancy threshold."""
        p = self.occupancy(points)
        return np.isfinite(p) & (p <= self._m.occupancy_threshold)

    def occupied_centers(self) -> np.ndarray:
        """(M, 3) centres of the occupied voxels (finest resolution)."""
        return self._m.occupied_centers()

    def free_centers(self) -> np.ndarray:
        """(M, 3) centres of the free voxels (finest resolution)."""
        return self._m.free_centers()

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(min, max) corners of the known space."""
        lo, hi = self._m.bounds()
        return np.asarray(lo), np.asarray(hi)

    @property
    def resolution(self) -> float:
        """Leaf size (m)."""
        return self._m.resolution

    @property
    def size(self) -> int:
        """Number of tree nodes."""
        return int(self._m.size)

    @property
    def num_leaves(self) -> int:
        """Number of leaf nodes of the tree."""
        return int(self._m.num_leaves)

    @property
    def config(self) -> OctoMapConfig:
        """The configuration of the map."""
        return self._config

    def __len__(self) -> int:
        return self.size

    def __repr__(self) -> str:
        return f"OctoMap3D(resolution={self.resolution:g}, nodes={self.size}, leaves={self.num_leaves})"
