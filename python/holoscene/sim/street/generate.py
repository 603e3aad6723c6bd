"""Street simulator for the ADAS pipeline: a procedural urban street seen by an ego vehicle with a
rectified stereo camera, a front laser scanner and wheel odometry, with exact ground truth.

Output layout of :func:`generate_street` (``DIR``):

* ``image_2/NNNNNN.png``, ``image_3/NNNNNN.png``: left / right RGB images (KITTI layout);
* ``disp_gt/NNNNNN.png``: exact left disparity f*b/z as KITTI 16-bit PNG (x256, 0 = invalid: sky, or
  disparity >= 256);
* ``calib.txt``: ``P2:``/``P3:`` 3x4 rows (reference = left camera), ``baseline:``, ``focal:``, plus
  ``T_base_cam2:`` (left camera in the vehicle frame, 3x4) and ``T_base_laser:``;
* ``laser.carmen.log``: CARMEN log with ``PARAM`` lines (``robot_frontlaser_offset``, fov, resolution,
  max range), ``ODOM`` and ``FLASER`` messages (one front scanner, beams right to left, no-return written
  as max_range + 1). FLASER's ``x y theta`` is the laser pose from the odometry (odometry pose shifted by
  the laser offset, as CARMEN does), ``odom_x odom_y odom_theta`` the noisy wheel odometry of the vehicle;
* ``laser_corners.carmen.log`` (only with ``LaserConfig.corner_rig``): four corner scanners as
  ROBOTLASER1 messages (start angle / fov / resolution in radians, laser pose from the odometry);
* ``poses.tum``: GT vehicle poses T_world_base (TUM); ``camera_poses.tum``: GT left-camera poses
  (OpenCV camera frame); ``odometry.tum``: wheel odometry (noisy);
* ``times.txt``: one timestamp (s) per frame;
* ``labels/NNNNNN.json``: ``{"frame", "timestamp", "image_size": [W, H], "objects": [...],
  "boxes_3d": [...]}``. ``boxes_3d`` lists every object of the world: ``id``, ``class``, ``center_world``
  (box centre), ``size_lwh``, ``yaw_world``, ``moving``. ``objects`` lists the objects in view of the left
  camera: ``id``, ``class`` (also as ``category``, the key of detection files): car, van, truck,
  pedestrian, tree, pole, building; ``box`` = [x0, y0, x1, y1] (pixel edges, x1/y1 exclusive) of the
  object's full silhouette inside the image (rendered alone), ``box_visible`` the same for its visible
  pixels (null if fully occluded), ``pixels`` / ``visible_pixels``, ``occluded`` = 1 - visible/pixels,
  ``occlusion_level`` (0: < 5 %, 1: < 50 %, 2: more), ``truncated`` (fraction of the projected 3D box
  outside the image), KITTI-style ``location_cam`` (bottom centre, camera frame), ``dimensions_hwl``,
  ``rotation_y``, and ``distance`` (m, camera to box centre);
* ``occupancy_gt.npz``: 2D GT occupancy grids from the object footprints (see :func:`occupancy_grid`):
  ``static`` (H, W) uint8 (objects that never move, at t = 0), ``frames`` (N, H, W) uint8 (everything at
  each frame time), ``resolution`` (m), ``origin`` (x, y of the corner of cell (0, 0); row i covers
  y in [oy + i res, oy + (i+1) res), column j covers x likewise), ``timestamps``;
  ``occupancy_gt.pgm`` + ``occupancy_gt.yaml``: the static grid for ROS map_server;
* ``sim_config.json``: the configuration used.

The vehicle frame ("base") is on the ground below the rear axle: x forward, y left, z up. The camera
frame is OpenCV (x right, y down, z forward). Everything is deterministic for a given seed.
"""
from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from . import models as W
from .writer import ensure_dir, write_calib, write_json, write_kitti_disparity, write_png
from ..render import Scene
from ..textures import shade
from ...io.atomic import atomic_write_bytes
from ...io.carmen import CarmenWriter
from ...io.mapserver import write_map_server
from ...io.tum import write_tum

