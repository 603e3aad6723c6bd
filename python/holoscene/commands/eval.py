"""``holoscene eval detect SEQ_DIR --json metrics.json``: pedestrian detection on a simulated street sequence,
stereo hypotheses + HOG against the full-image HOG, AP at IoU 0.5 (VOC all-point) and time per frame.
``holoscene eval context --train TRAIN_DIR --test TEST_DIR --json metrics.json``: the context model."""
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
    opts.add("--regions", "regions", "also score the scene-region detector (road / sidewalk / sky region AP)")
    d.add_argument("--no-progress", action="store_true", help="no progress bar")
    d.set_defaults(func=run_detect, options=opts)
    _register_trajectory(what)
    _register_context(what)
    register_track(what)
    register_scenegraph(what)


def _register_context(what) -> None:
    from ..pipelines.eval_context import EvalContextConfig

    c = what.add_parser("context", help="context model: AP of raw vs rescored detections, trees, ms per frame",
                        description="Train the context model on one street sequence, rescore the detections of "
                                    "another (the simulated detector's, or with --detector real the ADAS "
                                    "pipeline's HOG / bag-of-words / region detectors), compare AP (IoU 0.5) "
                                    "per class.")
    c.add_argument("--train", required=True, metavar="TRAIN_DIR", help="training street sequence")
    c.add_argument("--test", required=True, metavar="TEST_DIR", help="test street sequence")
    c.add_argument("--json", default=None, metavar="FILE", help="write the metrics JSON here")
    opts = ConfigOptions(c, EvalContextConfig, "eval context")
    opts.add("--max-frames", "max_frames", "evaluate at most this many test frames", default_text="all")
    opts.add("--particles", "context.particles", "L: particles per belief")
    opts.add("--detector-seed", "detector.seed", "seed of the simulated detector")
    opts.add("--detector", "source", "test detector: simulated (the simulator's error model) or real (the ADAS "
             "pipeline's detectors, run on the test and training sequences)")
    opts.add("--region-source", "real.region_source", "--detector real: learned region classifier or the "
             "simulated detector on labels/ for the scene regions")
    opts.add("--real-cache", "real.cache", "--detector real: keep / reuse the pipeline's output in DIR/<sequence>",
             metavar="DIR", default_text="a temporary folder")
    opts.add("--no-calibrate", "calibrate", "no per-class score models fitted on the training sequence")
    opts.add("--no-refine-boxes", "context.refine_boxes", "do not move the boxes by the per-class corrections "
             "learned from the training sequence's detections (holoscene.context.boxes; classes the cross-fitted "
             "guard rejects are never moved)")
    opts.add("--no-split-boxes", "context.split_boxes", "do not add the split hypotheses of boxes that cover "
             "several objects, learned from the training sequence's detections (holoscene.context.splits; classes "
             "the cross-fitted guard rejects never get any)")
    opts.add("--no-propose", "context.propose", "add no context proposals for objects the detector missed "
             "(learned on the training sequence's detections: holoscene.context.proposals, source 'context'; "
             "classes the cross-fitted guard rejects never get any)")
    opts.add("--detections", "detections", "per-frame detection JSON files to rescore instead (DIR/NNNNNN.json)",
             metavar="DIR", default_text="the simulated detector")
    opts.add("--train-detections", "train_detections", "the training sequence's detection files for the "
             "calibration (with --detections)", metavar="DIR", default_text="none: no calibration with --detections")
    opts.add("--track-depth", "track.depth", "depth of a box for the temporal-context (track support) rows")
    opts.add("--track-offline", "track.offline", "track support from each track's whole sequence (default: causal)")
    opts.add("--no-track", "track.enabled", "leave out the temporal-context rows")
    c.add_argument("--no-progress", action="store_true", help="no progress bar")
    c.set_defaults(func=run_context, options=opts)


