"""The numpy reference of the stereo grid's per-pixel pass (:func:`holoscene.grid.stereo_grid` runs the C++
``holoscene._core.grid.stereo_grid_masses``; same signature). The tests swap it in and compare."""
from __future__ import annotations

import numpy as np

from ..stereo.ground import OBSTACLE, ROAD

__all__ = ["stereo_grid_masses"]


def stereo_grid_masses(disp, labels, camera: dict, model: dict, geometry: dict):
    """(occ_w float64 (Hg, Wg): the largest Gaussian cell mass, road uint8 (Hg, Wg)) of one frame."""
    from .stereo import StereoCamera, points_from_disparity

    cam_cfg = StereoCamera(**camera)
    res, W, H = geometry["resolution"], geometry["width"], geometry["height"]
    ox, oy = geometry["ox"], geometry["oy"]
    pts, Z, v, u = points_from_disparity(disp, cam_cfg, model["min_disparity"])
    lab_p = labels[v, u]
    keep = Z <= cam_cfg.max_range
    pts, Z, lab_p = pts[keep], Z[keep], lab_p[keep]
    occ_w = np.zeros(H * W, dtype=np.float64)
    road = np.zeros(H * W, dtype=bool)

    def flat(x, y):
        ix = np.floor((x - ox) / res).astype(np.int64)
        iy = np.floor((y - oy) / res).astype(np.int64)
        ok = (ix >= 0) & (ix < W) & (iy >= 0) & (iy < H)
        return iy * W + ix, ok

    r = lab_p == ROAD
    idx, ok = flat(pts[r, 0], pts[r, 1])
    road[idx[ok]] = True

    o = (lab_p == OBSTACLE) & (pts[:, 2] <= model["max_obstacle_height"])
    if np.any(o):
        po, zo = pts[o], Z[o]
        cam = np.array([cam_cfg.x_offset, 0.0])
        ix = np.floor((po[:, 0] - ox) / res).astype(np.int64)
        iy = np.floor((po[:, 1] - oy) / res).astype(np.int64)
        uniq, inv = np.unique(np.stack([ix, iy], axis=1), axis=0, return_inverse=True)
        inv = inv.reshape(-1)
        cnt = np.bincount(inv).astype(np.float64)
        gx = np.bincount(inv, po[:, 0]) / cnt
        gy = np.bincount(inv, po[:, 1]) / cnt
        gz = np.bincount(inv, zo) / cnt
        dx, dy = gx - cam[0], gy - cam[1]
        rho = np.hypot(dx, dy)
        good = rho > 1e-6
        dx, dy, rho, gz = dx[good], dy[good], rho[good], gz[good]
        ux, uy = dx / rho, dy / rho
        sigma = np.maximum(cam_cfg.depth_sigma(gz, model["sigma_disparity"]) * rho / gz, 1e-6)
        step = 0.5 * res
        half = np.ceil(model["n_sigma"] * sigma / step).astype(np.int64)
        kmax = int(half.max()) if half.size else 0
        offs = np.arange(-kmax, kmax + 1, dtype=np.float64) * step
        s = rho[:, None] + offs[None, :]                       # distance along the ray
        within = (np.abs(offs)[None, :] <= half[:, None] * step) & (s > 0)
        x = cam[0] + ux[:, None] * s
        y = cam[1] + uy[:, None] * s
        fi, ok = flat(x, y)
        ok &= within
        ccx = ox + (np.floor((x - ox) / res) + 0.5) * res
        ccy = oy + (np.floor((y - oy) / res) + 0.5) * res
        t_c = (ccx - cam[0]) * ux[:, None] + (ccy - cam[1]) * uy[:, None]
        h = 0.5 * res * (np.abs(ux) + np.abs(uy))[:, None]
        gap = np.maximum(np.abs(t_c - rho[:, None]) - h, 0.0) / sigma[:, None]
        mass = np.exp(-0.5 * gap * gap)
        np.maximum.at(occ_w, fi[ok], mass[ok])
    return occ_w.reshape(H, W), road.reshape(H, W).astype(np.uint8)
