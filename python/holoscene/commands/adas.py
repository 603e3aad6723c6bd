"""``holoscene adas SEQ_DIR|BAG --out OUT``: the ADAS pipeline on a street sequence or a ROS bag (stereo, laser,
fusion, detection, context re-weighting, free-space feedback, tracking); per-frame grids, detections with track
ids, tracks and overlays, and summary.json."""
from __future__ import annotations

from ._options import ConfigOptions
from ._rgbd_bag import STREET_TOPICS, add_topic_flags, topics
from ._rerun import add_rerun_flag, with_rerun


def register(sub) -> None:
    from ..pipelines.adas import AdasConfig

    p = sub.add_parser("adas", help="ADAS pipeline on a street sequence (grids, detections, context, timing)",
                       description="Per frame: SGM -> ground -> stixels -> stereo grid; laser ICP -> laser grid; "
                                   "fused grid (eq. 3.3); pedestrian (HOG) and vehicle (BoW) detection on the "
                                   "stereo hypotheses plus scene regions (the simulated detector on labels/, else "
                                   "the learned region classifier: --region-source); context "
                                   "re-weighting; detections standing in free fused cells are suppressed; pedestrians "
                                   "and vehicles tracked in 3D (track_id per detection). Writes "
                                   "OUT/frames/NNNNNN{.json,_grid.png,_overlay.png}, OUT/tracks/NNNNNN.json, "
                                   "OUT/summary.json (per-stage "
                                   "timing, metrics against the simulator's GT when present) and "
                                   "OUT/adas_config.yaml. A ROS bag gives two image topics, the right "
                                   "CameraInfo, LaserScan, optional Odometry and tf (docs/interop.md).")
    p.add_argument("seq_dir", metavar="SEQ_DIR", help="street sequence directory (`holoscene sim street` layout), or "
                                                      "a ROS bag (.bag, ROS 2 folder, .db3, .mcap)")
    p.add_argument("--out", required=True, help="output directory (created if missing)")
    opts = ConfigOptions(p, AdasConfig, "adas")
    opts.add("--max-frames", "max_frames", "process at most this many frames", default_text="all")
    opts.add("--max-disparity", "sgm.max_disparity", "SGM: one past the largest disparity searched")
    opts.add("--resolution", "resolution", "grid cell size in metres")
    opts.add("--context-model", "context_model", "context model JSON", default_text="the shipped model",
             metavar="MODEL.json")
    opts.add("--vehicle-model", "vehicle_model", "vehicle classifier model", default_text="the shipped model",
             metavar="MODEL.yml")
    opts.add("--no-context", "context", "no context re-weighting (score_context = score_raw)")
    opts.add("--suppression", "suppression", "factor on the score of a detection standing in free space")
    opts.add("--feedback", "feedback", "free-space test: footprint (the box at its stereo depth) or contact (the box "
             "bottom on the ground line)")
    opts.add("--no-track", "track", "do not track the pedestrians and vehicles (no track_id, no OUT/tracks/)")
    opts.add("--track-support", "track_support", "fold the causal track support into the final score")
    opts.add("--seed", "seed", "seed of the context NBP and the simulated region detector")
    opts.add("--region-source", "region_source", "scene regions: simulated detector on labels/, learned classifier, "
             "or auto (labels when the sequence has them)")
    opts.add("--region-model", "region_model", "region classifier (.npz; learned regions)",
             default_text="the shipped model", metavar="MODEL.npz")
    add_rerun_flag(p, "the left image, detections, disparity, fused grid, vehicle pose and tracks")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_topic_flags(p, STREET_TOPICS)
    p.add_argument("--max-dt", type=float, default=0.0, help="bag: left/right stamp tolerance in s (default: 0)")
    p.set_defaults(func=run, options=opts)


def run(args) -> int:
    return with_rerun(args, "adas", lambda view: _run(args, view))


def _run(args, view) -> int:
    from ..pipelines.adas import run_adas

    from ..io.rosbag import is_bag

    cfg = args.options.config(args)
    bag = is_bag(args.seq_dir)
    given = {k: v for k, v in topics(args, STREET_TOPICS).items() if v is not None}
    if not bag and (given or args.max_dt):
        raise ValueError(f"seq_dir: {args.seq_dir!r} is a folder: the bag options "
                         f"({', '.join(sorted(given) or ['max_dt'])}) apply to bags only")
    s = run_adas(args.seq_dir, args.out, cfg, progress=not args.no_progress,
                 topics={**topics(args, STREET_TOPICS), "max_dt": args.max_dt} if bag else None,
                 observer=view)
    print(f"adas: {s['frames']} frames, {s['detections']} detections ({s['suppressed']} suppressed in free space), "
          f"{s['ms_per_frame']:.1f} ms per frame -> {args.out}/summary.json")
    top = sorted(s["timing"].items(), key=lambda kv: -kv[1]["ms_per_frame"])[:4]
    print("  slowest stages: " + ", ".join(f"{k} {v['ms_per_frame']:.1f} ms ({100 * v['share']:.0f} %)" for k, v in top))
    if s.get("tracks") is not None:
        print(f"  {s['tracks']} confirmed tracks, tracker {s['timing']['track']['ms_per_frame']:.2f} ms per frame")
    m = s["metrics"]
    if "grid" in m:
        print(f"  fused grid vs GT: agreement {m['grid']['agreement']}")
    if m.get("detection", {}).get("mean_ap_raw") is not None:
        d = m["detection"]
        print(f"  mean AP raw {d['mean_ap_raw']:.3f} -> context {d['mean_ap_context']:.3f} -> final "
              f"{d['mean_ap_final']:.3f}")
    return 0