def run_context(args) -> int:
    from pathlib import Path

    from ..pipelines.eval_context import run_eval_context

    cfg = args.options.config(args)
    m = run_eval_context(args.train, args.test, args.json, cfg, progress=not args.no_progress)
    print(f"{'class':<12}{'AP raw':>8}{'alg41':>8}{'chow-liu':>10}")
    for k in m["ap_raw"]:
        print(f"{k:<12}{m['ap_raw'][k]:>8.3f}{m['ap_context'][k]:>8.3f}{m['tree']['chow_liu']['ap_context'][k]:>10.3f}")
    cl = m["tree"]["chow_liu"]["mean_ap_gain"]
    print(f"mean AP gain: alg41 {m['mean_ap_gain']:+.2f} points, chow-liu {cl:+.2f}; "
          f"{m['ms_per_frame']:.2f} ms per frame ({m['detections_per_frame']} detections); "
          f"sampled vs exact score correlation {m['nbp_vs_exact']:.4f}; {m['frames']} frames")
    tc = m["temporal_context"]
    if tc:
        print(f"temporal context ({'offline' if tc['offline'] else 'causal'} track support, "
              f"{tc['tracked_detections']} detections tracked):")
        print(f"{'class':<12}" + "".join(f"{k:>15}" for k in tc["ap"]))
        for c in m["ap_raw"]:
            print(f"{c:<12}" + "".join(f"{tc['ap'][k][c]:>15.3f}" for k in tc["ap"]))
        print("mean AP gain: " + ", ".join(f"{k} {v:+.2f}" for k, v in tc["mean_ap_gain"].items()) + " points")
    if m["uncalibrated"]:
        print(f"without the score calibration: alg41 {m['uncalibrated']['mean_ap_gain']:+.2f} points")
    print(f"ceiling (every detection matching no GT box dropped): {m['ceiling_mean_ap_gain']:+.2f} points")
    if m.get("refinement") is not None:
        r = m["refinement"]
        print(f"box refinement of {', '.join(r['classes']) or 'no class'}: without it {r['mean_ap_gain_without']:+.2f}"
              f" points; raw scores on the refined boxes {r['mean_ap_gain_raw_refined']:+.2f}; detections turned "
              f"correct {sum(r['fp_to_tp'].values())}, wrong {sum(r['tp_to_fp'].values())}")
    for key, name in (("splits", "split hypotheses"), ("proposals", "context proposals")):
        if m.get(key) is not None:
            sp = m[key]
            n, ok = sum(sp["count"].values()), sum(sp["correct"].values())
            print(f"{name} of {', '.join(sp['classes']) or 'no class'}: without them {sp['mean_ap_gain_without']:+.2f}"
                  f" points; added {n} ({sp['per_frame']:.1f} per frame), correct {ok}"
                  f"{f' ({100 * ok / n:.0f} %)' if n else ''}")
    b = m["oracle_mean_ap_gain"]
    if b:
        print(f"oracle bounds: {b['without_context_false_positives']:+.2f} points without the context-inconsistent "
              f"false positives, {b['without_any_false_positive_or_duplicate']:+.2f} without any false positive or "
              "duplicate")
    if args.json:
        cfg.dump(Path(args.json).with_name(Path(args.json).stem + ".config.yaml"))
        print(f"wrote {args.json}")
    return 0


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
    for cls, c in m.get("regions", {}).items():
        print(f"{'regions':<24} {cls} AP {c['ap']:.3f}  precision {c['precision']:.3f}  recall {c['recall']:.3f}"
              f"  ({c['num_gt']} GT, {c['num_detections']} detections; {ms['regions']:.1f} ms per frame)")
    if args.json:
        print(f"wrote {args.json}")
    return 0


def _register_trajectory(what) -> None:
    from ..evaluation.trajectory import TrajectoryEvalConfig

    t = what.add_parser("trajectory", help="ATE and RPE of a trajectory against a reference (agrees with evo)",
                        description="ATE (RMSE, mean, median, max) and RPE of EST against REF (TUM, KITTI or "
                                    "holoscene trajectory.tum files): poses associated by stamp within --max-dt, "
                                    "EST aligned onto REF by Umeyama; the numbers equal evo_ape / evo_rpe.")
    t.add_argument("reference", metavar="REF", help="reference trajectory (TUM, KITTI, or a ROS bag)")
    t.add_argument("estimate", metavar="EST", help="estimated trajectory (TUM, KITTI, or a ROS bag)")
    t.add_argument("--ref-topic", default=None, metavar="TOPIC",
                   help="REF is a bag: its pose topic (PoseStamped, Odometry, ...; default: the only one)")
    t.add_argument("--est-topic", default=None, metavar="TOPIC", help="EST is a bag: its pose topic")
    t.add_argument("--json", default=None, metavar="M.json", help="write the metrics JSON (with the config) here")
    opts = ConfigOptions(t, TrajectoryEvalConfig, "eval trajectory")
    opts.add("--align", "align", "se3 (evo -a), sim3 (evo -a -s), se2 (xy plane, yaw only), none")
    opts.add("--max-dt", "max_dt", "stamp association tolerance in s")
    opts.add("--delta", "delta", "RPE pose pairs (i, i + delta) in frames")
    t.set_defaults(func=run_trajectory, options=opts)


