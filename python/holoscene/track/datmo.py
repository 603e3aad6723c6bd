"""Moving cells of the laser grid (DATMO: detection and tracking of moving objects).

Each scan is first rasterised on its own (a scratch grid with the same geometry as the map): the cells its
returns hit and the cells its beams cross. Against the static map built from the previous scans:

* **appeared**: hit now, but confidently free in the map (probability < ``free_threshold``) in its whole 3x3
  neighbourhood: something moved in;
* **vanished**: crossed now, but confidently occupied in the map (> ``occupied_threshold``), with no return of
  this scan in its 3x3 neighbourhood: something moved away.

Both are flagged dynamic. The scan is then inserted into the static map with the returns on *appeared* cells
removed (those beams become no-returns), so a moving object never paints itself into the map; vanished cells
are cleared by the crossing beams as usual. Dynamic cells are grouped into 8-connected clusters (at least
``min_cells``) whose centroids are associated with tracks by a Hungarian assignment on the ground-plane distance
(at most ``gate`` metres).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage
from scipy.optimize import linear_sum_assignment

from ..config import Config, option
from ..grid import OccupancyGrid, SensorModel, logit

__all__ = ["DatmoConfig", "MovingCluster", "DatmoFrame", "MovingCells"]


@dataclass
class DatmoConfig(Config):
    """Settings of :class:`MovingCells`."""

    resolution: float = option(0.2, gt=0, doc="cell size (m)")
    width_m: float = option(200.0, gt=0, doc="map width (m, along x)")
    height_m: float = option(200.0, gt=0, doc="map height (m, along y)")
    origin: tuple[float, float] = option((-100.0, -100.0), doc="world (x, y) of the map's lower-left corner")
    free_threshold: float = option(0.25, gt=0, lt=0.5, doc="a map cell below this probability is free")
    occupied_threshold: float = option(0.75, gt=0.5, lt=1, doc="a map cell above this probability is occupied")
    min_cells: int = option(2, ge=1, doc="smallest cluster of dynamic cells reported")
    gate: float = option(2.0, gt=0, doc="largest distance (m) between a cluster and the track it is given")
    model: SensorModel = field(default_factory=SensorModel)


@dataclass
class MovingCluster:
    """A connected group of dynamic cells: its world centroid, cell count, kind and the track it belongs to."""

    centroid: tuple[float, float]
    cells: int
    appeared: int                 # of which were hit now and free before (the rest vanished)
    track_id: int = -1

    def to_dict(self) -> dict:
        """The cluster as JSON-ready data."""
        return {"centroid": [round(v, 3) for v in self.centroid], "cells": self.cells, "appeared": self.appeared,
                "track_id": self.track_id}


@dataclass
class DatmoFrame:
    """One scan's result: the dynamic masks (H, W) and the clusters."""

    appeared: np.ndarray
    vanished: np.ndarray
    clusters: list[MovingCluster]

    @property
    def dynamic(self) -> np.ndarray:
        """Cells that appeared or vanished (bool grid)."""
        return self.appeared | self.vanished


class MovingCells:
    """Static laser map that keeps moving objects out, and the dynamic cells of every scan (module docstring)."""

    def __init__(self, config: DatmoConfig | None = None) -> None:
        self.config = c = (config or DatmoConfig()).validate()
        self.static = OccupancyGrid(c.resolution, c.width_m, c.height_m, c.origin, c.model)
        self._scratch = self.static.like()
        self._free = logit(c.free_threshold)
        self._occ = logit(c.occupied_threshold)

    def update(self, ranges, angles, T_world_laser, max_range: float,
               tracks: list | None = None) -> DatmoFrame:
        """Process one scan (``T_world_laser`` 3x3 or 4x4); ``tracks`` (objects with ``id`` and ``position``)
        are associated with the clusters."""
        ranges = np.asarray(ranges, np.float64)
        angles = np.asarray(angles, np.float64)
        if ranges.shape != angles.shape or ranges.ndim != 1:
            raise ValueError(f"ranges and angles must be (N,) arrays of one length, got {ranges.shape} and "
                             f"{angles.shape}")
        T = np.asarray(T_world_laser, np.float64)
        self._scratch.clear()
        self._scratch.insert_scan(ranges, angles, T, max_range)
        cur = self._scratch.log_odds()
        seen = self._scratch.observed_mask()
        hit_now = seen & (cur > 0)
        free_now = seen & (cur < 0)
        L = self.static.log_odds()
        known = self.static.observed_mask()
        # the 3x3 neighbourhood must agree, so that a surface seen at a grazing angle (whose cells the beams both
        # cross and hit) or shifted by a cell of pose error is not taken for motion: an appeared cell's whole
        # neighbourhood was free, a vanished cell has no return of this scan next to it
        nb = np.ones((3, 3), bool)
        appeared = hit_now & ndimage.binary_erosion(known & (L < self._free), nb)
        vanished = free_now & known & (L > self._occ) & ~ndimage.binary_dilation(hit_now, nb)

        # the static map gets the scan without the returns on appeared cells
        r = ranges.copy()
        ok = np.isfinite(r) & (r < max_range)
        if appeared.any() and ok.any():
            th = (T[:2, :2] @ np.stack([np.cos(angles[ok]), np.sin(angles[ok])])).T
            end = T[:2, -1] + th * r[ok, None]
            cells = self.static.world_to_cell(end)
            inside = self.static.contains_cell(cells)
            drop = np.zeros(len(end), bool)
            drop[inside] = appeared[cells[inside, 1], cells[inside, 0]]
            idx = np.flatnonzero(ok)[drop]
            r[idx] = np.inf
        self.static.insert_scan(r, angles, T, max_range)
        clusters = self._clusters(appeared, vanished)
        if tracks:
            self._associate(clusters, tracks)
        return DatmoFrame(appeared, vanished, clusters)

    def _clusters(self, appeared: np.ndarray, vanished: np.ndarray) -> list[MovingCluster]:
        dyn = appeared | vanished
        lab, n = ndimage.label(dyn, structure=np.ones((3, 3), bool))
        out = []
        for i in range(1, n + 1):
            rows, cols = np.nonzero(lab == i)
            if len(rows) < self.config.min_cells:
                continue
            xy = self.static.cell_to_world(np.stack([cols, rows], axis=1)).mean(axis=0)
            out.append(MovingCluster((float(xy[0]), float(xy[1])), int(len(rows)), int(appeared[rows, cols].sum())))
        return out

    def _associate(self, clusters: list[MovingCluster], tracks: list) -> None:
        if not clusters:
            return
        C = np.array([c.centroid for c in clusters])
        P = np.array([t.position for t in tracks], np.float64).reshape(-1, 2)
        d = np.linalg.norm(C[:, None, :] - P[None, :, :], axis=2)
        rows, cols = linear_sum_assignment(np.where(d <= self.config.gate, d, 1e6))
        for r, c in zip(rows, cols):
            if d[r, c] <= self.config.gate:
                clusters[r].track_id = int(tracks[c].id)
