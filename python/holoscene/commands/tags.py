"""``holoscene tags SEQ_DIR``: AprilTag detection (libapriltag) on every frame of a TUM RGB-D sequence, evaluated
against the simulator's ground truth when the sequence has it; writes ``tags/<t>.json`` and ``tags/summary.json``."""
from __future__ import annotations

from ._options import ConfigOptions
from ._rgbd_bag import add_topic_flags, sequence_folder


def register(sub) -> None:
    from ..detect.apriltag import AprilTagDetectorConfig

    p = sub.add_parser("tags", help="AprilTag detection on a TUM RGB-D sequence (+ evaluation against GT)",
                       description=__doc__.splitlines()[0].replace("``", ""))
    p.add_argument("sequence", metavar="SEQ_DIR", help="TUM RGB-D directory (rgb.txt, rgb/, ...), or an RGB-D ROS "
                                                     "bag (converted once to BAG.tum beside it)")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="output directory (default: SEQ_DIR); the detector config used goes to DIR/tags/")
    opts = ConfigOptions(p, AprilTagDetectorConfig, "tags")
    opts.add("--family", "family", "tag family")
    opts.add("--max-hamming", "max_hamming", "bit errors the decoder may correct (0..2)")
    opts.add("--decimate", "quad_decimate", "quad detection on an image decimated by this factor")
    add_topic_flags(p)
    p.set_defaults(func=run, options=opts)


def run(args) -> int:
    from ..detect.apriltag import AprilTagDetector
    from ..pipelines.indoor_tags import run_indoor_tags

    cfg = args.options.config(args)
    detector = AprilTagDetector(config=cfg)
    sequence = sequence_folder(args)
    res = run_indoor_tags(sequence, args.out, detector=detector, write_config=cfg.dump)
    print(f"{len(res.timestamps)} frames, {res.n_detections} detections ({res.family}) -> {res.out_dir / 'tags'}")
    if res.evaluation is not None:
        e = res.evaluation
        recall = "n/a" if e["recall"] is None else f"{e['recall']:.3f}"  # None: no tag was in view
        print(f"recall {recall} ({e['found']}/{e['visible']} visible tags), {e['wrong_ids']} wrong ids")
    return 0
