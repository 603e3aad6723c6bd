"""Ground truth of the street sequence: per-frame labels (3D boxes of every object, 2D boxes / occlusion /
truncation of those in view) and 2D occupancy grids from the object footprints."""
from __future__ import annotations

import math

import numpy as np

from ..._validation import check_memory
from . import models as W
from .world import StreetWorld

__all__ = ["frame_labels", "region_labels", "occupancy_grid", "occupancy_gt", "REGION_MATERIALS"]


# ---- occupancy ---------------------------------------------------------------------------------------------
def occupancy_grid(world: StreetWorld, t: float | None, resolution: float, origin: tuple[float, float],
                   shape: tuple[int, int], moving: bool = True) -> np.ndarray:
    """(H, W) uint8 grid, 1 where an object footprint covers the cell centre at time t (``t`` None: 0).

    Cell (i, j) covers x in [ox + j res, ox + (j+1) res), y in [oy + i res, oy + (i+1) res). Obstacles:
    vehicles, pedestrians and buildings by their rectangle footprint; trees and poles by their trunk
    circle. ``moving=False`` skips moving objects (the static map)."""
    H, Wd = shape
    ox, oy = origin
    grid = np.zeros((H, Wd), np.uint8)
    t = 0.0 if t is None else t
    for ob in world.objects:
        if ob.moving and not moving:
            continue
        T = ob.pose(world.path, t)
        cx, cy, yaw = T[0, 3], T[1, 3], math.atan2(T[1, 0], T[0, 0])
        if ob.obstacle[0] == "circle":
            r = ob.obstacle[1]
            ext = r
        else:
            hl, hw = ob.size[0] / 2, ob.size[1] / 2
            ext = math.hypot(hl, hw)
        j0, j1 = int(math.floor((cx - ext - ox) / resolution)), int(math.ceil((cx + ext - ox) / resolution))
        i0, i1 = int(math.floor((cy - ext - oy) / resolution)), int(math.ceil((cy + ext - oy) / resolution))
        j0, j1, i0, i1 = max(j0, 0), min(j1, Wd), max(i0, 0), min(i1, H)
        if j0 >= j1 or i0 >= i1:
            continue
        xs = ox + (np.arange(j0, j1) + 0.5) * resolution
        ys = oy + (np.arange(i0, i1) + 0.5) * resolution
        X, Y = np.meshgrid(xs - cx, ys - cy)
        if ob.obstacle[0] == "circle":
            inside = X * X + Y * Y <= r * r
        else:
            c, s = math.cos(yaw), math.sin(yaw)
            lx, ly = c * X + s * Y, -s * X + c * Y
            inside = (np.abs(lx) <= hl) & (np.abs(ly) <= hw)
        grid[i0:i1, j0:j1] |= inside.astype(np.uint8)
    return grid


# ---- labels --------------------------------------------------------------------------------------------
_EDGES = [(0, 1), (1, 3), (3, 2), (2, 0), (4, 5), (5, 7), (7, 6), (6, 4), (0, 4), (1, 5), (2, 6), (3, 7)]


def _box_corners(T_world_obj: np.ndarray, size) -> np.ndarray:
    l, w, h = size
    c = np.array([[sx * l / 2, sy * w / 2, z] for z in (0.0, h) for sy in (-1, 1) for sx in (-1, 1)])
    return (T_world_obj[:3, :3] @ c.T).T + T_world_obj[:3, 3]


def _projected_bbox(corners_cam: np.ndarray, K: np.ndarray, near: float = 0.1) -> np.ndarray | None:
    """Image bbox (x0, y0, x1, y1) of a 3D box's projection, edges clipped at z = near."""
    pts = [p for p in corners_cam if p[2] >= near]
    for a, b in _EDGES:
        pa, pb = corners_cam[a], corners_cam[b]
        if (pa[2] - near) * (pb[2] - near) < 0:
            u = (near - pa[2]) / (pb[2] - pa[2])
            pts.append(pa + u * (pb - pa))
    if not pts:
        return None
    P = np.asarray(pts)
    uv = (K @ (P / P[:, 2:3]).T).T[:, :2]
    return np.array([uv[:, 0].min(), uv[:, 1].min(), uv[:, 0].max(), uv[:, 1].max()])


