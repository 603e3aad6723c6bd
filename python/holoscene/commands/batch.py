"""``holoscene batch adas SEQ_DIRS... --out OUT [--scheduler ADDRESS] [--workers N]``: run a pipeline over many
sequences in parallel on Dask (dask.distributed) and collect every sequence's summary into one table.

Exit codes: 0 every sequence ok, 1 some (or all) sequences failed (see OUT/batch.csv), 2 bad arguments."""
from __future__ import annotations

from ._options import ConfigOptions


def register(sub) -> None:
    from ..pipelines.adas import AdasConfig

    p = sub.add_parser("batch", help="run a pipeline over many sequences on Dask (CSV + HTML table)",
                       description=__doc__.replace("``", ""))
    kinds = p.add_subparsers(dest="pipeline", metavar="PIPELINE", required=True)
    a = kinds.add_parser("adas", help="the ADAS pipeline (holoscene adas) on street sequences",
                         description="Runs `holoscene adas` on every SEQ_DIR into OUT/<name>/ as one Dask task per "
                                     "sequence; writes OUT/batch.csv, OUT/batch.html, OUT/batch.json and "
                                     "OUT/batch_config.yaml. A failing sequence is reported with its error; the "
                                     "others finish (exit code 1).")
    a.add_argument("seq_dirs", nargs="+", metavar="SEQ_DIR", help="street sequence directories")
    a.add_argument("--out", required=True, help="output directory (created if missing)")
    a.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="address of a running Dask scheduler, e.g. tcp://127.0.0.1:8786 (default: start a "
                        "LocalCluster)")
    a.add_argument("--workers", type=int, default=None, metavar="N",
                   help="LocalCluster: number of single-threaded worker processes (default 2)")
    a.add_argument("--serial", action="store_true", help="no Dask: run the sequences one after the other here")
    opts = ConfigOptions(a, AdasConfig, "batch adas")
    opts.add("--max-frames", "max_frames", "process at most this many frames per sequence", default_text="all")
    a.add_argument("--no-progress", action="store_true", help="no progress bar")
    a.set_defaults(func=run_adas_batch, options=opts)
    i = kinds.add_parser("indoor", help="the indoor pipeline (not yet available)")
    i.add_argument("rest", nargs="*", help="(not yet)")
    i.set_defaults(func=run_indoor_batch)


def run_adas_batch(args) -> int:
    from ..pipelines.batch import run_batch_adas

    if args.workers is not None and args.scheduler is not None:
        raise ValueError("--workers: sets the size of a LocalCluster; with --scheduler the cluster's workers are used")
    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers must be >= 1, got {args.workers}")
    cfg = args.options.config(args)
    res = run_batch_adas(args.seq_dirs, args.out, cfg, scheduler=args.scheduler, workers=args.workers,
                         serial=args.serial, progress=not args.no_progress)
    ok = len(res.rows) - len(res.failed)
    print(f"batch adas: {ok}/{len(res.rows)} sequences ok in {res.wall_s:.1f} s -> {res.paths['csv']}, "
          f"{res.paths['html']}")
    for r in res.failed:
        print(f"  FAILED {r['sequence']}: {r['error']}")
    return 1 if res.failed else 0


def run_indoor_batch(args) -> int:
    raise ValueError("pipeline: 'batch indoor' is not available yet (the indoor pipeline has not landed); "
                     "use 'batch adas'")
