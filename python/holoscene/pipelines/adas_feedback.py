"""Free-space feedback of the ADAS pipeline: is an object detection standing where the fused grid saw free
space?

* ``footprint`` (default): the object's depth is the median disparity inside the central part of its box (its
  own stereo points; the ground line at the box bottom only when the box has too few valid disparities). Its
  footprint is the grid rectangle under the box's lateral extent at that depth, along the ray from
  ``depth - extent - n_sigma sigma_z`` to ``depth + extent + n_sigma sigma_z`` (sigma_z = z^2 / (f b)
  sigma_disparity, the stereo depth error), grown by ``radius`` cells. The detection is in free space only when
  *every* footprint cell is observed and free: one occupied or unobserved cell (the sensors saw the object,
  or did not see the place) leaves it alone. A cell hit in *this* frame (:func:`current_hits`: a laser return
  of the current scan, or occupied in the current stereo grid) is never free for this test: the rolling laser
  grid keeps the free evidence of earlier scans where a moving object now stands.
* ``contact`` (the earlier rule): the bottom centre of the box put on the road by the ground line, its cell and
  the neighbours within ``radius`` cells free. Measured on the simulated streets (BENCHMARKS.md, ADAS
  section), this point lies 1-3 m beyond the true foot (pedestrians stand on the raised sidewalk, above the road
  plane the ground line describes), i.e. in the free space behind a thin object, and it suppressed mostly
  correct pedestrians.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["contact_free", "footprint_free", "box_depth", "current_hits"]


def _cell(grid, x: float, y: float) -> tuple[int, int]:
    ix, iy = (int(math.floor(c)) for c in grid.world_to_cell(np.array([[x, y]]))[0])
    return ix, iy


def _ground_depth(det, ground, cal: dict) -> float | None:
    """Depth (m) of the box bottom row on the ground line, or None (no ground, row above the horizon)."""
    if ground is None:
        return None
    d = float(ground.expected_disparity(det.box[3] - 0.5)) + ground.doffs
    return cal["focal"] * cal["baseline"] / d if d > 0 else None


def contact_free(det, ground, cal: dict, grid, free: np.ndarray, radius: int) -> bool:
    """Is the ground contact point of ``det`` (bottom centre, on the ground line) in free fused cells?"""
    z = _ground_depth(det, ground, cal)
    if z is None:
        return False
    u = 0.5 * (det.box[0] + det.box[2])
    x, y = cal["x_cam"] + z, -(u - cal["cx"]) * z / cal["focal"]  # a flat road (the grid is 2D): pitch ignored
    ix, iy = _cell(grid, x, y)
    H, W = free.shape
    y0, y1, x0, x1 = iy - radius, iy + radius + 1, ix - radius, ix + radius + 1
    if y0 < 0 or x0 < 0 or y1 > H or x1 > W:
        return False
    return bool(free[y0:y1, x0:x1].all())


def box_depth(det, disp: np.ndarray | None, ground, cal: dict, min_pixels: int = 20) -> float | None:
    """The object's depth (m): median disparity over the box's central half (width and height, away from the
    background at its edges); the ground line at the box bottom when fewer than ``min_pixels`` are valid."""
    if disp is not None:
        u0, v0, u1, v1 = det.box
        cu, cv, hw, hh = 0.5 * (u0 + u1), 0.5 * (v0 + v1), 0.25 * (u1 - u0), 0.25 * (v1 - v0)
        H, W = disp.shape
        r0, r1 = max(0, int(cv - hh)), min(H, int(math.ceil(cv + hh)))
        c0, c1 = max(0, int(cu - hw)), min(W, int(math.ceil(cu + hw)))
        patch = disp[r0:r1, c0:c1]
        vals = patch[np.isfinite(patch) & (patch > 0)]
        if vals.size >= min_pixels:
            d = float(np.median(vals)) + (ground.doffs if ground is not None else 0.0)
            return cal["focal"] * cal["baseline"] / d
    return _ground_depth(det, ground, cal)


def footprint_free(det, disp, ground, cal: dict, grid, free: np.ndarray, radius: int, extent: float,
                   sigma_disparity: float, n_sigma: float) -> bool:
    """Did the sensors see the whole footprint of ``det`` (at its stereo depth, see the module doc) as free?"""
    z = box_depth(det, disp, ground, cal)
    if z is None:
        return False
    dz = extent + n_sigma * z * z / (cal["focal"] * cal["baseline"]) * sigma_disparity
    z0, z1 = max(z - dz, 0.0), z + dz
    u0, u1 = det.box[0], det.box[2]
    # the rectangle spanned by the box's side rays between z0 and z1 (x forward, y left)
    ys = [-(u - cal["cx"]) * zz / cal["focal"] for u in (u0, u1) for zz in (z0, z1)]
    ia, ja = _cell(grid, cal["x_cam"] + z0, min(ys))
    ib, jb = _cell(grid, cal["x_cam"] + z1, max(ys))
    H, W = free.shape
    x0, x1, y0, y1 = ia - radius, ib + radius + 1, ja - radius, jb + radius + 1
    if y0 < 0 or x0 < 0 or y1 > H or x1 > W:
        return False  # partly outside the grid: not seen
    return bool(free[y0:y1, x0:x1].all())


def current_hits(grid, ranges, angles, T_base_laser: np.ndarray, max_range: float, stereo=None) -> np.ndarray:
    """(H, W) bool: the cells of ``grid`` holding a return of this scan (``range < max_range``; the laser at
    ``T_base_laser``, 3x3 SE(2) or 4x4) or occupied (probability > 0.5, observed) in this frame's ``stereo``
    grid (same geometry)."""
    T = np.asarray(T_base_laser, dtype=np.float64)
    if T.shape not in ((3, 3), (4, 4)) or not np.all(np.isfinite(T)):
        raise ValueError(f"T_base_laser must be a finite 3x3 SE(2) or 4x4 transform, got shape {T.shape}")
    r, a = np.asarray(ranges, dtype=np.float64), np.asarray(angles, dtype=np.float64)
    if r.ndim != 1 or r.shape != a.shape:
        raise ValueError(f"ranges and angles must be 1-D of one length, got shapes {r.shape} and {a.shape}")
    ok = np.isfinite(r) & (r < max_range)
    pts = np.stack([r[ok] * np.cos(a[ok]), r[ok] * np.sin(a[ok])], axis=1) @ T[:2, :2].T + T[:2, -1]
    hits = np.zeros(grid.shape, bool)
    if len(pts):
        c = np.floor(grid.world_to_cell(pts)).astype(np.int64)
        H, W = hits.shape
        inside = (c[:, 0] >= 0) & (c[:, 0] < W) & (c[:, 1] >= 0) & (c[:, 1] < H)
        hits[c[inside, 1], c[inside, 0]] = True
    if stereo is not None:
        hits |= stereo.observed_mask() & (stereo.probabilities() > 0.5)
    return hits
