"""``holoscene indoor SEQ_DIR --out OUT``: RGB-D sequence -> scene graph, OctoMap, room summaries, query answers."""
from __future__ import annotations

import logging
import sys

from ._options import ConfigOptions
from ._rerun import add_rerun_flag, with_rerun
from ._rgbd_bag import add_topic_flags, sequence_folder


def register(sub) -> None:
    from ..pipelines.indoor import IndoorConfig

    p = sub.add_parser("indoor", help="indoor pipeline: scene graph + OctoMap + rooms + queries of an RGB-D sequence",
                       description="Runs the full scene-graph chain on a TUM RGB-D sequence (or a ROS bag) with its "
                                   "detections (SEQ_DIR/detections by default; --model runs an ONNX YOLO detector on "
                                   "every colour frame instead; --tags adds AprilTags from the real detector; "
                                   "--context re-weights the detections by the context NBP), builds an OctoMap from "
                                   "the depth frames and answers queries. Writes "
                                   "OUT/graph.json, scene.bt, rooms.json, queries.json, summary.json (per-stage "
                                   "timing) and indoor_config.yaml, all or nothing.")
    p.add_argument("sequence", metavar="SEQ_DIR", help="TUM RGB-D directory (rgb.txt, depth.txt, intrinsics.json) "
                                                      "or a ROS bag (converted once to BAG.tum beside it)")
    p.add_argument("--out", required=True, metavar="OUT", help="output directory (created if missing)")
    p.add_argument("--query", action="append", default=None, metavar="TEXT",
                   help="a query to answer (repeatable; default: a few example queries built from the graph)")
    p.add_argument("--detections", default=None, metavar="DIR", help="per-frame detections <t>.json "
                                                                         "(default: SEQ_DIR/detections)")
    p.add_argument("--priors", default=None, metavar="priors.json", help="S-AOG priors (default: the shipped ones)")
    add_topic_flags(p)
    opts = ConfigOptions(p, IndoorConfig, "indoor")
    opts.add("--max-frames", "scenegraph.max_frames", "process at most this many frames", default_text="all")
    opts.add("--tags", "tags", "add AprilTag detections from the real detector")
    opts.add("--model", "detector.model", "ONNX detector (YOLOv5/YOLOv8 layout) run on every colour frame instead of "
             "SEQ_DIR/detections", metavar="M.onnx", default_text="none: the sequence's detections")
    opts.add("--class-names", "detector.class_names", "the model's class names, one per line; mapped to the "
             "scene-graph vocabulary (couch -> sofa, ...; detector.class_map in --config overrides)",
             metavar="names.txt", default_text="the model's 'names' metadata")
    opts.add("--score-threshold", "detector.onnx.conf", "--model: detections below this score are dropped")
    opts.add("--input-size", "detector.onnx.input_size", "--model: network input side (square, letterboxed)")
    opts.add("--context", "context", "re-weight the detections by the context NBP (tree model learned from indoor "
             "labelled frames)")
    opts.add("--context-raise", "context_raise", "with --context: let the context raise scores too (default: it "
             "only lowers them, MAP's priors already count co-occurrence)")
    opts.add("--context-model", "context_model", "context model of holoscene learn-context (with --context)",
             metavar="MODEL.json",
             default_text="the shipped indoor_context.json")
    opts.add("--poses", "scenegraph.poses", "camera poses: groundtruth.txt when present, required, or RGB-D odometry")
    opts.add("--resolution", "octomap_resolution", "OctoMap voxel size in metres")
    opts.add("--pixel-step", "pixel_step", "OctoMap: insert every N-th pixel of every N-th row")
    add_rerun_flag(p, "the camera pose, RGB, depth and detections, then the scene graph's 3D boxes, rooms, "
                      "relations and the OctoMap")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run, options=opts)


def run(args) -> int:
    return with_rerun(args, "indoor", lambda view: _run(args, view))


def _run(args, view) -> int:
    from ..pipelines.indoor import run_indoor

    logging.basicConfig(level=logging.WARNING, format="warning: %(message)s")
    cfg = args.options.config(args)
    sequence = sequence_folder(args, progress=not args.no_progress)
    res = run_indoor(sequence, args.out, cfg, queries=args.query, detections_dir=args.detections,
                     priors_path=args.priors, progress=not args.no_progress, observer=view)
    s = res.summary
    print(f"{s['frames']} frames ({s['pose_source']} poses): {len(res.graph.rooms)} rooms, "
          f"{len(res.graph.objects)} objects, {len(res.graph.relations)} relations, "
          f"{s['octomap']['occupied_voxels']} occupied voxels -> {args.out}")
    print("timing: " + ", ".join(f"{k} {v:.2f} s" for k, v in s["timing_s"].items()))
    for a in res.queries:
        print(f"  {a['query']!r}: {a.get('message') or a.get('error')}")
    sys.stdout.flush()
    return 0
