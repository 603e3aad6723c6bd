"""2D log-odds occupancy grid (C++ hot path) with a vehicle-centred rolling mode."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar, Sequence

import numpy as np

from .. import _core
from .._validation import number as _number
from .sensor_model import SensorProbabilities
from .trinary import probabilities_to_trinary

__all__ = ["SensorModel", "OccupancyGrid", "logit", "probability"]


def logit(p):
    """Log-odds ``log(p / (1 - p))`` (scalar or array)."""
    p = np.asarray(p, dtype=np.float64)
    out = np.log(p / (1.0 - p))
    return float(out) if out.ndim == 0 else out


def probability(log_odds):
    """Probability ``1 / (1 + exp(-l))`` from log-odds (scalar or array)."""
    lo = np.asarray(log_odds, dtype=np.float64)
    out = 1.0 / (1.0 + np.exp(-lo))
    return float(out) if out.ndim == 0 else out


@dataclass
class SensorModel(SensorProbabilities):
    """Inverse sensor model of a range sensor: the probabilities shared with :class:`OctoMapConfig` (OctoMap's
    defaults) and what only the 2D grid uses.

    A return updates its cell with ``logit(prob_hit)``, every cell the beam crosses before it with
    ``logit(prob_miss)``; cells are clamped to ``[logit(clamp_min), logit(clamp_max)]``. Beams with
    ``range >= max_range`` (or ``inf``) are no-returns: they clear free space up to ``max_range`` only
    when ``clear_no_return`` is set. Beams shorter than ``min_range`` (>= 0) are ignored. The C++ core checks
    the rules when the model is built.
    """

    _CORE: ClassVar[Any] = _core.grid.SensorModel

    clear_no_return: bool = False
    min_range: float = 0.0


class OccupancyGrid:
    """A 2D log-odds occupancy grid.

    ``resolution`` metres per cell covering ``width_m`` x ``height_m``; ``origin`` is the world position
    of the grid's lower-left corner. Arrays are ``(H, W)``: row index = y (row 0 at ``origin[1]``),
    column index = x. Unobserved cells have log-odds 0 (probability 0.5).

    Rolling mode: :meth:`move` re-expresses the map in a new vehicle frame. Internally the map lives in a
    world-aligned buffer shifted by whole cells; the grid is looked up from it through the accumulated
    transform (nearest cell), so many small moves never blur or drift the map.
    """

    def __init__(self, resolution: float, width_m: float, height_m: float,
                 origin: Sequence[float] = (0.0, 0.0), model: SensorModel | None = None):
        resolution = _number(resolution, "resolution")
        width_m = _number(width_m, "width_m")
        height_m = _number(height_m, "height_m")
        o = np.asarray(origin, dtype=np.float64)
        if o.shape != (2,) or not np.all(np.isfinite(o)):
            raise ValueError(f"origin must be 2 finite numbers (x0, y0), got {origin!r}")
        self._model = model if model is not None else SensorModel()
        if not isinstance(self._model, SensorModel):
            raise ValueError(f"model must be a SensorModel, got {type(model).__name__}")
        self._g = _core.grid.OccupancyGrid(resolution, width_m, height_m, o, self._model.validate()._to_core())
        self._width_m, self._height_m = width_m, height_m

    # ---- geometry --------------------------------------------------------------------------------
    @property
    def resolution(self) -> float:
        """Cell size (m)."""
        return self._g.resolution

    @property
    def width(self) -> int:
        """Number of columns (x)."""
        return self._g.width

    @property
    def height(self) -> int:
        """Number of rows (y)."""
        return self._g.height

    @property
    def shape(self) -> tuple[int, int]:
        """(H, W)."""
        return (self._g.height, self._g.width)

    @property
    def origin(self) -> tuple[float, float]:
        """World (x, y) of the lower-left corner."""
        o = self._g.origin
        return (float(o[0]), float(o[1]))

    @property
    def model(self) -> SensorModel:
        """The inverse sensor model."""
        return self._model

    @property
    def update_count(self) -> int:
        """Total number of cell updates applied since construction."""
        return int(self._g.update_count)

    def same_geometry(self, other: "OccupancyGrid", tol: float = 1e-9) -> bool:
        """True when both grids have the same shape, resolution and origin."""
        return (self.shape == other.shape and abs(self.resolution - other.resolution) <= tol
                and np.allclose(self.origin, other.origin, atol=tol * max(1.0, self.resolution), rtol=0))

    def geometry_str(self) -> str:
        """Shape, resolution and origin as text (for messages)."""
        return f"shape {self.shape}, resolution {self.resolution:g}, origin {self.origin}"

    def like(self, model: SensorModel | None = None) -> "OccupancyGrid":
        """An empty grid with the same geometry (and model unless given)."""
        return OccupancyGrid(self.resolution, self.width * self.resolution, self.height * self.resolution,
                             self.origin, model if model is not None else self._model)

    def world_to_cell(self, points) -> np.ndarray:
        """World (x, y) -> integer cell (ix, iy), shape (..., 2); cells outside the grid are not clipped."""
        p = np.asarray(points, dtype=np.float64)
        if p.shape[-1:] != (2,):
            raise ValueError(f"points must have shape (2,) or (N, 2), got {p.shape}")
        if not np.isfinite(p).all():  # NaN or inf has no cell (and would cast to a garbage index)
            raise ValueError("points must be finite")
        return np.floor((p - np.asarray(self.origin)) / self.resolution).astype(np.int64)

    def cell_to_world(self, cells) -> np.ndarray:
        """Cell (ix, iy) -> world (x, y) of the cell centre, shape (..., 2)."""
        c = np.asarray(cells, dtype=np.float64)
        if c.shape[-1:] != (2,):
            raise ValueError(f"cells must have shape (2,) or (N, 2), got {c.shape}")
        return np.asarray(self.origin) + (c + 0.5) * self.resolution

    def contains_cell(self, cells) -> np.ndarray:
        """Boolean: is cell (ix, iy) inside the grid."""
        c = np.asarray(cells)
        return (c[..., 0] >= 0) & (c[..., 0] < self.width) & (c[..., 1] >= 0) & (c[..., 1] < self.height)

    # ---- updates ---------------------------------------------------------------------------------
    def insert_scan(self, ranges, angles, T_world_sensor, max_range: float) -> None:
        """Insert one range scan. ``T_world_sensor``: rigid 3x3 SE(2) or 4x4 SE(3) (beams in the sensor's
        x-y plane, projected onto the world x-y plane). Each cell gets at most one update per scan; hits
        take priority over misses. ``range >= max_range`` or ``inf``: no return."""
        max_range = _number(max_range, "max_range")
        self._g.insert_scan(ranges, angles, T_world_sensor, max_range)

    def insert_scans(self, ranges, angles, T_world_sensor, max_range: float) -> None:
        """Insert a batch of scans in one call: ``ranges`` (S, N), ``angles`` (N,) or (S, N), ``T_world_sensor``
        (S, 3, 3). Same result as S calls of :meth:`insert_scan`; all scans are validated first."""
        max_range = _number(max_range, "max_range")
        self._g.insert_scans(ranges, angles, T_world_sensor, max_range)

    def insert_points(self, points) -> None:
        """Hit-only update of the cells containing the world points (N, 2); each cell once."""
        self._g.insert_points(np.asarray(points, dtype=np.float64))

    def add_log_odds(self, delta) -> None:
        """Add a per-cell log-odds increment (H, W) with clamping; NaN or 0 entries are skipped."""
        self._g.add_log_odds(delta)

    def move(self, T_new_old) -> None:
        """Rolling step: the vehicle moved; old-frame points p are at ``T_new_old @ p`` in the new frame."""
        self._g.move(np.asarray(T_new_old, dtype=np.float64))

    def clear(self) -> None:
        """Forget every cell (geometry and rolling state are kept)."""
        self._g.clear()

    def set_parallel_min_cells(self, cells: int) -> None:
        """Scans crossing at least ``cells`` cells (estimated) are inserted on ``holoscene.get_num_threads()``
        threads, bit-identical to serial insertion (default 1,000,000: a usual laser scan stays serial)."""
        if isinstance(cells, bool) or not isinstance(cells, (int, np.integer)) or cells < 0:
            raise ValueError(f"cells must be an int >= 0, got {cells!r}")
        self._g.set_parallel_min_cells(int(cells))

    # ---- read-out --------------------------------------------------------------------------------
    def log_odds(self) -> np.ndarray:
        """(H, W) float32 log-odds: a read-only view (no copy) that keeps the grid alive."""
        return self._g.log_odds()

    def probabilities(self) -> np.ndarray:
        """(H, W) float32 occupancy probabilities (0.5 where unobserved)."""
        L = self._g.log_odds()
        return (1.0 / (1.0 + np.exp(-L))).astype(np.float32)

    def observed_mask(self) -> np.ndarray:
        """(H, W) bool: the cell received at least one update."""
        return self._g.observed().astype(bool)

    def occupied_mask(self, threshold: float = 0.5) -> np.ndarray:
        """(H, W) bool: observed and probability > threshold."""
        t = _number(threshold, "threshold")
        if not 0 < t < 1:
            raise ValueError(f"threshold must be in (0, 1), got {t}")
        return self.observed_mask() & (self._g.log_odds() > logit(t))

    def free_mask(self, threshold: float = 0.5) -> np.ndarray:
        """(H, W) bool: observed and probability < threshold."""
        t = _number(threshold, "threshold")
        if not 0 < t < 1:
            raise ValueError(f"threshold must be in (0, 1), got {t}")
        return self.observed_mask() & (self._g.log_odds() < logit(t))

    def trinary(self, occupied_thresh: float = 0.65, free_thresh: float = 0.196) -> np.ndarray:
        """(H, W) int8 cells in grid orientation: 1 occupied (p > occupied_thresh), 0 free (p < free_thresh),
        -1 otherwise or never observed (see :func:`holoscene.grid.probabilities_to_trinary`)."""
        o = _number(occupied_thresh, "occupied_thresh")
        f = _number(free_thresh, "free_thresh")
        return probabilities_to_trinary(self.probabilities(), o, f, self.observed_mask())

    def copy(self) -> "OccupancyGrid":
        """A non-rolling copy with the same geometry and cells."""
        return OccupancyGrid.from_log_odds(self, np.array(self.log_odds()), self.observed_mask())

    @classmethod
    def from_log_odds(cls, like: "OccupancyGrid", log_odds, observed=None,
                      model: SensorModel | None = None) -> "OccupancyGrid":
        """A grid with ``like``'s geometry holding the given log-odds (no clamping); ``observed`` defaults
        to ``log_odds != 0``."""
        L = np.ascontiguousarray(log_odds, dtype=np.float32)
        if L.shape != like.shape:
            raise ValueError(f"log_odds must have shape {like.shape}, got {L.shape}")
        obs = (L != 0) if observed is None else np.asarray(observed)
        if obs.shape != like.shape:
            raise ValueError(f"observed must have shape {like.shape}, got {obs.shape}")
        g = like.like(model)
        g._g.assign(L, np.ascontiguousarray(obs, dtype=np.uint8))
        return g

    def __repr__(self) -> str:
        return f"OccupancyGrid({self.geometry_str()}, updates={self.update_count})"