def _r(v, nd: int = 4):
    if isinstance(v, (list, tuple, np.ndarray)):
        return [_r(x, nd) for x in np.asarray(v, np.float64).tolist()]
    return round(float(v), nd)


#: Region classes of the background (object id -1) by the material the camera ray hit; sky = no hit.
REGION_MATERIALS: dict[str, tuple[int, ...]] = {
    "road": (W.ASPHALT, W.PAINT), "sidewalk": (W.CURB, W.SIDEWALK), "grass": (W.GRASS,)}


def region_labels(hits_obj: np.ndarray, hits_material: np.ndarray, min_fraction: float = 0.002) -> list[dict]:
    """Region boxes of one frame: every 8-connected component of the sky (rays that hit nothing), road
    (asphalt and its paint), sidewalk (curb and pavement) and grass (yard) pixels of the background
    (object id -1) that covers at least ``min_fraction`` of the image, as ``{"class", "box", "pixels"}``
    with ``box`` = [x0, y0, x1, y1] of its visible pixels (x1/y1 exclusive), sorted by class then box."""
    import cv2

    obj = np.asarray(hits_obj)
    mat = np.asarray(hits_material)
    if obj.shape != mat.shape or obj.ndim != 2:
        raise ValueError(f"hits_obj and hits_material must be (H, W) of one shape, got {obj.shape} and {mat.shape}")
    H, Wd = obj.shape
    min_px = max(int(math.ceil(min_fraction * H * Wd)), 1)
    background = obj == -1
    masks = {"sky": mat == -1}
    for cls, mats in REGION_MATERIALS.items():
        masks[cls] = background & np.isin(mat, mats)
    out = []
    for cls in sorted(masks):
        n, _, stats, _ = cv2.connectedComponentsWithStats(masks[cls].astype(np.uint8), connectivity=8)
        for x, y, w, h, area in stats[1:]:
            if area >= min_px:
                out.append({"class": cls, "box": [int(x), int(y), int(x + w), int(y + h)], "pixels": int(area)})
    out.sort(key=lambda r: (r["class"], r["box"]))
    return out