def run_trajectory(args) -> int:
    import json

    from ..evaluation.trajectory import evaluate_trajectory, read_trajectory
    from ..io.atomic import atomic_write_bytes

    cfg = args.options.config(args)
    ref = read_trajectory(args.reference, args.ref_topic, "--ref-topic")
    est = read_trajectory(args.estimate, args.est_topic, "--est-topic")
    m = evaluate_trajectory(ref, est, cfg.align, cfg.max_dt, cfg.delta)
    a = m.ate
    print(f"{m.num_associated} associated poses ({m.num_ref} reference, {m.num_est} estimate), align {m.align}"
          + (f", scale {m.scale:.6f}" if m.align == "sim3" else ""))
    print(f"ATE [m]  rmse {a['rmse']:.6f}  mean {a['mean']:.6f}  median {a['median']:.6f}  max {a['max']:.6f}")
    if m.rpe_translation:
        r, q = m.rpe_translation, m.rpe_rotation_deg
        print(f"RPE [m]  rmse {r['rmse']:.6f}  mean {r['mean']:.6f}  median {r['median']:.6f}  max {r['max']:.6f}"
              f"  (delta {m.delta} frames)")
        print(f"RPE [deg] rmse {q['rmse']:.6f}  mean {q['mean']:.6f}  median {q['median']:.6f}  max {q['max']:.6f}")
    if args.json:
        atomic_write_bytes(args.json, (json.dumps(m.to_dict(), indent=2) + "\n").encode("utf-8"))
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
        split = [f"{k} {v[k]['mean']:.3f} ({v[k]['count']})" for k in ("moving", "static") if v[k]["count"]]
        print("  by GT object, mean m/s (track-frames): " + ", ".join(split))
    for cls, a in m.get("track_support", {}).items():
        print(f"{cls} detection AP {a['ap_raw']:.3f} raw, {a['ap_with_support']:.3f} with track support")
    print("ms per frame: " + ", ".join(f"{k} {x:.3f}" for k, x in m["ms_per_frame"].items()) + f"; {m['frames']} frames")
    if args.json:
        print(f"wrote {args.json}")
    return 0


def register_scenegraph(what) -> None:
    """``holoscene eval scenegraph SEQ_DIR --json metrics.json``: Table II ablation (base / base_map / full) and the
    same with the context NBP (map_context / full_context)."""
    from ..pipelines.scenegraph_indoor import SceneGraphConfig

    s = what.add_parser("scenegraph", help="scene graph ablation (base / base_map / full, with and without the "
                                           "context NBP) on an indoor sequence",
                        description="Builds the base, base+MAP and full (MAP + keyframe group filter) scene graphs "
                                    "of a simulated indoor sequence and scores objects and relations against its "
                                    "gt_graph.json (precision, recall, F1), with ms per frame. A second pass builds "
                                    "map_context and full_context: base_map and full on the detections re-weighted "
                                    "by the context NBP (the shipped indoor model or --context-model), so the "
                                    "rows show what the context model adds to MAP alone.")
    s.add_argument("sequence", metavar="SEQ_DIR", help="indoor sequence (holoscene sim indoor)")
    s.add_argument("--json", default=None, metavar="FILE", help="write the metrics JSON here")
    s.add_argument("--priors", default=None, metavar="priors.json", help="S-AOG priors (default: the shipped ones)")
    s.add_argument("--no-gt-poses", action="store_true",
                   help="withhold groundtruth.txt: poses from RGB-D odometry, ATE reported")
    s.add_argument("--no-context", action="store_true", help="skip the map_context / full_context pass")
    s.add_argument("--context-model", default=None, metavar="MODEL.json",
                   help="context model of holoscene learn-context (default: the shipped indoor model)")
    s.add_argument("--context-raise", action="store_true",
                   help="let the context raise scores too (default: it only lowers them; docs/indoor.md)")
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
                            progress=not args.no_progress, context=not args.no_context,
                            context_model=args.context_model, context_raise=args.context_raise)
    rows = [v for v in ("base", "base_map", "full", "map_context", "full_context") if v in m]
    for v in rows:
        o, r = m[v]["object"], m[v]["relation"]
        print(f"{v:<12} object P {o['precision']:.3f} R {o['recall']:.3f} F1 {o['f1']:.3f}   "
              f"relation P {r['precision']:.3f} R {r['recall']:.3f} F1 {r['f1']:.3f}")
    for key, what in (("visible", "in view in at least one frame"), ("observed", "the detector ever found")):
        if key not in m:
            continue
        ob = m[key]
        print(f"against the {ob['gt_objects']} of {ob['gt_objects_all']} GT objects {what}:")
        for v in rows:
            o, r = ob[v]["object"], ob[v]["relation"]
            print(f"{v:<12} object P {o['precision']:.3f} R {o['recall']:.3f} F1 {o['f1']:.3f}   "
                  f"relation P {r['precision']:.3f} R {r['recall']:.3f} F1 {r['f1']:.3f}")
    if "rooms" in m:
        print(f"rooms: {m['rooms']['gt']} in the GT, " + ", ".join(f"{v} {m['rooms'][v]}" for v in rows))
        if "membership" in m["rooms"]:
            print("objects in their GT room: " + ", ".join(
                f"{v} {m['rooms']['membership'][v]:.3f} ({m['rooms']['wrong_room'][v]} wrong)" for v in rows))
    line = f"{m['frames']} frames, {m['ms_per_frame']:.1f} ms per frame (excluding the detector)"
    if "odometry_ate_rmse_m" in m:
        line += f", odometry ATE RMSE {m['odometry_ate_rmse_m']:.3f} m"
    print(line)
    if args.json:
        print(f"wrote {args.json}")
    return 0
