"""``holoscene sim``: render simulated sequences with exact ground truth.

* ``holoscene sim street --frames N --seed S --out DIR``: urban street seen by an ego vehicle (stereo
  pair, front laser, wheel odometry; KITTI / CARMEN / TUM layouts, labels, GT occupancy).
* ``holoscene sim indoor --rooms office,conference --frames N --seed S --out DIR``: indoor rooms
  (RGB-D, AprilTags, detections, GT scene graph).
"""
from __future__ import annotations

import argparse

from ._options import ConfigOptions, comma_list


def register(sub) -> None:
    from ..sim.indoor.config import IndoorConfig
    from ..sim.street.config import StreetConfig

    p = sub.add_parser("sim", help="render simulated sequences (street, indoor) with ground truth",
                       description="Render simulated sequences with exact ground truth.")
    worlds = p.add_subparsers(dest="world", metavar="WORLD", required=True)

    s = worlds.add_parser("street", help="urban street: stereo, laser, odometry, labels, GT occupancy",
                          description="Urban street seen by an ego vehicle; the config used is written to "
                                      "DIR/sim_config.json.")
    s.add_argument("--out", required=True, help="output directory")
    opts = ConfigOptions(s, StreetConfig, "sim street")
    opts.add("--frames", "frames", "number of frames")
    opts.add("--seed", "seed", "random seed (same seed, same bytes)")
    opts.add("--width", "camera.width", "image width")
    opts.add("--height", "camera.height", "image height")
    opts.add("--fps", "fps", "frame rate")
    opts.add("--speed", "ego_speed", "ego speed in m/s")
    opts.add("--baseline", "camera.baseline", "stereo baseline in m")
    opts.add("--corner-rig", "laser.corner_rig",
             "also simulate four corner scanners (laser_corners.carmen.log, ROBOTLASER1)")
    opts.add("--no-shadows", "shadows", "no cast shadows (faster)")
    s.add_argument("--no-progress", action="store_true", help="no progress bar")
    s.set_defaults(func=run_street, options=opts)

    i = worlds.add_parser("indoor", help="indoor rooms: RGB-D, AprilTags, detections, GT scene graph",
                          description="Indoor rooms in the TUM RGB-D layout; the config used is written to "
                                      "DIR/config.json.")
    i.add_argument("--out", required=True, help="output directory")
    opts = ConfigOptions(i, IndoorConfig, "sim indoor")
    opts.add("--rooms", "rooms", "comma-separated room types", parse=comma_list, default_text="office,conference_room")
    opts.add("--frames", "frames", "number of frames")
    opts.add("--seed", "seed", "random seed")
    opts.add("--trajectory", "trajectory", "camera path: furniture (3 views a room), explore (a scanning walk "
             "facing every piece of furniture and door) or scan (an inward-looking walk round each room's middle, "
             "facing every wall)")
    opts.add("--max-step", "max_step", "explore at a hand-held pace: metres at most between frames (e.g. 0.05)")
    opts.add("--max-turn", "max_turn_deg", "with --max-step: degrees of turn at most between frames")
    i.add_argument("--no-progress", action="store_true", help="no progress bar")
    i.set_defaults(func=run_indoor, options=opts)


def run_street(args: argparse.Namespace) -> int:
    from ..sim.street import generate_street

    cfg = args.options.config(args)
    world = generate_street(args.out, cfg, progress=not args.no_progress)
    print(f"sim street: {cfg.frames} frames, {len(world.objects)} objects -> {args.out}")
    return 0


def run_indoor(args: argparse.Namespace) -> int:
    from ..sim.indoor import generate_indoor_sequence

    cfg = args.options.config(args)
    generate_indoor_sequence(args.out, cfg, progress=not args.no_progress)
    print(f"sim indoor: {cfg.frames} frames of {', '.join(cfg.rooms)} -> {args.out}")
    return 0