def frame_labels(world: StreetWorld, t: float, k: int, hits_obj: np.ndarray, K: np.ndarray,
                 T_world_cam: np.ndarray, hits_material: np.ndarray | None = None) -> dict:
    """Labels of frame k: 3D boxes of every object, and 2D boxes / truncation / occlusion of those in view;
    with ``hits_material``, also the background regions (:func:`region_labels`) under ``"regions"``.

    occlusion = 1 - visible pixels / pixels of the object rendered alone; truncation = 1 - (area of the
    3D box's projected bbox inside the image) / (its full area)."""
    H, Wd = hits_obj.shape
    T_cam_world = np.linalg.inv(T_world_cam)
    Kinv = np.linalg.inv(K)
    c = T_world_cam[:3, 3]
    boxes3d, in_view = [], []
    for ob in world.objects:
        T = ob.pose(world.path, t)
        yaw = math.atan2(T[1, 0], T[0, 0])
        centre = T[:3, 3] + np.array([0.0, 0.0, ob.size[2] / 2])
        entry = {"id": ob.id, "class": ob.cls, "center_world": _r(centre), "size_lwh": _r(ob.size),
                 "yaw_world": _r(yaw, 6), "moving": bool(ob.moving)}
        boxes3d.append(entry)
        corners = _box_corners(T, ob.size)
        cc = (T_cam_world[:3, :3] @ corners.T).T + T_cam_world[:3, 3]
        bb = _projected_bbox(cc, K)
        if bb is None:
            continue
        full_area = max(bb[2] - bb[0], 1e-9) * max(bb[3] - bb[1], 1e-9)
        x0, y0 = max(int(math.floor(bb[0])), 0), max(int(math.floor(bb[1])), 0)
        x1, y1 = min(int(math.ceil(bb[2])), Wd - 1), min(int(math.ceil(bb[3])), H - 1)
        if x0 > x1 or y0 > y1:
            continue
        clip_area = max(min(bb[2], Wd - 0.5) - max(bb[0], -0.5), 0) * max(min(bb[3], H - 0.5) - max(bb[1], -0.5), 0)
        truncation = float(np.clip(1.0 - clip_area / full_area, 0.0, 1.0))
        # Render the object alone inside its bbox to know its full silhouette.
        # Pixels where the object is visible belong to its silhouette; cast only the others.
        vis = hits_obj[y0:y1 + 1, x0:x1 + 1] == ob.id
        n_vis = int(vis.sum())
        alone = vis.copy()
        vy, vx = np.nonzero(~vis)
        if len(vy):
            alone_scene = world.scene_at(t, only=ob.id)
            pix = np.stack([vx + x0, vy + y0, np.ones(len(vx))], axis=1).astype(np.float64)
            dirs = pix @ (T_world_cam[:3, :3] @ Kinv).T
            alone[vy, vx] = alone_scene.occluded(c, dirs, 1e4)
        n_alone = int(alone.sum())
        if n_alone == 0:
            continue
        ys, xs = np.nonzero(alone)
        box = [x0 + int(xs.min()), y0 + int(ys.min()), x0 + int(xs.max()) + 1, y0 + int(ys.max()) + 1]
        box_vis = None
        if n_vis:
            ys, xs = np.nonzero(vis)
            box_vis = [x0 + int(xs.min()), y0 + int(ys.min()), x0 + int(xs.max()) + 1, y0 + int(ys.max()) + 1]
        occ = float(np.clip(1.0 - n_vis / n_alone, 0.0, 1.0))
        bottom_cam = T_cam_world[:3, :3] @ T[:3, 3] + T_cam_world[:3, 3]
        heading_cam = T_cam_world[:3, :3] @ T[:3, 0]
        in_view.append({
            "id": ob.id, "class": ob.cls, "category": ob.cls, "box": box, "box_visible": box_vis,
            "truncated": _r(truncation, 4), "occluded": _r(occ, 4),
            "occlusion_level": 0 if occ < 0.05 else (1 if occ < 0.5 else 2),
            "pixels": n_alone, "visible_pixels": n_vis,
            "location_cam": _r(bottom_cam), "dimensions_hwl": _r([ob.size[2], ob.size[1], ob.size[0]]),
            "rotation_y": _r(math.atan2(-heading_cam[2], heading_cam[0]), 6),
            "distance": _r(float(np.linalg.norm(centre - c)), 3),
        })
    out = {"frame": k, "timestamp": round(t, 6), "image_size": [Wd, H], "objects": in_view, "boxes_3d": boxes3d}
    if hits_material is not None:
        out["regions"] = region_labels(hits_obj, hits_material)
    return out


def occupancy_gt(world: StreetWorld, stamps, resolution: float) -> dict:
    """GT occupancy over the street's extent (both yards and 14 m beyond): ``static`` (objects that never
    move, at t = 0), ``frames`` (everything at each time of ``stamps``), ``resolution``, ``origin``."""
    res = resolution
    pts = np.array([world.path.point(s, d)[:2] for s in np.linspace(*world.s_range, 64)
                    for d in (-W.YARD_OUT - 14, W.YARD_OUT + 14)])
    origin = (math.floor(pts[:, 0].min() / res) * res, math.floor(pts[:, 1].min() / res) * res)
    shape = (int(math.ceil((pts[:, 1].max() - origin[1]) / res)), int(math.ceil((pts[:, 0].max() - origin[0]) / res)))
    # one uint8 grid per stamp, the static one, and the stack's copy of them
    check_memory(f"occupancy_resolution = {res}: ground-truth occupancy of {shape[0]} x {shape[1]} cells x "
                 f"{len(stamps) + 1} grids", 2.0 * shape[0] * shape[1] * (len(stamps) + 1))
    static = occupancy_grid(world, 0.0, res, origin, shape, moving=False)
    frames = np.stack([occupancy_grid(world, t, res, origin, shape) for t in stamps])
    return {"static": static, "frames": frames, "resolution": res, "origin": origin}
