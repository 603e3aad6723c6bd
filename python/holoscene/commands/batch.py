"""``holoscene batch adas|indoor SEQ_DIRS... --out OUT [--scheduler ADDRESS] [--workers N]``: run a pipeline over
many sequences in parallel on Dask (dask.distributed) and collect every sequence's summary into one table.

Exit codes: 0 every sequence ok, 1 some (or all) sequences failed (see OUT/batch.csv), 2 bad arguments."""
from __future__ import annotations

from ._options import ConfigOptions

_OUTPUTS = ("writes OUT/batch.csv, OUT/batch.html, OUT/batch.json and OUT/batch_config.yaml. A failing sequence is "
            "reported with its error; the others finish (exit code 1).")


def _common(p, what: str) -> None:
    p.add_argument("seq_dirs", nargs="+", metavar="SEQ_DIR", help=f"{what} sequence directories")
    p.add_argument("--out", required=True, help="output directory (created if missing)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="address of a running Dask scheduler, e.g. tcp://127.0.0.1:8786 (default: start a "
                        "LocalCluster)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="LocalCluster: number of single-threaded worker processes (default 2)")
    p.add_argument("--serial", action="store_true", help="no Dask: run the sequences one after the other here")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def register(sub) -> None:
    from ..pipelines.adas import AdasConfig
    from ..pipelines.indoor import IndoorConfig

    p = sub.add_parser("batch", help="run a pipeline over many sequences on Dask (CSV + HTML table)",
                       description=__doc__.replace("``", ""))
    kinds = p.add_subparsers(dest="pipeline", metavar="PIPELINE", required=True)
    a = kinds.add_parser("adas", help="the ADAS pipeline (holoscene adas) on street sequences",
                         description="Runs `holoscene adas` on every SEQ_DIR into OUT/<name>/ as one Dask task per "
                                     "sequence; " + _OUTPUTS + " Columns: frames, wall / CPU ms per frame, ms per "
                                     "stage, detections, suppressed, fused-grid agreement, mean AP raw / final.")
    _common(a, "street")
    opts = ConfigOptions(a, AdasConfig, "batch adas")
    opts.add("--max-frames", "max_frames", "process at most this many frames per sequence", default_text="all")
    a.set_defaults(func=run, options=opts)
    i = kinds.add_parser("indoor", help="the indoor pipeline (holoscene indoor) on TUM RGB-D sequences",
                         description="Runs `holoscene indoor` on every SEQ_DIR (TUM RGB-D folders with their "
                                     "detections/) into OUT/<name>/ as one Dask task per sequence; " + _OUTPUTS +
                                     " Columns: frames, wall / CPU ms per frame, ms per frame of the scene-graph and "
                                     "OctoMap stages, objects, rooms, relations, occupied voxels, queries found, and "
                                     "on a simulated sequence (gt_graph.json) object / relation F1 against its GT.")
    _common(i, "TUM RGB-D")
    opts = ConfigOptions(i, IndoorConfig, "batch indoor")
    opts.add("--max-frames", "scenegraph.max_frames", "process at most this many frames per sequence",
             default_text="all")
    opts.add("--tags", "tags", "add AprilTag detections from the real detector")
    opts.add("--poses", "scenegraph.poses", "camera poses: groundtruth.txt when present, required, or RGB-D odometry")
    opts.add("--pixel-step", "pixel_step", "OctoMap: insert every N-th pixel of every N-th row")
    i.set_defaults(func=run, options=opts)


def run(args) -> int:
    from ..pipelines.batch import MAX_WORKERS, run_batch

    if args.workers is not None and args.scheduler is not None:
        raise ValueError("--workers: sets the size of a LocalCluster; with --scheduler the cluster's workers are used")
    if args.workers is not None and not 1 <= args.workers <= MAX_WORKERS:
        raise ValueError(f"--workers must be in [1, {MAX_WORKERS}], got {args.workers}")
    cfg = args.options.config(args)
    res = run_batch(args.pipeline, args.seq_dirs, args.out, cfg, scheduler=args.scheduler, workers=args.workers,
                    serial=args.serial, progress=not args.no_progress)
    ok = len(res.rows) - len(res.failed)
    print(f"batch {args.pipeline}: {ok}/{len(res.rows)} sequences ok in {res.wall_s:.1f} s -> {res.paths['csv']}, "
          f"{res.paths['html']}")
    for r in res.failed:
        print(f"  FAILED {r['sequence']}: {r['error']}")
    return 1 if res.failed else 0