__all__ = ["StreetConfig", "StreetWorld", "StereoRig", "LaserConfig", "generate_street", "build_world",
           "occupancy_grid"]

# CARMEN logs: ipc hostname of every message; readings in mm (no-return = max_range + 1, so that readers using
# either r >= max or r > max treat it as no-return).
_CARMEN_HOST = "holoscene-sim"

# Camera axes in the vehicle frame: cam x = -y, cam y = -z, cam z = +x.
R_BASE_CAM = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


@dataclass
class StereoRig:
    """Rectified stereo pair. ``focal`` None = 0.58 * width (KITTI-like 81 deg horizontal field of view);
    the principal point is the image centre. The left camera sits at (x, +baseline/2, height) in the
    vehicle frame, the right one baseline metres to its right."""

    width: int = 640
    height: int = 360
    focal: float | None = None
    baseline: float = 0.46
    x: float = 1.6
    mount_height: float = 1.3
    pitch_deg: float = 0.0

    def K(self) -> np.ndarray:
        f = self.focal if self.focal is not None else 0.58 * self.width
        return np.array([[f, 0.0, (self.width - 1) / 2.0], [0.0, f, (self.height - 1) / 2.0], [0.0, 0.0, 1.0]])

    def T_base_left(self) -> np.ndarray:
        p = math.radians(self.pitch_deg)  # positive = looking down
        R_pitch = np.array([[1.0, 0, 0], [0, math.cos(p), -math.sin(p)], [0, math.sin(p), math.cos(p)]])
        T = np.eye(4)
        T[:3, :3] = R_BASE_CAM @ R_pitch
        T[:3, 3] = [self.x, self.baseline / 2, self.mount_height]
        return T

    def T_base_right(self) -> np.ndarray:
        T_left_right = np.eye(4)
        T_left_right[0, 3] = self.baseline
        return self.T_base_left() @ T_left_right


@dataclass
class LaserConfig:
    """The front scanner (``laser.carmen.log``): horizontal, at (x, 0, height) in the vehicle frame, beams
    from -fov/2 (right) to +fov/2 (left). With ``corner_rig``, four more scanners of ``corner_fov_deg`` at
    the vehicle corners ``corners`` = ((x, y, yaw_deg), ...) are written as ROBOTLASER1 messages to
    ``laser_corners.carmen.log`` (same height, resolution, range, noise)."""

    fov_deg: float = 180.0
    resolution_deg: float = 0.5
    x: float = 3.6
    height: float = 0.5
    max_range: float = 50.0
    range_noise: float = 0.01
    dropout: float = 0.01
    corner_rig: bool = False
    corner_fov_deg: float = 90.0
    corners: tuple = ((3.6, 0.9, 45.0), (3.6, -0.9, -45.0), (-0.9, 0.9, 135.0), (-0.9, -0.9, -135.0))

    def __post_init__(self) -> None:
        corners = tuple(tuple(float(v) for v in c) for c in self.corners)
        if any(len(c) != 3 for c in corners):
            raise ValueError(f"laser corners must be (x, y, yaw_deg) triples, got {self.corners!r}")
        self.corners = corners

    def angles(self, fov_deg: float | None = None) -> np.ndarray:
        fov = self.fov_deg if fov_deg is None else fov_deg
        n = int(round(fov / self.resolution_deg)) + 1
        return np.radians(np.linspace(-fov / 2, fov / 2, n))


