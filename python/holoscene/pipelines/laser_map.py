"""Laser odometry + occupancy mapping of a CARMEN log.

Every scan is registered by ICP (scan-to-map over recent keyframes by default, initial guess from the
odometry increment), then inserted into an occupancy grid at its ICP pose. Outputs: ``trajectory.tum``
(robot base poses: the laser pose moved back by ``PARAM robot_frontlaser_offset``), ``map.pgm`` +
``map.yaml`` (ROS map_server, trinary) and ``map.png``.
"""
from __future__ import annotations

import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import get_memory_limit
from ..config import Config, option
from ..grid import OccupancyGrid, SensorModel
from ..io.atomic import atomic_directory
from ..io.carmen import CarmenLog, read_carmen
from ..io.mapserver import write_map_server
from ..io.tum import write_tum
from ..registration import LaserOdometry, LaserOdometryConfig, scan_to_points, se2

__all__ = ["LaserMapConfig", "LaserMapResult", "run_laser_map", "DEFAULT_MAX_RANGE"]

DEFAULT_MAX_RANGE = 80.0  #: used when neither the config nor the log's PARAMs give a maximum range
# log-odds float + observed flag + mark byte per cell (the C++ grid), + the trinary map and the PGM/PNG images
_GRID_BYTES_PER_CELL = 6 + 1 + 2


@dataclass
class LaserMapConfig(Config):
    """Settings of :func:`run_laser_map` (the CLI flags write into them). The ICP settings (metric, gate,
    trimming) and the odometry mode live in ``odometry``; ``odometry.max_range`` is set from ``max_range``."""

    resolution: float = option(0.05, gt=0, doc="grid cell size (m)")
    max_range: float | None = option(None, gt=0, doc="readings >= this are no-returns; null: the log's PARAM, else 80 m")
    use_odometry: bool = option(True, doc="initial guess from the odometry increments (else constant velocity)")
    margin: float = option(1.0, ge=0, doc="grid margin around the trajectory and all hits (m)")
    odometry: LaserOdometryConfig = field(default_factory=LaserOdometryConfig)
    sensor_model: SensorModel = field(default_factory=SensorModel)


@dataclass
class LaserMapResult:
    """What :func:`run_laser_map` produced."""

    timestamps: np.ndarray  #: (N,)
    T_world_laser: np.ndarray  #: (N, 3, 3) ICP poses of the laser
    T_world_base: np.ndarray  #: (N, 3, 3) robot base poses (written to trajectory.tum)
    T_world_laser_odometry: np.ndarray  #: (N, 3, 3) the log's laser poses (odometry)
    used_icp: np.ndarray  #: (N,) bool, False where the prediction was kept
    grid: OccupancyGrid
    paths: dict[str, Path]
    ms_per_scan: float  #: odometry + grid insertion, wall time per scan
    ms_odometry: float
    ms_mapping: float


def _progress(iterable, total: int, desc: str, enabled: bool):
    if not enabled:
        return iterable
    from tqdm import tqdm

    return tqdm(iterable, total=total, desc=desc, unit="scan", file=sys.stderr, leave=False)


def _read_log(path, progress: bool) -> CarmenLog:
    """A CARMEN log, or a ROS bag (LaserScan + Odometry + tf, topics chosen automatically)."""
    from ..io.rosbag import is_bag

    if is_bag(path):
        from ..io.rosbag.laser import read_laser_bag

        return read_laser_bag(path, progress=progress)
    return read_carmen(path)


def _check_grid_budget(points: list[np.ndarray], cfg: LaserMapConfig, what: str) -> tuple[np.ndarray, np.ndarray]:
    """Corners (lo, hi) of the grid that holds ``points`` plus the margin; ValueError naming the extent,
    ``resolution`` and the bytes needed when that grid is over the memory limit (checked before allocating)."""
    # x and y rows: numpy's min/max along axis 0 of an (N, 2) array is ~40x slower than along contiguous rows
    xy = np.ascontiguousarray(np.concatenate(points).T)
    if not np.all(np.isfinite(xy)):
        raise ValueError(f"log: {what} are not all finite")
    lo = np.floor((xy.min(axis=1) - cfg.margin) / cfg.resolution) * cfg.resolution
    hi = np.ceil((xy.max(axis=1) + cfg.margin) / cfg.resolution) * cfg.resolution
    cells = np.maximum(1.0, np.ceil((hi - lo) / cfg.resolution - 1e-9))
    need = float(cells[0] * cells[1] * _GRID_BYTES_PER_CELL)
    if need > get_memory_limit():
        raise ValueError(
            f"resolution: a {hi[0] - lo[0]:.6g} m x {hi[1] - lo[1]:.6g} m map ({what} span x {lo[0]:.6g}..{hi[0]:.6g}, "
            f"y {lo[1]:.6g}..{hi[1]:.6g}) at resolution {cfg.resolution:g} m is {int(cells[0])} x {int(cells[1])} "
            f"cells and would need {need:.0f} bytes ({need / 2**30:.3g} GiB), over the memory limit of "
            f"{get_memory_limit() / 2**30:.3g} GiB (a larger resolution, a log without corrupt poses, or "
            f"--memory-limit / holoscene.set_memory_limit)")
    return lo, hi


