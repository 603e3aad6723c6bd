"""``holoscene track SEQ_DIR --out OUT``: multi-object tracking of a street sequence (tracks JSON per frame,
overlay PNGs with ids and velocity arrows, the detections used and ``track_config.yaml``)."""
from __future__ import annotations

from ._options import ConfigOptions


def register(sub) -> None:
    from ..pipelines.track_street import TrackStreetConfig

    p = sub.add_parser("track", help="track cars and pedestrians of a street sequence in 3D (ids, velocities)",
                       description="Detections lifted to the world ground plane and tracked by a Kalman filter "
                                   "per object; writes OUT/tracks/NNNNNN.json, OUT/overlay/NNNNNN.png, "
                                   "OUT/detections/NNNNNN.json and OUT/track_config.yaml (the config used).")
    p.add_argument("sequence", metavar="SEQ_DIR", help="street sequence (holoscene sim street)")
    p.add_argument("--out", required=True, help="output directory (created if missing)")
    opts = ConfigOptions(p, TrackStreetConfig, "track")
    opts.add("--depth", "depth", "depth of a box")
    opts.add("--ego", "ego", "ego poses")
    opts.add("--detections", "detections", "directory of per-frame detection JSONs",
             default_text="SEQ_DIR/detections, else the simulated detector")
    opts.add("--max-frames", "max_frames", "track at most this many frames", default_text="all")
    opts.add("--no-overlays", "overlays", "do not write overlay PNGs")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run, options=opts)


def run(args) -> int:
    from ..pipelines.track_street import run_track_street

    cfg = args.options.config(args)
    res = run_track_street(args.sequence, args.out, cfg, progress=not args.no_progress)
    ids = {t.id for f in res.frames for t in f.tracks}
    n = len(res.frames)
    print(f"track: {n} frames, {len(ids)} confirmed tracks, {res.invalid_depth} detections without depth, "
          f"tracker {sum(res.ms_tracker) / max(n, 1):.3f} ms per frame -> {args.out}")
    return 0
