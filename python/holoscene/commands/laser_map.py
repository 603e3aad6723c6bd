"""``holoscene laser-map``: laser odometry (ICP) + occupancy mapping of a CARMEN log."""
from __future__ import annotations

import sys

from ._options import ConfigOptions


def register(sub) -> None:
    from ..pipelines.laser_map import LaserMapConfig

    p = sub.add_parser("laser-map", help="ICP laser odometry + occupancy grid map from a CARMEN log",
                       description="Registers every FLASER scan by 2D ICP and maps it into an occupancy grid; "
                                   "writes trajectory.tum, map.pgm + map.yaml (ROS map_server), map.png and "
                                   "laser_map_config.yaml (the config used).")
    p.add_argument("log", help="CARMEN log file (FLASER lines), or a ROS bag (.bag, ROS 2 folder, .db3, .mcap: "
                              "LaserScan + Odometry + tf)")
    p.add_argument("--out", required=True, help="output directory (created if missing)")
    opts = ConfigOptions(p, LaserMapConfig, "laser-map")
    opts.add("--resolution", "resolution", "grid cell size in metres")
    opts.add("--max-range", "max_range", "readings >= this are no-returns", default_text="the log's PARAM, else 80 m")
    opts.add("--method", "odometry.icp.method", "ICP error metric")
    opts.add("--mode", "odometry.mode",
             "match each scan to a local map of recent keyframes or to the last keyframe")
    opts.add("--max-correspondence-distance", "odometry.icp.max_correspondence_distance", "ICP gate in metres")
    opts.add("--trim-fraction", "odometry.icp.trim_fraction", "ICP: keep this fraction of the pairs")
    opts.add("--no-odometry", "use_odometry", "ignore the odometry increments (constant-velocity initial guess)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--scan-topic", default=None, metavar="TOPIC", help="bag: LaserScan topic (default: the only one)")
    p.add_argument("--odom-topic", default=None, metavar="TOPIC",
                   help="bag: Odometry topic for the initial guess (default: the only one, if any)")
    p.set_defaults(func=run, options=opts)


def run(args) -> int:
    from ..pipelines.laser_map import run_laser_map

    cfg = args.options.config(args)
    log = _read_bag(args, cfg) if _is_bag(args.log) else args.log
    res = run_laser_map(log, args.out, cfg, progress=not args.no_progress)
    n = len(res.timestamps)
    h, w = res.grid.shape
    print(f"wrote {', '.join(str(p) for p in res.paths.values())}")
    print(f"{n} scans, ICP used on {int(res.used_icp.sum())}/{n}, grid {w}x{h} cells at {cfg.resolution} m")
    print(f"{res.ms_per_scan:.2f} ms per scan (odometry {res.ms_odometry:.2f} ms, mapping {res.ms_mapping:.2f} ms)")
    sys.stdout.flush()
    return 0


def _is_bag(path: str) -> bool:
    from ..io.rosbag import is_bag

    return is_bag(path)


def _read_bag(args, cfg):
    from ..io.rosbag import read_laser_bag

    log = read_laser_bag(args.log, args.scan_topic, args.odom_topic, progress=not args.no_progress)
    m = log.mounting
    print(f"bag: {len(log.scans)} scans on {log.scan_topic}, "
          + (f"odometry {log.odom_topic}" if log.has_odometry else "no odometry (constant-velocity guess)")
          + f", laser mounting ({m[0]:.3f}, {m[1]:.3f}, {m[2]:.4f} rad) "
          + ("from tf" if log.mounting_from_tf else "(no tf: identity)")
          + (f", {log.invalid_beams} invalid beams dropped" if log.invalid_beams else ""))
    return log