@dataclass
class StreetConfig:
    """Street sequence configuration (CLI flags mirror ``frames``, ``seed``, ``width``, ``height``)."""

    frames: int = 40
    seed: int = 0
    fps: float = 10.0
    ego_speed: float = 8.0
    straight: float = 15.0
    curve_radius: float = 90.0
    camera: StereoRig = field(default_factory=StereoRig)
    laser: LaserConfig = field(default_factory=LaserConfig)
    odom_noise_trans: float = 0.02   # relative std of each step's translation
    odom_noise_rot: float = 0.002    # rad of heading noise per metre travelled
    image_noise: float = 1.5         # grey-level std of sensor noise
    shadows: bool = True
    n_parked_fill: float = 0.65      # probability that a parking slot is used
    n_pedestrians: int = 10
    n_oncoming: int = 3
    n_lead: int = 1
    occupancy_resolution: float = 0.2

    def to_dict(self) -> dict:
        """Plain dict (JSON/YAML-dumpable) of every field, nested configs included."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> "StreetConfig":
        """Inverse of :meth:`to_dict`; unknown keys raise ValueError."""
        if not isinstance(data, dict):
            raise ValueError(f"config must be a mapping of StreetConfig fields, got {type(data).__name__}")
        data = dict(data)
        try:
            camera = StereoRig(**(data.pop("camera", None) or {}))
            laser = LaserConfig(**(data.pop("laser", None) or {}))
            return cls(camera=camera, laser=laser, **data)
        except TypeError as exc:
            raise ValueError(f"config: {exc}") from None

    def validate(self) -> None:
        if self.frames < 1:
            raise ValueError(f"frames must be >= 1, got {self.frames}")
        if self.camera.width < 16 or self.camera.height < 16:
            raise ValueError(f"camera width and height must be >= 16, got {self.camera.width}x{self.camera.height}")
        if self.camera.baseline <= 0:
            raise ValueError(f"camera baseline must be > 0, got {self.camera.baseline}")
        if self.fps <= 0:
            raise ValueError(f"fps must be > 0, got {self.fps}")
        if abs(self.curve_radius) < 20:
            raise ValueError(f"curve_radius must be >= 20 m in magnitude, got {self.curve_radius}")


@dataclass
class StreetWorld:
    """The generated world: road path, static scenery parts (world frame), objects, ego trajectory."""

    path: W.RoadPath
    scenery: list[W.Part]          # T_obj_part is the world pose here
    objects: list[W.SimObject]
    ego_s0: float
    config: StreetConfig
    s_range: tuple[float, float]
    crosswalk_s: float

    def time(self, k: int) -> float:
        return k / self.config.fps

    def ego_pose(self, t: float) -> np.ndarray:
        """GT T_world_base at time t."""
        x, y, th = self.path.point(self.ego_s0 + self.config.ego_speed * t, W.EGO_D)
        return W.pose_xy_yaw(x, y, th)

    def scene_at(self, t: float, only: int | None = None) -> Scene:
        """Ray-casting scene at time t (``only``: just the object with this id, for visibility tests)."""
        sc = Scene()
        if only is None:
            sc.add_plane([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], W.ASPHALT)
            for p in self.scenery:
                _add_part(sc, np.eye(4), p, -1)
        for ob in self.objects:
            if only is not None and ob.id != only:
                continue
            T = ob.pose(self.path, t)
            for p in ob.parts_at(t):
                _add_part(sc, T, p, ob.id)
        return sc


def _add_part(sc: Scene, T_world_obj: np.ndarray, p: W.Part, object_id: int) -> int:
    T = T_world_obj @ p.T_obj_part
    if p.kind == "box":
        return sc.add_box(T, p.params, p.material, object_id)
    if p.kind == "cylinder":
        return sc.add_cylinder(T, p.params[0], p.params[1], p.material, object_id)
    if p.kind == "sphere":
        return sc.add_sphere(T[:3, 3], p.params[0], p.material, object_id)
    if p.kind == "quad":
        return sc.add_quad(T, p.params[0], p.params[1], p.material, object_id)
    raise ValueError(f"unknown part kind {p.kind!r}")


# ---- world generation ---------------------------------------------------------------------------------
def build_world(cfg: StreetConfig) -> StreetWorld:
    """Generate the street for ``cfg.seed`` (deterministic)."""
    cfg.validate()
    rng = np.random.default_rng(cfg.seed)
    path = W.RoadPath(cfg.straight, cfg.curve_radius)
    duration = (cfg.frames - 1) / cfg.fps
    ego_s0 = 0.0
    travel = cfg.ego_speed * duration
    s_lo, s_hi = ego_s0 - 15.0, ego_s0 + travel + 75.0
    crosswalk_s = ego_s0 + travel + rng.uniform(10.0, 16.0)
    scenery: list[W.Part] = []

    def strip(d_in: float, d_out: float, z0: float, h: float, mat: int, seg: float = 4.0) -> None:
        """Boxes covering lateral [d_in, d_out] (either side sign) along the whole street."""
        dm, width = (d_in + d_out) / 2, abs(d_out - d_in)
        s = s_lo
        while s < s_hi:
            sc = s + seg / 2
            x, y, th = path.point(sc, dm)
            length = seg * (path.scale(dm) if sc > path.straight else 1.0) + 0.08
            scenery.append(W.Part("box", W.pose_xy_yaw(x, y, th, z0 + h / 2), (length, width, h), mat))
            s += seg

    for side in (1.0, -1.0):
        strip(side * W.CURB_IN, side * (W.CURB_IN + W.CURB_W), 0.0, W.CURB_H, W.CURB)
        strip(side * (W.CURB_IN + W.CURB_W), side * W.WALK_OUT, 0.0, W.CURB_H, W.SIDEWALK)
        strip(side * W.WALK_OUT, side * W.YARD_OUT, 0.0, 0.05, W.GRASS, seg=6.0)

    def flat_quad(s: float, d: float, length: float, width: float, mat: int, z: float = 0.004) -> None:
        x, y, th = path.point(s, d)
        scenery.append(W.Part("quad", W.pose_xy_yaw(x, y, th, z), (length, width), mat))

    # Lane markings: dashed centre line (3 m on 9 m), solid edge lines, zebra crossing.
    s = s_lo
    while s < s_hi:
        if abs(s - crosswalk_s) > 4.0:
            flat_quad(s + 1.5, 0.0, 3.0, 0.15, W.PAINT)
        s += 9.0
    s = s_lo
    while s < s_hi:
        for side in (1.0, -1.0):
            if abs(s + 1.5 - crosswalk_s) > 3.5:
                flat_quad(s + 1.5, side * (W.LANE_W - 0.1), 3.0 * path.scale(side * W.LANE_W) + 0.05, 0.15,
                          W.PAINT)
        s += 3.0
    for k in range(-3, 4):
        flat_quad(crosswalk_s, k * 1.0, 3.0, 0.5, W.PAINT)

    objects: list[W.SimObject] = []

    def add(cls, size, parts_at, motion, moving=False, obstacle=("rect",), **attr) -> W.SimObject:
        ob = W.SimObject(len(objects), cls, tuple(float(v) for v in size), parts_at, motion, moving, obstacle,
                         attr)
        objects.append(ob)
        return ob

    def vehicle(kind: str):
        paint = W.PAINT0 + int(rng.integers(len(W.VEHICLE_COLORS)))
        maker = {"car": W.make_car, "van": W.make_van, "truck": W.make_truck}[kind]
        size, parts = maker(rng, paint)
        return size, parts, paint

    def vehicle_kind(p_truck: float = 0.08, p_van: float = 0.2) -> str:
        u = rng.uniform()
        return "truck" if u < p_truck else ("van" if u < p_truck + p_van else "car")

    # Buildings (both sides), with their facade towards the road.
    for side in (1.0, -1.0):
        s = s_lo - rng.uniform(0, 8)
        while s < s_hi + 10:
            length = rng.uniform(8.0, 20.0)
            depth = rng.uniform(9.0, 14.0)
            height = rng.uniform(6.5, 22.0)
            setback = rng.uniform(10.5, 13.0)
            parts = W.make_building(rng, length, depth, height)
            sc = s + length / 2
            d = side * (setback + depth / 2)
            yaw = 0.0 if side < 0 else math.pi
            add("building", (length, depth, height), W._fixed(parts), W._static(sc, d, yaw))
            s += length + rng.uniform(0.5, 4.0)

    # Trees and street lamps on the sidewalks near the curb.
    for side in (1.0, -1.0):
        s = s_lo + rng.uniform(0, 6)
        while s < s_hi:
            if abs(s - crosswalk_s) > 4.0:
                size, parts, trunk_r = W.make_tree(rng)
                add("tree", size, W._fixed(parts), W._static(s, side * (W.CURB_IN + 0.9 + rng.uniform(0, 0.3))),
                    obstacle=("circle", trunk_r))
            s += rng.uniform(9.0, 15.0)
        s = s_lo + rng.uniform(0, 10)
        while s < s_hi:
            size, parts = W.make_pole(toward_road=-1.0)
            yaw = 0.0 if side > 0 else math.pi  # arm (object -y) towards the road
            add("pole", size, W._fixed(parts), W._static(s, side * (W.CURB_IN + 0.45), yaw),
                obstacle=("circle", 0.08))
            s += rng.uniform(22.0, 30.0)

    # Parked vehicles in both parking lanes (none on the crossing).
    for side in (1.0, -1.0):
        s = s_lo + rng.uniform(0, 3)
        while s < s_hi:
            kind = vehicle_kind(0.05, 0.2)
            size, parts, paint = vehicle(kind)
            sc = s + size[0] / 2
            if rng.uniform() < cfg.n_parked_fill and abs(sc - crosswalk_s) > size[0] / 2 + 3.0:
                d = side * (W.LANE_W + W.PARK_W / 2 + rng.uniform(-0.1, 0.1))
                yaw = (0.0 if side < 0 else math.pi) + rng.uniform(-0.03, 0.03)
                add(kind, size, W._fixed(parts), W._static(sc, d, yaw), color=W.VEHICLE_COLORS[paint - W.PAINT0])
            s += size[0] + rng.uniform(1.0, 3.5)

    # Moving vehicles: lead vehicle(s) in the ego lane, oncoming traffic in the left lane.
    s_next = ego_s0 + rng.uniform(14.0, 22.0)
    for _ in range(cfg.n_lead):
        kind = vehicle_kind(0.1, 0.25)
        size, parts, paint = vehicle(kind)
        v = cfg.ego_speed * rng.uniform(0.9, 1.1)
        s0 = s_next + size[0] / 2
        add(kind, size, W._fixed(parts), (lambda t, s0=s0, v=v: (s0 + v * t, W.EGO_D, 0.0)), moving=True,
            color=W.VEHICLE_COLORS[paint - W.PAINT0], speed=v)
        s_next = s0 + size[0] / 2 + rng.uniform(12.0, 20.0)
    s_next = ego_s0 + rng.uniform(15.0, 25.0)
    for _ in range(cfg.n_oncoming):
        kind = vehicle_kind(0.12, 0.25)
        size, parts, paint = vehicle(kind)
        v = rng.uniform(7.0, 11.0)
        s0 = s_next + size[0] / 2
        add(kind, size, W._fixed(parts), (lambda t, s0=s0, v=v: (s0 - v * t, -W.EGO_D, math.pi)), moving=True,
            color=W.VEHICLE_COLORS[paint - W.PAINT0], speed=v)
        s_next = s0 + size[0] / 2 + rng.uniform(10.0, 30.0)

    # Pedestrians: walking along the sidewalks, and some on the zebra crossing.
    for i in range(cfg.n_pedestrians):
        side = 1.0 if rng.uniform() < 0.5 else -1.0
        d = side * rng.uniform(W.CURB_IN + 1.6, W.WALK_OUT - 0.5)
        s0 = rng.uniform(ego_s0 + 3.0, s_hi - 10.0)
        direction = 1.0 if rng.uniform() < 0.5 else -1.0
        v = rng.uniform(0.9, 1.6) if rng.uniform() < 0.85 else 0.0
        size, parts_at = W.make_pedestrian(rng, v)
        yaw = 0.0 if direction > 0 else math.pi
        add("pedestrian", size, parts_at, (lambda t, s0=s0, d=d, v=v * direction, yaw=yaw: (s0 + v * t, d, yaw)),
            moving=v > 0, speed=v)
    for i in range(int(rng.integers(1, 3))):
        v = rng.uniform(1.1, 1.5)
        d0 = -(W.CURB_IN + rng.uniform(-1.0, 2.0))
        s0 = crosswalk_s + rng.uniform(-1.0, 1.0)
        size, parts_at = W.make_pedestrian(rng, v)
        add("pedestrian", size, parts_at, (lambda t, s0=s0, d0=d0, v=v: (s0, d0 + v * t, math.pi / 2)),
            moving=True, speed=v)

    return StreetWorld(path, scenery, objects, ego_s0, cfg, (s_lo, s_hi), crosswalk_s)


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


def frame_labels(world: StreetWorld, t: float, k: int, hits_obj: np.ndarray, K: np.ndarray,
                 T_world_cam: np.ndarray) -> dict:
    """Labels of frame k: 3D boxes of every object, and 2D boxes / truncation / occlusion of those in view.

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
    return {"frame": k, "timestamp": round(t, 6), "image_size": [Wd, H], "objects": in_view, "boxes_3d": boxes3d}


