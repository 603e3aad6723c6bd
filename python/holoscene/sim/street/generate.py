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
  ``rotation_y``, and ``distance`` (m, camera to box centre). ``regions`` lists the background regions
  (:func:`holoscene.sim.street.labels.region_labels`): ``class`` sky / road / sidewalk / grass, ``box`` of
  the visible extent of one connected component (>= 0.2 % of the image), ``pixels``;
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

import math
from pathlib import Path
from typing import Callable

import numpy as np

from . import models as W
from ..render import Scene
from ..textures import shade
from .config import LaserConfig, StreetConfig
from .labels import frame_labels, occupancy_gt
from .world import StreetWorld, build_world
from ..sequence import frame_range, prepare_output
from .writer import (corner_laser_log, front_laser_log, write_calib, write_json, write_kitti_disparity,
                     write_occupancy_gt, write_png, write_sim_config)
from ...io.atomic import atomic_directory, atomic_write_bytes
from ...io.tum import write_tum

__all__ = ["generate_street"]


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
    hits) after each frame is rendered.

    All or nothing: the files are written into a temporary folder beside ``out_dir`` and moved into it at
    the end (a failure, a full disk or a kill leaves ``out_dir`` as it was)."""
    cfg = config or StreetConfig()
    cfg.validate()
    with atomic_directory(out_dir) as tmp:
        return _render_street(tmp, cfg, progress, callback)


def _render_street(out_dir: Path, cfg: StreetConfig, progress: bool,
                   callback: Callable[[int, dict], None] | None) -> StreetWorld:
    out = prepare_output(out_dir, ("image_2", "image_3", "disp_gt", "labels"))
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
    write_sim_config(out / "sim_config.json", cfg.to_dict())

    carmen = front_laser_log(cfg, len(angles))
    corner_angles = las.angles(las.corner_fov_deg)
    rng_corner = np.random.default_rng([cfg.seed, 2])
    corner_log = corner_laser_log(cfg, len(corner_angles)) if las.corner_rig else None
    stamps, gt_poses, cam_poses, odom_poses = [], [], [], []
    odom = None
    prev_gt = None
    from concurrent.futures import ThreadPoolExecutor

    from ... import get_num_threads

    pool = ThreadPoolExecutor(1) if get_num_threads() > 1 else None
    try:
        for k in frame_range(cfg.frames, "sim street", progress):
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

            labels = frame_labels(world, t, k, hl.object_id, K, T_wl, hl.material)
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
    write_occupancy_gt(out, occupancy_gt(world, stamps, cfg.occupancy_resolution), stamps)
    return world
