"""Writers of the street sequence's files, in the ecosystem's layouts (all outputs atomic).

* KITTI stereo: ``image_2/NNNNNN.png`` (left), ``image_3/NNNNNN.png`` (right), ``disp_gt/NNNNNN.png``
  (16-bit PNG, disparity * 256, 0 = invalid), ``calib.txt`` (``P2:``/``P3:`` 3x4 rows, plus ``baseline:``
  and ``focal:`` lines).
* CARMEN laser logs: :class:`holoscene.io.carmen.CarmenWriter`, set up (header comments, PARAMs) by
  :func:`front_laser_log` / :func:`corner_laser_log`.
* TUM trajectories: :func:`holoscene.io.tum.write_tum`.
* Per-frame labels: JSON; the configuration: ``sim_config.json``.
* GT occupancy: ``occupancy_gt.npz`` (deterministic zip) + ``occupancy_gt.pgm`` / ``.yaml`` (ROS map_server).
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Iterable

import cv2
import numpy as np

from ...io.atomic import atomic_write_bytes
from ...io.carmen import CarmenWriter
from ...io.disparity import KITTI_MAX_DISPARITY
from ...io.disparity import read_kitti_png as read_kitti_disparity  # noqa: F401  (the one KITTI PNG reader)
from ...io.mapserver import write_map_server
from ..sequence import write_json  # the labels' JSON: one line, keys sorted

__all__ = ["write_png", "write_kitti_disparity", "read_kitti_disparity", "write_calib", "write_json",
           "write_sim_config", "front_laser_log", "corner_laser_log", "write_occupancy_gt", "save_npz_deterministic"]

# CARMEN logs: ipc hostname of every message; readings in mm (no-return = max_range + 1, so that readers using
# either r >= max or r > max treat it as no-return).
_CARMEN_HOST = "holoscene-sim"


def write_png(path: str | os.PathLike, image: np.ndarray) -> None:
    """Write an RGB (H, W, 3) or grey (H, W) uint8 image (or uint16 grey) as PNG, atomically."""
    img = np.asarray(image)
    if img.ndim == 3:
        if img.shape[2] != 3:
            raise ValueError(f"image must have shape (H, W) or (H, W, 3), got {img.shape}")
        img = cv2.cvtColor(img, cv2.COLOR_RGB2BGR)
    ok, buf = cv2.imencode(".png", img, [cv2.IMWRITE_PNG_COMPRESSION, 1])
    if not ok:
        raise OSError(f"could not encode PNG for {path}")
    atomic_write_bytes(path, buf.tobytes())


def write_kitti_disparity(path: str | os.PathLike, disparity: np.ndarray) -> None:
    """KITTI disparity PNG: uint16 round(d * 256), 0 = invalid. NaN, d <= 0 and d >= 65535/256 are invalid
    (unlike :func:`holoscene.io.disparity.write_kitti_png`, which raises on out-of-range values; and PNG
    compression level 1, fast, for the simulator)."""
    d = np.asarray(disparity, dtype=np.float64)
    if d.ndim != 2:
        raise ValueError(f"disparity must have shape (H, W), got {d.shape}")
    valid = np.isfinite(d) & (d > 0) & (d < KITTI_MAX_DISPARITY)
    out = np.zeros(d.shape, np.uint16)
    out[valid] = np.clip(np.round(d[valid] * 256.0), 1, 65535).astype(np.uint16)
    write_png(path, out)


def _row(values: Iterable[float]) -> str:
    return " ".join(f"{v:.12e}" for v in values)


def write_calib(path: str | os.PathLike, K: np.ndarray, baseline: float, extra: dict | None = None) -> None:
    """KITTI-style calib.txt of a rectified pair whose reference frame is the LEFT camera (cam 2):
    ``P2 = K [I | 0]``, ``P3 = K [I | (-baseline, 0, 0)]``, then ``baseline:`` (m) and ``focal:`` (px)
    lines, and one ``key: values`` line per entry of ``extra`` (lists flattened)."""
    K = np.asarray(K, np.float64)
    P2 = np.c_[K, np.zeros(3)]
    P3 = np.c_[K, K @ np.array([-baseline, 0.0, 0.0])]
    lines = [f"P2: {_row(P2.ravel())}", f"P3: {_row(P3.ravel())}", f"baseline: {baseline:.12e}",
             f"focal: {K[0, 0]:.12e}"]
    for key, val in (extra or {}).items():
        lines.append(f"{key}: {_row(np.ravel(val))}")
    atomic_write_bytes(path, ("\n".join(lines) + "\n").encode())


def write_sim_config(path: str | os.PathLike, config: dict) -> None:
    """``sim_config.json``: the configuration dict, indented, keys sorted."""
    write_json(path, config, indent=1)


def front_laser_log(cfg, n_readings: int) -> CarmenWriter:
    """The CARMEN writer of ``laser.carmen.log`` (front scanner, FLASER + ODOM) for a StreetConfig."""
    las = cfg.laser
    return CarmenWriter(
        comments=[f"holoscene street simulator, seed {cfg.seed}, {cfg.frames} frames at {cfg.fps} Hz",
                  f"one front scanner: {n_readings} readings over {las.fov_deg:g} deg (right to left), "
                  f"{las.x:g} m ahead of the rear axle, {las.height:g} m high; readings > {las.max_range:g} m "
                  f"are no-return",
                  "FLASER x y theta = laser pose from odometry; odom_x odom_y odom_theta = wheel odometry"],
        params={"robot_frontlaser_offset": f"{las.x:g}", "robot_front_laser_max": f"{las.max_range:g}",
                "laser_front_laser_fov": f"{las.fov_deg:g}", "laser_front_laser_resolution": f"{las.resolution_deg:g}"},
        host=_CARMEN_HOST, range_decimals=3)


def corner_laser_log(cfg, n_readings: int) -> CarmenWriter:
    """The CARMEN writer of ``laser_corners.carmen.log`` (corner scanners, ROBOTLASER1) for a StreetConfig."""
    las = cfg.laser
    return CarmenWriter(
        comments=[f"holoscene street simulator, seed {cfg.seed}: {len(las.corners)} corner scanners, "
                  f"{n_readings} readings over {las.corner_fov_deg:g} deg each, {las.height:g} m high",
                  "ROBOTLASER1, one message per scanner and frame, in the order of corners (x, y, yaw_deg) = "
                  + "; ".join(f"({x:g}, {y:g}, {a:g})" for x, y, a in las.corners),
                  "laser_pose = odometry pose composed with the scanner mount; robot_pose = wheel odometry",
                  f"readings > {las.max_range:g} m are no-return"],
        params={"robot_rearlaser_offset": "0", "laser_corner_laser_fov": f"{las.corner_fov_deg:g}",
                "laser_corner_laser_resolution": f"{las.resolution_deg:g}",
                "laser_corner_laser_max": f"{las.max_range:g}"},
        host=_CARMEN_HOST, range_decimals=3)


def write_occupancy_gt(out_dir: str | os.PathLike, occupancy: dict, stamps) -> None:
    """``occupancy_gt.npz`` (static, frames, resolution, origin, timestamps) and the static grid as
    ``occupancy_gt.pgm`` + ``occupancy_gt.yaml``; ``occupancy`` as from
    :func:`holoscene.sim.street.labels.occupancy_gt`."""
    out = Path(out_dir)
    static, res, origin = occupancy["static"], occupancy["resolution"], occupancy["origin"]
    write_map_server(out, static.astype(np.int8), res, origin, name="occupancy_gt", png=False)  # 1 occupied, 0 free
    save_npz_deterministic(out / "occupancy_gt.npz", static=static, frames=occupancy["frames"],
                           resolution=np.float64(res), origin=np.asarray(origin, np.float64),
                           timestamps=np.asarray(stamps, np.float64))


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
