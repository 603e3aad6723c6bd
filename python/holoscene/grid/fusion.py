"""Cell-by-cell fusion of laser and stereo grids (naive Bayes, eq. 3.3 of the seed)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..config import Config, option
from .occupancy import OccupancyGrid
from .stereo import StereoCamera

__all__ = ["FusionConfig", "reliability_mask", "fuse", "fuse_probabilities"]


@dataclass
class FusionConfig(Config):
    """Where the stereo grid is trusted: within ``stereo_max_range`` metres of the vehicle and inside the
    camera's field of view shrunk by ``azimuth_margin`` radians at each edge. Without a camera the field
    of view is +-``max_azimuth``. ``T_grid_vehicle`` (3x3) places the vehicle in the grid frame
    (identity: the grids are in the vehicle frame)."""

    stereo_max_range: float = option(15.0, gt=0)
    azimuth_margin: float = option(math.radians(5.0), ge=0)
    max_azimuth: float = option(math.radians(35.0), gt=0)
    T_grid_vehicle: tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]] | None = None


def fuse_probabilities(p_laser, p_stereo):
    """Naive Bayes with independent sensors: p = pL pS / (pL pS + (1 - pL)(1 - pS))."""
    pl = np.asarray(p_laser, dtype=np.float64)
    ps = np.asarray(p_stereo, dtype=np.float64)
    return pl * ps / (pl * ps + (1 - pl) * (1 - ps))


def reliability_mask(grid: OccupancyGrid, camera: StereoCamera | None = None,
                     config: FusionConfig | None = None) -> np.ndarray:
    """(H, W) bool: cells whose centre is within range of the vehicle and away from the extreme azimuths."""
    cfg = config if config is not None else FusionConfig()
    cfg.validate()
    if camera is not None:
        right, left = camera.azimuth_limits()
        right, left = right + cfg.azimuth_margin, left - cfg.azimuth_margin
        cam_xy = np.array([camera.x_offset, 0.0])
    else:
        right, left = -cfg.max_azimuth + cfg.azimuth_margin, cfg.max_azimuth - cfg.azimuth_margin
        cam_xy = np.zeros(2)
    T = np.eye(3) if cfg.T_grid_vehicle is None else np.asarray(cfg.T_grid_vehicle, dtype=np.float64)
    key = (float(grid.resolution), tuple(grid.shape), tuple(map(float, grid.origin)), float(right), float(left),
           float(cam_xy[0]), float(cam_xy[1]), float(cfg.stereo_max_range), T.tobytes())
    mask = _MASKS.get(key)
    if mask is None:
        ix, iy = np.meshgrid(np.arange(grid.width), np.arange(grid.height))
        c = grid.cell_to_world(np.stack([ix, iy], axis=-1))
        # Cell centres in the vehicle frame.
        R, t = T[:2, :2], T[:2, 2]
        cv = (c - t) @ R
        rng = np.hypot(cv[..., 0], cv[..., 1])
        az = np.arctan2(cv[..., 1] - cam_xy[1], cv[..., 0] - cam_xy[0])
        mask = (rng <= cfg.stereo_max_range) & (az >= right) & (az <= left) & (cv[..., 0] > cam_xy[0])
        if len(_MASKS) >= 8:
            _MASKS.clear()
        _MASKS[key] = mask
    return mask.copy()  # callers may write into it


#: reliability masks by geometry: a pipeline asks for the same one every frame
_MASKS: dict[tuple, np.ndarray] = {}


def fuse(laser: OccupancyGrid, stereo: OccupancyGrid, camera: StereoCamera | None = None,
         config: FusionConfig | None = None) -> OccupancyGrid:
    """Fuse a laser and a stereo grid of the same geometry cell by cell (eq. 3.3, naive Bayes): in the
    reliable region p = pL pS / (pL pS + (1 - pL)(1 - pS)) (a log-odds sum), elsewhere the laser grid."""
    if not isinstance(laser, OccupancyGrid) or not isinstance(stereo, OccupancyGrid):
        raise ValueError("laser and stereo must be OccupancyGrid instances")
    if not laser.same_geometry(stereo):
        raise ValueError(f"laser and stereo grids must share geometry: laser has {laser.geometry_str()}, "
                         f"stereo has {stereo.geometry_str()}")
    mask = reliability_mask(laser, camera, config)
    Ll = np.asarray(laser.log_odds(), dtype=np.float64)
    Ls = np.asarray(stereo.log_odds(), dtype=np.float64)
    so = stereo.observed_mask() & mask
    L = Ll + np.where(so, Ls, 0.0)
    observed = laser.observed_mask() | so
    return OccupancyGrid.from_log_odds(laser, L, observed)
