"""``holoscene scenegraph SEQ_DIR --out graph.json``: structured 3D scene graph of an RGB-D sequence."""
from __future__ import annotations

import logging
import sys
from pathlib import Path

from ..io.atomic import atomic_files
from ._options import ConfigOptions
from ._rgbd_bag import add_topic_flags, sequence_folder


def register(sub) -> None:
    from ..pipelines.scenegraph_indoor import SceneGraphConfig

    p = sub.add_parser("scenegraph", help="structured 3D scene graph of an RGB-D sequence (TUM layout)",
                       description="3D boxes from depth for every detection, object extraction, relations, MAP "
                                   "parse graph, keyframe group filter and the global scene graph (JSON, "
                                   "holoscene.scene_graph v1); writes GRAPH.json and GRAPH.config.yaml (the "
                                   "config used). Works on a single frame without groundtruth.txt.")
    p.add_argument("sequence", metavar="SEQ_DIR", help="TUM RGB-D directory (rgb.txt, depth.txt, intrinsics.json) "
                                                      "or a ROS bag (converted once to BAG.tum beside it)")
    p.add_argument("--out", required=True, metavar="GRAPH.json", help="output scene graph")
    p.add_argument("--detections", default=None, metavar="DIR", help="per-frame detections <t>.json "
                                                                         "(default: SEQ_DIR/detections)")
    p.add_argument("--priors", default=None, metavar="priors.json", help="S-AOG priors (default: the shipped ones)")
    add_topic_flags(p)
    opts = ConfigOptions(p, SceneGraphConfig, "scenegraph")
    opts.add("--no-map", "use_map", "no MAP parse graph (keep every extracted object and relation)")
    opts.add("--no-kgf", "use_kgf", "no keyframe group filter (one global extraction)")
    opts.add("--depth-unit", "depth_unit", "depth image units")
    opts.add("--poses", "poses", "camera poses: groundtruth.txt when present, required, or RGB-D odometry")
    opts.add("--group-size", "kgf.group_size", "keyframe group size N")
    opts.add("--max-frames", "max_frames", "process at most this many frames", default_text="all")
    opts.add("--min-score", "min_score", "ignore detections below this score")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run, options=opts)


def run(args) -> int:
    from ..pipelines.scenegraph_indoor import run_scenegraph

    logging.basicConfig(level=logging.WARNING, format="warning: %(message)s")
    cfg = args.options.config(args)
    sequence = sequence_folder(args, progress=not args.no_progress)
    res = run_scenegraph(sequence, cfg, detections_dir=args.detections, priors_path=args.priors,
                         progress=not args.no_progress)
    (variant, graph), = res.graphs.items()
    out = Path(args.out)
    with atomic_files(out, out.with_suffix(".config.yaml")) as (graph_tmp, cfg_tmp):  # both or neither
        graph.save(graph_tmp)
        cfg.dump(cfg_tmp)
    skipped = ", ".join(f"{k} {v}" for k, v in sorted(res.skipped.items())) or "none"
    print(f"{res.frames} frames ({res.pose_source} poses), {variant}: {len(graph.rooms)} rooms, "
          f"{len(graph.objects)} objects, {len(graph.relations)} relations -> {out}")
    print(f"{res.ms_per_frame:.1f} ms per frame ({res.ms_per_frame_total:.1f} ms with image reading); "
          f"skipped: {skipped}")
    sys.stdout.flush()
    return 0
