"""``holoscene laser-map``: laser odometry (ICP) + occupancy mapping of a CARMEN log."""
from __future__ import annotations

import sys


def register(sub) -> None:
    p = sub.add_parser("laser-map", help="ICP laser odometry + occupancy grid map from a CARMEN log",
                       description="Registers every FLASER scan by 2D ICP and maps it into an occupancy grid; "
                                   "writes trajectory.tum, map.pgm + map.yaml (ROS map_server) and map.png.")
    p.add_argument("log", help="CARMEN log file (FLASER lines)")
    p.add_argument("--out", required=True, help="output directory (created if missing)")
    p.add_argument("--resolution", type=float, default=0.05, help="grid cell size in metres (default 0.05)")
    p.add_argument("--max-range", type=float, default=None,
                   help="readings >= this are no-returns (default: the log's PARAM, else 80 m)")
    p.add_argument("--method", choices=("point_to_line", "point_to_point"), default="point_to_line",
                   help="ICP error metric (default point_to_line)")
    p.add_argument("--mode", choices=("scan_to_map", "scan_to_scan"), default="scan_to_map",
                   help="match each scan to a local map of recent keyframes or to the last keyframe")
    p.add_argument("--max-correspondence-distance", type=float, default=0.5, help="ICP gate in metres")
    p.add_argument("--trim-fraction", type=float, default=0.9, help="ICP: keep this fraction of the pairs")
    p.add_argument("--no-odometry", action="store_true",
                   help="ignore the odometry increments (constant-velocity initial guess)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..pipelines.laser_map import LaserMapConfig, run_laser_map

    cfg = LaserMapConfig(resolution=args.resolution, max_range=args.max_range, method=args.method, mode=args.mode,
                         max_correspondence_distance=args.max_correspondence_distance,
                         trim_fraction=args.trim_fraction, use_odometry=not args.no_odometry)
    res = run_laser_map(args.log, args.out, cfg, progress=not args.no_progress)
    n = len(res.timestamps)
    h, w = res.grid.shape
    print(f"wrote {', '.join(str(p) for p in res.paths.values())}")
    print(f"{n} scans, ICP used on {int(res.used_icp.sum())}/{n}, grid {w}x{h} cells at {args.resolution} m")
    print(f"{res.ms_per_scan:.2f} ms per scan (odometry {res.ms_odometry:.2f} ms, mapping {res.ms_mapping:.2f} ms)")
    sys.stdout.flush()
    return 0
