"""``holoscene convert``: ROS bag -> TUM RGB-D folder; holoscene scene graph JSON <-> Spark-DSG JSON."""
from __future__ import annotations

from ._rgbd_bag import add_topic_flags, topics


def register(sub) -> None:
    p = sub.add_parser("convert", help="convert a ROS bag to a TUM RGB-D folder, or a scene graph to/from Spark-DSG",
                       description="holoscene convert BAG --to tum OUT_DIR (colour + depth + CameraInfo [+ poses] "
                                   "-> TUM RGB-D layout); holoscene convert GRAPH.json --to spark-dsg --out G.json; "
                                   "holoscene convert G.json --from spark-dsg --out GRAPH.json.")
    p.add_argument("input", metavar="INPUT", help="ROS bag (.bag, ROS 2 folder, .db3, .mcap) or scene-graph JSON")
    p.add_argument("output", metavar="OUT", nargs="?", default=None, help="output (or --out)")
    p.add_argument("--to", nargs="+", default=None, metavar="FORMAT [OUT]",
                   help=f"output format ({', '.join(_TO)}; tum: from a bag, spark-dsg: from a holoscene graph), "
                        "optionally followed by the output path")
    p.add_argument("--from", dest="source", choices=("holoscene", "spark-dsg"), default=None,
                   help="input format of a scene graph (default: holoscene; spark-dsg converts back to holoscene)")
    p.add_argument("--out", default=None, help="output path (same as OUT)")
    add_topic_flags(p)
    p.add_argument("--max-dt", type=float, default=0.02, help="bag: depth/pose to colour stamp tolerance in s")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


_TO = ("tum", "spark-dsg", "holoscene")


def _split_to(args) -> None:
    """``--to FORMAT [OUT]`` (so ``convert BAG --to tum OUT_DIR`` reads as written)."""
    if args.to is None:
        return
    if len(args.to) > 2 or args.to[0] not in _TO:
        raise ValueError(f"--to: expected FORMAT [OUT] with FORMAT one of {', '.join(_TO)}, got {' '.join(args.to)}")
    if len(args.to) == 2:
        if args.output is not None:
            raise ValueError(f"OUT: two outputs given ({args.output!r} and {args.to[1]!r})")
        args.output = args.to[1]
    args.to = args.to[0]


def run(args) -> int:
    _split_to(args)
    out = args.out or args.output
    if out is None:
        raise ValueError("OUT: give the output path (positional or --out)")
    if args.output and args.out and args.output != args.out:
        raise ValueError(f"OUT: two outputs given ({args.output!r} and --out {args.out!r})")
    from ..io.rosbag import is_bag

    if is_bag(args.input):
        if args.to not in (None, "tum"):
            raise ValueError(f"--to {args.to}: a bag converts to tum only")
        from ..io.rosbag.rgbd import bag_to_tum

        s = bag_to_tum(args.input, out, progress=not args.no_progress, max_dt=args.max_dt,
                       **topics(args))
        t = s["topics"]
        print(f"wrote {s['out']}: {s['frames']} RGB-D frames from {t.rgb} + {t.depth} ({t.camera_info}); "
              + (f"poses from {t.pose}" if s["groundtruth"] else
                 f"no groundtruth.txt ({s['with_pose']} of {s['frames']} frames have a pose)"))
        return 0
    return _run_graph(args, out)


def _run_graph(args, out: str) -> int:
    from ..scenegraph import spark_dsg as sd

    source = args.source or "holoscene"
    to = args.to or ("holoscene" if source == "spark-dsg" else None)
    if (source, to) == ("holoscene", "spark-dsg"):
        from ..scenegraph.serialization import read_scene_graph

        g = read_scene_graph(args.input)
        counts = sd.write_spark_dsg(g, out)
        print(f"wrote {out}: Spark-DSG graph, {counts['objects']} objects, {counts['rooms']} rooms, "
              f"{counts['edges']} edges")
        return 0
    if (source, to) == ("spark-dsg", "holoscene"):
        from ..scenegraph.serialization import write_scene_graph

        g = sd.read_spark_dsg(args.input)
        write_scene_graph(out, g)
        print(f"wrote {out}: holoscene scene graph, {len(g.objects)} objects, {len(g.rooms)} rooms")
        return 0
    raise ValueError(f"--to {to}: convert a bag --to tum, a holoscene graph --to spark-dsg, or a Spark-DSG file "
                     f"--from spark-dsg (got --from {source} --to {to})")
