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
    register_scenegraph(what)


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


def register_scenegraph(what) -> None:
    """``holoscene eval scenegraph SEQ_DIR --json metrics.json``: Table II ablation (base / base_map / full)."""
    from ..pipelines.scenegraph_indoor import SceneGraphConfig

    s = what.add_parser("scenegraph", help="scene graph ablation (base / base_map / full) on an indoor sequence",
                        description="Builds the base, base+MAP and full (MAP + keyframe group filter) scene graphs "
                                    "of a simulated indoor sequence and scores objects and relations against its "
                                    "gt_graph.json (precision, recall, F1), with ms per frame.")
    s.add_argument("sequence", metavar="SEQ_DIR", help="indoor sequence (holoscene sim indoor)")
    s.add_argument("--json", default=None, metavar="FILE", help="write the metrics JSON here")
    s.add_argument("--priors", default=None, metavar="priors.json", help="S-AOG priors (default: the shipped ones)")
    s.add_argument("--no-gt-poses", action="store_true",
                   help="withhold groundtruth.txt: poses from RGB-D odometry, ATE reported")
    opts = ConfigOptions(s, SceneGraphConfig, "eval scenegraph")
    opts.add("--max-frames", "max_frames", "evaluate at most this many frames", default_text="all")
    opts.add("--group-size", "kgf.group_size", "keyframe group size N")
    s.add_argument("--no-progress", action="store_true", help="no progress bar")
    s.set_defaults(func=run_scenegraph_eval, options=opts)


def run_scenegraph_eval(args) -> int:
    import logging

    from ..pipelines.eval_scenegraph import run_eval_scenegraph

    logging.basicConfig(level=logging.ERROR)
    cfg = args.options.config(args)
    m = run_eval_scenegraph(args.sequence, args.json, cfg, priors_path=args.priors, gt_poses=not args.no_gt_poses,
                            progress=not args.no_progress)
    for v in ("base", "base_map", "full"):
        o, r = m[v]["object"], m[v]["relation"]
        print(f"{v:<9} object P {o['precision']:.3f} R {o['recall']:.3f} F1 {o['f1']:.3f}   "
              f"relation P {r['precision']:.3f} R {r['recall']:.3f} F1 {r['f1']:.3f}")
    if "observed" in m:
        ob = m["observed"]
        print(f"against the {ob['gt_objects']} of {ob['gt_objects_all']} GT objects the detector ever found:")
        for v in ("base", "base_map", "full"):
            o, r = ob[v]["object"], ob[v]["relation"]
            print(f"{v:<9} object P {o['precision']:.3f} R {o['recall']:.3f} F1 {o['f1']:.3f}   "
                  f"relation P {r['precision']:.3f} R {r['recall']:.3f} F1 {r['f1']:.3f}")
    line = f"{m['frames']} frames, {m['ms_per_frame']:.1f} ms per frame (excluding the detector)"
    if "odometry_ate_rmse_m" in m:
        line += f", odometry ATE RMSE {m['odometry_ate_rmse_m']:.3f} m"
    print(line)
    if args.json:
        print(f"wrote {args.json}")
    return 0