# ---- the sequence ---------------------------------------------------------------------------------------
def _scan(scene: Scene, T_world_laser: np.ndarray, angles: np.ndarray, las: LaserConfig,
          rng: np.random.Generator) -> np.ndarray:
    """One horizontal scan: exact ranges + Gaussian noise; misses and dropouts -> max_range + 1."""
    yaw = _yaw(T_world_laser)
    dirs = np.stack([np.cos(yaw + angles), np.sin(yaw + angles), np.zeros_like(angles)], axis=1)
    exact, _ = scene.cast_rays(T_world_laser[:3, 3], dirs, las.max_range)
    ranges = exact + las.range_noise * rng.standard_normal(len(angles))
    drop = (rng.uniform(size=len(angles)) < las.dropout) | ~np.isfinite(exact) | (ranges > las.max_range)
    return np.where(drop, las.max_range + 1.0, np.maximum(ranges, 0.0))


def _yaw(T: np.ndarray) -> float:
    return math.atan2(T[1, 0], T[0, 0])


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def generate_street(out_dir: str | Path, config: StreetConfig | None = None, progress: bool = True,
                    callback: Callable[[int, dict], None] | None = None) -> StreetWorld:
    """Render the street sequence described by ``config`` into ``out_dir`` (layout in the module doc).
    Returns the generated world. ``callback(k, frame)`` receives the in-memory frame (images, disparity,
    hits) after each frame is written."""
    cfg = config or StreetConfig()
    cfg.validate()
    out = ensure_dir(out_dir)
    for sub in ("image_2", "image_3", "disp_gt", "labels"):
        ensure_dir(out / sub)
    world = build_world(cfg)
    rig, las = cfg.camera, cfg.laser
    K = rig.K()
    f, b = K[0, 0], rig.baseline
    mats = W.street_materials()
    rng = np.random.default_rng([cfg.seed, 1])
    angles = las.angles()
    T_base_laser = W.pose(None, (las.x, 0.0, las.height))

    write_calib(out / "calib.txt", K, b, extra={"T_base_cam2": rig.T_base_left()[:3, :4],
                                                 "T_base_laser": T_base_laser[:3, :4]})
    atomic_write_bytes(out / "sim_config.json", (json.dumps(cfg.to_dict(), indent=1, sort_keys=True) + "\n").encode())

    carmen = CarmenWriter(
        comments=[f"holoscene street simulator, seed {cfg.seed}, {cfg.frames} frames at {cfg.fps} Hz",
                  f"one front scanner: {len(angles)} readings over {las.fov_deg:g} deg (right to left), "
                  f"{las.x:g} m ahead of the rear axle, {las.height:g} m high; readings > {las.max_range:g} m "
                  f"are no-return",
                  "FLASER x y theta = laser pose from odometry; odom_x odom_y odom_theta = wheel odometry"],
        params={"robot_frontlaser_offset": f"{las.x:g}", "robot_front_laser_max": f"{las.max_range:g}",
                "laser_front_laser_fov": f"{las.fov_deg:g}", "laser_front_laser_resolution": f"{las.resolution_deg:g}"},
        host=_CARMEN_HOST, range_decimals=3)

    corner_log = None
    corner_angles = las.angles(las.corner_fov_deg)
    rng_corner = np.random.default_rng([cfg.seed, 2])
    if las.corner_rig:
        corner_log = CarmenWriter(
            comments=[f"holoscene street simulator, seed {cfg.seed}: {len(las.corners)} corner scanners, "
                      f"{len(corner_angles)} readings over {las.corner_fov_deg:g} deg each, {las.height:g} m high",
                      "ROBOTLASER1, one message per scanner and frame, in the order of corners (x, y, yaw_deg) = "
                      + "; ".join(f"({x:g}, {y:g}, {a:g})" for x, y, a in las.corners),
                      "laser_pose = odometry pose composed with the scanner mount; robot_pose = wheel odometry",
                      f"readings > {las.max_range:g} m are no-return"],
            params={"robot_rearlaser_offset": "0", "laser_corner_laser_fov": f"{las.corner_fov_deg:g}",
                    "laser_corner_laser_resolution": f"{las.resolution_deg:g}",
                    "laser_corner_laser_max": f"{las.max_range:g}"},
            host=_CARMEN_HOST, range_decimals=3)
    stamps, gt_poses, cam_poses, odom_poses = [], [], [], []
    odom = None
    prev_gt = None
    from concurrent.futures import ThreadPoolExecutor

    from ... import get_num_threads

    pool = ThreadPoolExecutor(1) if get_num_threads() > 1 else None
    iterator = range(cfg.frames)
    if progress:
        from tqdm import tqdm

        iterator = tqdm(iterator, desc="sim street", unit="frame")
    try:
        for k in iterator:
            t = world.time(k)
            T_wb = world.ego_pose(t)
            # Wheel odometry: GT increments with noise, integrated.
            if odom is None:
                odom = T_wb.copy()
                tv = rv = 0.0
            else:
                inc = np.linalg.inv(prev_gt) @ T_wb
                dist = float(np.hypot(inc[0, 3], inc[1, 3]))
                dth = _yaw(inc)
                n_t = 1.0 + cfg.odom_noise_trans * rng.standard_normal()
                dth_n = dth + cfg.odom_noise_rot * dist * rng.standard_normal()
                inc_n = W.pose_xy_yaw(inc[0, 3] * n_t, inc[1, 3] * n_t, dth_n)
                odom = odom @ inc_n
                tv, rv = dist * n_t * cfg.fps, dth_n * cfg.fps
            prev_gt = T_wb
            scene = world.scene_at(t)
            T_wl = T_wb @ rig.T_base_left()
            T_wr = T_wb @ rig.T_base_right()
            scene.build()  # before the two views render concurrently (casting a built scene is thread-safe)

            def view(T_wc: np.ndarray, image_seed: int):
                h = scene.cast_camera(K, T_wc, rig.width, rig.height)
                return h, shade(h, mats, K, T_wc, scene=scene if cfg.shadows else None, noise_sigma=cfg.image_noise,
                                seed=image_seed)

            seeds = (cfg.seed * 100003 + 2 * k, cfg.seed * 100003 + 2 * k + 1)
            if pool is not None:  # numpy and the caster release the GIL: the two views overlap
                fut = pool.submit(view, T_wr, seeds[1])
                hl, left = view(T_wl, seeds[0])
                hr, right = fut.result()
            else:
                hl, left = view(T_wl, seeds[0])
                hr, right = view(T_wr, seeds[1])
            disp = np.full(hl.depth.shape, np.nan, np.float32)
            valid = hl.valid
            disp[valid] = (f * b / hl.depth[valid].astype(np.float64)).astype(np.float32)
            name = f"{k:06d}.png"
            write_png(out / "image_2" / name, left)
            write_png(out / "image_3" / name, right)
            write_kitti_disparity(out / "disp_gt" / name, disp)

            # Laser: cast, then noise and dropouts.
            ranges = _scan(scene, T_wb @ T_base_laser, angles, las, rng)
            oyaw = _yaw(odom)
            lx = odom[0, 3] + las.x * math.cos(oyaw)
            ly = odom[1, 3] + las.x * math.sin(oyaw)
            carmen.odom(odom[0, 3], odom[1, 3], _wrap(oyaw), tv, rv, 0.0, t)
            carmen.flaser(ranges, (lx, ly, _wrap(oyaw)), (odom[0, 3], odom[1, 3], _wrap(oyaw)), t)
            if corner_log is not None:
                for cx, cy, cyaw in las.corners:
                    T_bc = W.pose_xy_yaw(cx, cy, math.radians(cyaw), las.height)
                    r_c = _scan(scene, T_wb @ T_bc, corner_angles, las, rng_corner)
                    T_oc = odom @ T_bc
                    corner_log.robotlaser1(r_c, corner_angles[0], math.radians(las.corner_fov_deg),
                                           math.radians(las.resolution_deg), las.max_range, las.range_noise,
                                           (T_oc[0, 3], T_oc[1, 3], _wrap(_yaw(T_oc))),
                                           (odom[0, 3], odom[1, 3], _wrap(oyaw)), tv, rv, t)

            labels = frame_labels(world, t, k, hl.object_id, K, T_wl)
            write_json(out / "labels" / f"{k:06d}.json", labels)
            stamps.append(t)
            gt_poses.append(T_wb)
            cam_poses.append(T_wl)
            odom_poses.append(odom.copy())
            if callback is not None:
                callback(k, {"left": left, "right": right, "disparity": disp, "hits_left": hl, "ranges": ranges,
                             "T_world_base": T_wb, "labels": labels})

    finally:
        if pool is not None:
            pool.shutdown()
    carmen.save(out / "laser.carmen.log")
    if corner_log is not None:
        corner_log.save(out / "laser_corners.carmen.log")
    write_tum(out / "poses.tum", stamps, gt_poses, "GT vehicle poses T_world_base (rear axle, on the ground)")
    write_tum(out / "camera_poses.tum", stamps, cam_poses, "GT left camera poses T_world_cam2 (OpenCV frame)")
    write_tum(out / "odometry.tum", stamps, odom_poses, "wheel odometry of the vehicle (noisy)")
    atomic_write_bytes(out / "times.txt", "".join(f"{t:.6f}\n" for t in stamps).encode())

    # GT occupancy over the street's extent.
    res = cfg.occupancy_resolution
    pts = np.array([world.path.point(s, d)[:2] for s in np.linspace(*world.s_range, 64)
                    for d in (-W.YARD_OUT - 14, W.YARD_OUT + 14)])
    origin = (math.floor(pts[:, 0].min() / res) * res, math.floor(pts[:, 1].min() / res) * res)
    shape = (int(math.ceil((pts[:, 1].max() - origin[1]) / res)), int(math.ceil((pts[:, 0].max() - origin[0]) / res)))
    static = occupancy_grid(world, 0.0, res, origin, shape, moving=False)
    frames = np.stack([occupancy_grid(world, t, res, origin, shape) for t in stamps])
    write_map_server(out, static.astype(np.float64), res, origin, name="occupancy_gt", png=False)
    save_npz_deterministic(out / "occupancy_gt.npz", static=static, frames=frames, resolution=np.float64(res),
                           origin=np.asarray(origin, np.float64), timestamps=np.asarray(stamps, np.float64))
    return world


def save_npz_deterministic(path: str | Path, **arrays: np.ndarray) -> None:
    """Like numpy.savez_compressed, but byte-identical for identical arrays (fixed zip timestamps)."""
    import io as _io
    import zipfile

    buf = _io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name, arr in arrays.items():
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            member = _io.BytesIO()
            np.lib.format.write_array(member, np.asanyarray(arr), allow_pickle=False)
            zf.writestr(info, member.getvalue())
    atomic_write_bytes(path, buf.getvalue())
