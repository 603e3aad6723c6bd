"""Stereo occupancy grid (depth-dependent inverse sensor model) and DEM road propagation."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .. import _core
from .._validation import number as _number
from ..config import Config, option
from ..stereo.ground import OBSTACLE, ROAD, UNKNOWN
from .occupancy import OccupancyGrid, SensorModel, logit

__all__ = ["StereoCamera", "StereoGridConfig", "points_from_disparity", "stereo_grid",
           "elevation_map", "grow_road", "road_from_points", "LABEL_UNKNOWN", "LABEL_ROAD", "LABEL_OBSTACLE"]

#: The per-pixel pass (C++; :mod:`.stereo_reference` holds its numpy reference, same signature).
_K = _core.grid
_CAMERA_KEYS = ("focal", "baseline", "cx", "cy", "height", "pitch", "max_range", "x_offset")
_MODEL_KEYS = ("sigma_disparity", "min_disparity", "n_sigma", "max_obstacle_height")

# Pixel labels of the ground estimate (owned by holoscene.stereo.ground), under the names grid code uses.
LABEL_UNKNOWN, LABEL_ROAD, LABEL_OBSTACLE = UNKNOWN, ROAD, OBSTACLE


@dataclass
class StereoCamera(Config):
    """Rectified stereo camera on a vehicle (x forward, y left, z up; the road is z = 0).

    focal [px], baseline [m], principal point (cx, cy) [px], camera height above the road [m],
    pitch [rad] (positive: looking down), max_range [m] of usable depth, image_width [px] (for the right
    edge of the field of view; symmetric about cx when None), x_offset [m]: camera position ahead of the
    vehicle origin.
    """

    focal: float = option(gt=0)
    baseline: float = option(gt=0)
    cx: float
    cy: float
    height: float
    pitch: float = 0.0
    max_range: float = option(40.0, gt=0)
    image_width: int | None = option(None, gt=0)
    x_offset: float = 0.0

    def azimuth_limits(self) -> tuple[float, float]:
        """(right, left) azimuths of the image edges in the vehicle frame [rad] (right negative)."""
        right_px = (self.image_width - 1 - self.cx) if self.image_width is not None else self.cx
        return (-math.atan2(right_px, self.focal), math.atan2(self.cx, self.focal))

    def depth_sigma(self, z, sigma_disparity: float):
        """Depth standard deviation sigma_z = z^2 / (f b) * sigma_d."""
        z = np.asarray(z, dtype=np.float64)
        return z * z / (self.focal * self.baseline) * sigma_disparity


@dataclass
class StereoGridConfig(Config):
    """Stereo inverse sensor model. An obstacle measurement at depth z spreads its occupancy over the
    cells along its viewing ray with a Gaussian of std sigma_z = z^2 / (f b) * sigma_disparity (projected
    onto the ground): a cell's probability is 0.5 + (prob_occupied - 0.5) * g, g = exp(-d^2 / (2 sigma^2))
    with d the distance from the measurement to the cell's extent along the ray (g = 1 in the cell of the
    measurement), the largest g over the frame's measurements (one update per cell per frame). Road pixels
    mark their cell free with prob_free (weighted by 1 - g). Disparities below min_disparity are ignored."""

    sigma_disparity: float = option(0.5, gt=0)
    prob_occupied: float = option(0.75, gt=0.5, lt=1)
    prob_free: float = option(0.35, gt=0, lt=0.5)
    min_disparity: float = option(0.5, gt=0)
    n_sigma: float = option(3.0, gt=0)
    max_obstacle_height: float = option(3.0, gt=0, doc="points higher above the road are ignored (bridges, trees)")


def _check_disparity(disparity) -> np.ndarray:
    d = np.asarray(disparity)
    if d.ndim != 2 or d.size == 0:
        raise ValueError(f"disparity must have shape (H, W), got {d.shape}")
    if d.dtype != np.float32:
        raise ValueError(f"disparity must have dtype float32 (NaN = invalid), got {d.dtype}")
    return d


def points_from_disparity(disparity, camera: StereoCamera, min_disparity: float = 0.5):
    """Back-project valid pixels into the vehicle frame.

    Returns (points (N, 3) float64 vehicle frame, depth z (N,), pixel rows v (N,), pixel cols u (N,))."""
    d = _check_disparity(disparity)
    camera.validate()
    v, u = np.nonzero(np.isfinite(d) & (d >= min_disparity))
    dv = d[v, u].astype(np.float64)
    Z = camera.focal * camera.baseline / dv
    X = (u - camera.cx) * Z / camera.focal
    Y = (v - camera.cy) * Z / camera.focal
    s, c = math.sin(camera.pitch), math.cos(camera.pitch)
    pts = np.empty((Z.size, 3))
    pts[:, 0] = camera.x_offset + Z * c - Y * s
    pts[:, 1] = -X
    pts[:, 2] = camera.height - Y * c - Z * s
    return pts, Z, v, u


def _geometry(like, resolution, width_m, height_m, origin, camera):
    if like is not None:
        if not isinstance(like, OccupancyGrid):
            raise ValueError(f"like must be an OccupancyGrid, got {type(like).__name__}")
        return like.like(SensorModel())
    w = camera.max_range if width_m is None else width_m
    h = 2 * camera.max_range if height_m is None else height_m
    o = (0.0, -h / 2) if origin is None else origin
    return OccupancyGrid(resolution, w, h, o)


def stereo_grid(disparity, labels, camera: StereoCamera, *, like: OccupancyGrid | None = None,
                resolution: float = 0.1, width_m: float | None = None, height_m: float | None = None,
                origin: Sequence[float] | None = None, config: StereoGridConfig | None = None) -> OccupancyGrid:
    """One frame's stereo occupancy grid in the vehicle frame (x forward, y left).

    ``disparity``: (H, W) float32, NaN invalid. ``labels``: (H, W) uint8 (0 unknown, 1 road, 2 obstacle).
    The grid geometry is ``like``'s, or (resolution, width_m, height_m, origin); by default it covers
    [0, max_range] ahead and +-max_range sideways."""
    cfg = config if config is not None else StereoGridConfig()
    cfg.validate()
    camera.validate()
    d = _check_disparity(disparity)
    lab = np.asarray(labels)
    if lab.shape != d.shape:
        raise ValueError(f"labels must have the shape of disparity {d.shape}, got {lab.shape}")
    if lab.dtype != np.uint8:
        raise ValueError(f"labels must have dtype uint8, got {lab.dtype}")
    grid = _geometry(like, resolution, width_m, height_m, origin, camera)
    res = grid.resolution
    H, W = grid.shape
    ox, oy = grid.origin

    occ_w, road = _K.stereo_grid_masses(
        d, lab, {k: float(getattr(camera, k)) for k in _CAMERA_KEYS},
        {k: float(getattr(cfg, k)) for k in _MODEL_KEYS},
        {"resolution": float(res), "ox": float(ox), "oy": float(oy), "width": int(W), "height": int(H)})
    occ_w, road = occ_w.reshape(-1), road.reshape(-1).astype(bool)

    p_occ = 0.5 + (cfg.prob_occupied - 0.5) * occ_w
    L = np.where(occ_w > 0, np.log(p_occ / (1 - p_occ)), 0.0)
    L = L + np.where(road, logit(cfg.prob_free) * (1.0 - occ_w), 0.0)
    observed = (occ_w > 1e-6) | road
    L = np.where(observed, L, 0.0)
    return OccupancyGrid.from_log_odds(grid, L.reshape(H, W), observed.reshape(H, W))


# ---- DEM road propagation ------------------------------------------------------------------------

def elevation_map(points, grid: OccupancyGrid, reducer: str = "mean") -> np.ndarray:
    """Digital elevation map on ``grid``'s geometry: (H, W) float32 cell height from 3D points (N, 3)
    ('mean', 'max' or 'min' of the z of the points in the cell); NaN where no point fell."""
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"points must have shape (N, 3), got {p.shape}")
    if reducer not in ("mean", "max", "min"):
        raise ValueError(f"reducer must be 'mean', 'max' or 'min', got {reducer!r}")
    H, W = grid.shape
    p = p[np.all(np.isfinite(p), axis=1)]
    c = grid.world_to_cell(p[:, :2])
    ok = grid.contains_cell(c)
    idx = c[ok, 1] * W + c[ok, 0]
    z = p[ok, 2]
    out = np.full(H * W, np.nan)
    if reducer == "mean":
        cnt = np.bincount(idx, minlength=H * W)
        s = np.bincount(idx, z, minlength=H * W)
        has = cnt > 0
        out[has] = s[has] / cnt[has]
    elif reducer == "max":
        acc = np.full(H * W, -np.inf)
        np.maximum.at(acc, idx, z)
        out = np.where(np.isfinite(acc), acc, np.nan)
    else:
        acc = np.full(H * W, np.inf)
        np.minimum.at(acc, idx, z)
        out = np.where(np.isfinite(acc), acc, np.nan)
    return out.reshape(H, W).astype(np.float32)


def grow_road(dem, seeds, max_step: float = 0.05) -> np.ndarray:
    """Region growing of road cells on a DEM: from the seed cells (bool (H, W) mask, or (K, 2) array of
    (ix, iy) cells), a 4-neighbour joins when its height differs by less than ``max_step`` metres from
    the cell it is reached from. Returns the (H, W) bool road mask (unknown-height cells never join)."""
    h = np.ascontiguousarray(dem, dtype=np.float32)
    if h.ndim != 2 or h.size == 0:
        raise ValueError(f"dem must have shape (H, W), got {h.shape}")
    s = np.asarray(seeds)
    if s.shape == h.shape and s.dtype == bool:
        mask = s
    else:
        if s.ndim != 2 or s.shape[1] != 2:
            raise ValueError(f"seeds must be a bool mask of shape {h.shape} or (K, 2) cells (ix, iy), got {s.shape}")
        mask = np.zeros(h.shape, dtype=bool)
        s = s.astype(np.int64)
        ok = (s[:, 0] >= 0) & (s[:, 0] < h.shape[1]) & (s[:, 1] >= 0) & (s[:, 1] < h.shape[0])
        mask[s[ok, 1], s[ok, 0]] = True
    max_step = _number(max_step, "max_step")  # the range rule is the C++ kernel's
    return _core.grid.grow_region(h, np.ascontiguousarray(mask, dtype=np.uint8), max_step).astype(bool)


def road_from_points(points, grid: OccupancyGrid, seed_x: tuple[float, float] = (2.0, 6.0),
                     seed_half_width: float = 1.0, max_step: float = 0.05, reducer: str = "mean"):
    """Simplified 3D road propagation: DEM from the points, seeds = known cells in the box in front of the
    vehicle (x in seed_x, |y| <= seed_half_width), grown by height smoothness. Returns (road mask, dem)."""
    dem = elevation_map(points, grid, reducer)
    centres = grid.cell_to_world(np.stack(np.meshgrid(np.arange(grid.width), np.arange(grid.height)), axis=-1))
    seeds = ((centres[..., 0] >= seed_x[0]) & (centres[..., 0] <= seed_x[1])
             & (np.abs(centres[..., 1]) <= seed_half_width) & np.isfinite(dem))
    return grow_road(dem, seeds, max_step), dem
