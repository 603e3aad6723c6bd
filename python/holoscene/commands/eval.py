"""``holoscene eval detect SEQ_DIR --json metrics.json``: pedestrian detection on a simulated street sequence,
stereo hypotheses + HOG against the full-image HOG, AP at IoU 0.5 (VOC all-point) and time per frame."""
from __future__ import annotations

from ._options import ConfigOptions


def register(sub) -> None:
    from ..pipelines.eval_detect import EvalDetectConfig

    p = sub.add_parser("eval", help="evaluate a stage against the simulator's ground truth",
                       description="Evaluate a stage against the simulator's ground truth.")
    what = p.add_subparsers(dest="what", metavar="STAGE", required=True)
    d = what.add_parser("detect", help="pedestrian detection on a street sequence (AP, precision, recall, ms)",
                        description=__doc__.splitlines()[0].replace("``", ""))
    d.add_argument("sequence", metavar="SEQ_DIR", help="street sequence (holoscene sim street)")
    d.add_argument("--json", default=None, metavar="FILE", help="write the metrics JSON here")
    opts = ConfigOptions(d, EvalDetectConfig, "eval detect")
    opts.add("--max-frames", "max_frames", "evaluate at most this many frames", default_text="all")
    opts.add("--iou", "iou", "IoU of a correct detection")
    d.add_argument("--no-progress", action="store_true", help="no progress bar")
    d.set_defaults(func=run_detect, options=opts)
    register_track(what)


def run_detect(args) -> int:
    from ..pipelines.eval_detect import run_eval_detect

    cfg = args.options.config(args)
    m = run_eval_detect(args.sequence, args.json, cfg, progress=not args.no_progress)
    for name, block in (("stereo hypotheses + HOG", m["classes"]), ("full-image HOG", m["sliding_window"])):
        c = block["pedestrian"]
        print(f"{name:<24} pedestrian AP {c['ap']:.3f}  precision {c['precision']:.3f}  recall {c['recall']:.3f}"
              f"  ({c['num_gt']} GT, {c['num_detections']} detections)")
    v = m["classes"]["vehicle"]
    print(f"{'vehicles (stereo + BoW)':<24} vehicle AP {v['ap']:.3f}  precision {v['precision']:.3f}  recall {v['recall']:.3f}"
          f"  ({v['num_gt']} GT, {v['num_detections']} detections)")
    ms = m["ms_per_frame"]
    print(f"ms per frame: hypotheses {ms['hypotheses']:.1f} (shared: SGM {ms['sgm']:.1f}, ground {ms['ground']:.1f}), "
          f"sliding window "
          f"{ms['sliding_window']:.1f}: {m['speedup']:.1f}x; {m['frames']} frames")
    if args.json:
        print(f"wrote {args.json}")
    return 0


# ---- eval track (issue 17) ---------------------------------------------------------------------------------
def register_track(what) -> None:
    """``holoscene eval track SEQ_DIR --json M.json``: the tracker and norfair on the same detections."""
    from ..pipelines.eval_track import EvalTrackConfig

    d = what.add_parser("track", help="multi-object tracking on a street sequence (MOTA, IDF1, HOTA vs norfair)",
                        description="The tracker and the peer norfair fed the same detections, scored against "
                                    "the simulator's GT tracks (CLEAR-MOT, IDF1, HOTA, velocity error).")
    d.add_argument("sequence", metavar="SEQ_DIR", help="street sequence (holoscene sim street)")
    d.add_argument("--json", default=None, metavar="FILE", help="write the metrics JSON here")
    opts = ConfigOptions(d, EvalTrackConfig, "eval track")
    opts.add("--depth", "track.depth", "depth of a box")
    opts.add("--ego", "track.ego", "ego poses")
    opts.add("--max-frames", "track.max_frames", "evaluate at most this many frames", default_text="all")
    opts.add("--iou", "iou", "IoU of a correct track box")
    opts.add("--no-peer", "peer", "do not run norfair")
    d.add_argument("--no-progress", action="store_true", help="no progress bar")
    d.set_defaults(func=run_track, options=opts)


def run_track(args) -> int:
    from ..pipelines.eval_track import run_eval_track

    cfg = args.options.config(args)
    m = run_eval_track(args.sequence, args.json, cfg, progress=not args.no_progress)
    for name in ("holoscene", "norfair", "norfair_detected", "norfair_all"):
        if name in m:
            r = m[name]
            print(f"{name:<17} MOTA {r['mota']:.3f}  MOTP {r['motp']:.3f}  IDF1 {r['idf1']:.3f}  HOTA {r['hota']:.3f}"
                  f"  ID switches {r['id_switches']}")
    v = m["velocity_error"]
    if v["count"]:
        print(f"velocity error (tracks older than {v['min_age']:g} s): mean {v['mean']:.3f} m/s, "
              f"median {v['median']:.3f} m/s ({v['count']} track-frames)")
    for cls, a in m.get("track_support", {}).items():
        print(f"{cls} detection AP {a['ap_raw']:.3f} raw, {a['ap_with_support']:.3f} with track support")
    print("ms per frame: " + ", ".join(f"{k} {x:.3f}" for k, x in m["ms_per_frame"].items()) + f"; {m['frames']} frames")
    if args.json:
        print(f"wrote {args.json}")
    return 0
