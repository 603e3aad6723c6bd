"""Occupancy probabilities -> trinary cells (occupied / free / unknown), the classification every map
writer (ROS map_server, PNG) and evaluation uses. Grid orientation: row 0 at the lowest y."""
from __future__ import annotations

import numpy as np

__all__ = ["OCCUPIED", "FREE", "UNKNOWN", "probabilities_to_trinary"]

OCCUPIED, FREE, UNKNOWN = 1, 0, -1  #: cell codes of a trinary grid (int8)


def probabilities_to_trinary(prob, occupied_thresh: float = 0.65, free_thresh: float = 0.196,
                             observed=None) -> np.ndarray:
    """(H, W) occupancy probabilities -> (H, W) int8: p > occupied_thresh -> OCCUPIED (1), p < free_thresh ->
    FREE (0), else (or NaN, or not ``observed``) UNKNOWN (-1). The default thresholds are map_server's."""
    p = np.asarray(prob, dtype=np.float64)
    if p.ndim != 2 or p.size == 0:
        raise ValueError(f"prob must be a non-empty (H, W) array, got shape {p.shape}")
    if not 0.0 <= free_thresh < occupied_thresh <= 1.0:
        raise ValueError(f"need 0 <= free_thresh < occupied_thresh <= 1, got {free_thresh} and {occupied_thresh}")
    out = np.full(p.shape, UNKNOWN, dtype=np.int8)
    with np.errstate(invalid="ignore"):
        occ = p > occupied_thresh
        free = p < free_thresh
    if observed is not None:
        obs = np.asarray(observed, dtype=bool)
        if obs.shape != p.shape:
            raise ValueError(f"observed must have shape {p.shape}, got {obs.shape}")
        occ &= obs
        free &= obs
    out[occ] = OCCUPIED
    out[free] = FREE
    return out
