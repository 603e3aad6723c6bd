"""``holoscene sim``: render simulated sequences with exact ground truth.

* ``holoscene sim street --frames N --seed S --out DIR``: urban street seen by an ego vehicle (stereo
  pair, front laser, wheel odometry; KITTI / CARMEN / TUM layouts, labels, GT occupancy).
* ``holoscene sim indoor --rooms office,conference --frames N --seed S --out DIR``: indoor rooms
  (RGB-D, AprilTags, detections, GT scene graph).
"""
from __future__ import annotations

import argparse


def register(sub) -> None:
    p = sub.add_parser("sim", help="render simulated sequences (street, indoor) with ground truth",
                       description="Render simulated sequences with exact ground truth.")
    worlds = p.add_subparsers(dest="world", metavar="WORLD", required=True)

    s = worlds.add_parser("street", help="urban street: stereo, laser, odometry, labels, GT occupancy")
    s.add_argument("--frames", type=int, default=None, help="number of frames (default: 40)")
    s.add_argument("--seed", type=int, default=None, help="random seed (default 0; same seed, same bytes)")
    s.add_argument("--out", required=True, help="output directory")
    s.add_argument("--width", type=int, default=None, help="image width (default 640)")
    s.add_argument("--height", type=int, default=None, help="image height (default 360)")
    s.add_argument("--fps", type=float, default=None, help="frame rate (default 10)")
    s.add_argument("--speed", type=float, default=None, help="ego speed in m/s (default 8)")
    s.add_argument("--baseline", type=float, default=None, help="stereo baseline in m (default 0.46)")
    s.add_argument("--corner-rig", action="store_true",
                   help="also simulate four corner scanners (laser_corners.carmen.log, ROBOTLASER1)")
    s.add_argument("--no-shadows", action="store_true", help="no cast shadows (faster)")
    s.add_argument("--config", default=None, help="YAML/JSON file with StreetConfig fields (flags override it)")
    s.add_argument("--no-progress", action="store_true", help="no progress bar")
    s.set_defaults(func=run_street)

    i = worlds.add_parser("indoor", help="indoor rooms: RGB-D, AprilTags, detections, GT scene graph")
    i.add_argument("--rooms", default="office,conference", help="comma-separated room types")
    i.add_argument("--frames", type=int, default=60, help="number of frames")
    i.add_argument("--seed", type=int, default=0, help="random seed")
    i.add_argument("--out", required=True, help="output directory")
    i.add_argument("--no-progress", action="store_true", help="no progress bar")
    i.set_defaults(func=run_indoor)


def _load_config(path: str | None):
    from ..sim.street import StreetConfig

    if path is None:
        return StreetConfig()
    import json
    from pathlib import Path

    text = Path(path).read_text()
    if path.endswith((".yaml", ".yml")):
        import yaml

        data = yaml.safe_load(text) or {}
    else:
        data = json.loads(text)
    return StreetConfig.from_dict(data)


def run_street(args: argparse.Namespace) -> int:
    from ..sim.street import generate_street

    cfg = _load_config(args.config)
    if args.seed is not None:
        cfg.seed = args.seed
    if args.frames is not None:
        cfg.frames = args.frames
    if args.width is not None:
        cfg.camera.width = args.width
    if args.height is not None:
        cfg.camera.height = args.height
    if args.fps is not None:
        cfg.fps = args.fps
    if args.speed is not None:
        cfg.ego_speed = args.speed
    if args.baseline is not None:
        cfg.camera.baseline = args.baseline
    if args.corner_rig:
        cfg.laser.corner_rig = True
    if args.no_shadows:
        cfg.shadows = False
    world = generate_street(args.out, cfg, progress=not args.no_progress)
    print(f"sim street: {cfg.frames} frames, {len(world.objects)} objects -> {args.out}")
    return 0


def run_indoor(args: argparse.Namespace) -> int:
    from ..sim.indoor import generate_indoor  # provided by the indoor simulator

    rooms = [r.strip() for r in args.rooms.split(",") if r.strip()]
    if not rooms:
        raise ValueError(f"rooms must name at least one room type, got {args.rooms!r}")
    if args.frames < 1:
        raise ValueError(f"frames must be >= 1, got {args.frames}")
    generate_indoor(args.out, rooms, args.frames, args.seed, progress=not args.no_progress)
    print(f"sim indoor: {args.frames} frames of {', '.join(rooms)} -> {args.out}")
    return 0