def run_laser_map(log: str | os.PathLike | CarmenLog, out_dir: str | os.PathLike | None,
                  config: LaserMapConfig | None = None, progress: bool = True) -> LaserMapResult:
    """Laser odometry + mapping of a CARMEN log (or a ROS bag, or an already read log); writes the outputs into ``out_dir`` (created if missing;
    None writes nothing)."""
    if config is not None and not isinstance(config, LaserMapConfig):
        raise ValueError(f"config must be a LaserMapConfig, got {type(config).__name__}")
    cfg = (config or LaserMapConfig()).validate()
    carmen = log if isinstance(log, CarmenLog) else _read_log(log, progress)
    if not getattr(carmen, "has_odometry", True):  # a bag without odometry: constant-velocity guess
        cfg = cfg.updated({"use_odometry": False})
    scans = carmen.scans
    if not scans:
        raise ValueError("log: the CARMEN log has no FLASER scans")
    max_range = cfg.max_range if cfg.max_range is not None else (carmen.max_range if carmen.max_range is not None else DEFAULT_MAX_RANGE)
    cfg = cfg.updated({"max_range": float(max_range), "odometry.max_range": float(max_range)})  # as used
    odo_cfg = cfg.odometry
    # every argument and the output budget are checked before any work: the map extent of the log's own
    # poses (a corrupt pose or a tiny resolution fails here, not after minutes of ICP)
    _check_grid_budget([np.array(s.laser_pose[:2])[None] for s in scans], cfg, "the log's odometry poses")
    odometry = LaserOdometry(odo_cfg)

    # 1. laser odometry
    t0 = time.perf_counter()
    for s in _progress(scans, len(scans), "laser odometry", progress):
        odom = s.laser_pose if cfg.use_odometry else None
        if not cfg.use_odometry and not odometry.steps:
            odom = s.laser_pose  # anchor the first scan in the log's frame
        odometry.update(s.ranges, s.angles, odom=odom, timestamp=s.timestamp)
    t1 = time.perf_counter()
    T_laser = odometry.poses

    # 2. grid sized to the trajectory and every hit (no-returns do not touch the grid unless the sensor model
    #    clears them, then the grid also spans max_range around the trajectory), then insertion at the ICP poses
    pts_world = [T_laser[0][:2, 2][None]]
    for s, T in zip(scans, T_laser):
        p = scan_to_points(s.ranges, s.angles, max_range, cfg.sensor_model.min_range)
        pts_world.append(p @ T[:2, :2].T + T[:2, 2])
        pts_world.append(T[:2, 2][None])
    if cfg.sensor_model.clear_no_return:  # no-returns clear free space out to max_range: fit all of it
        reach = min(float(max_range), 200.0)
        for T in T_laser:
            pts_world.append(T[:2, 2] + np.array([[-reach, -reach], [reach, reach]]))
    lo, hi = _check_grid_budget(pts_world, cfg, "the ICP trajectory and its hits")
    grid = OccupancyGrid(cfg.resolution, float(hi[0] - lo[0]), float(hi[1] - lo[1]), origin=(float(lo[0]), float(lo[1])),
                         model=cfg.sensor_model)
    t2 = time.perf_counter()
    for s, T in _progress(zip(scans, T_laser), len(scans), "mapping", progress):
        grid.insert_scan(s.ranges, s.angles, T, max_range)
    t3 = time.perf_counter()

    T_laser_base_inv = np.linalg.inv(carmen.T_base_laser())  # laser -> base, the same for every scan
    T_base = np.array([T @ T_laser_base_inv for T in T_laser])
    ts = np.array([s.timestamp for s in scans])
    paths: dict[str, Path] = {}
    if out_dir is not None:  # all four files or none: written into a temporary folder, moved in at the end
        d = Path(out_dir)
        cells = grid.trinary()
        with atomic_directory(d) as tmp:
            write_tum(tmp / "trajectory.tum", ts, T_base)
            written = write_map_server(tmp, cells, cfg.resolution, (lo[0], lo[1], 0.0))
            cfg.dump(tmp / "laser_map_config.yaml")
        paths["trajectory"] = d / "trajectory.tum"
        paths.update({k: d / p.name for k, p in written.items()})
        paths["config"] = d / "laser_map_config.yaml"
    n = len(scans)
    return LaserMapResult(
        timestamps=ts, T_world_laser=T_laser, T_world_base=T_base,
        T_world_laser_odometry=np.array([se2(*s.laser_pose) for s in scans]),
        used_icp=np.array([st.used_icp for st in odometry.steps]), grid=grid, paths=paths,
        ms_per_scan=1000.0 * ((t1 - t0) + (t3 - t2)) / n, ms_odometry=1000.0 * (t1 - t0) / n,
        ms_mapping=1000.0 * (t3 - t2) / n)
