"""``--rerun FILE.rrd``: the live view of a pipeline (:mod:`holoscene.viz.rerun_log`) as a CLI flag."""
from __future__ import annotations

import sys


def add_rerun_flag(parser, what: str) -> None:
    parser.add_argument("--rerun", default=None, metavar="FILE.rrd",
                        help=f"also log {what} over time (timelines 'frame' and 'time') to a Rerun recording "
                             "FILE.rrd (no viewer is started; open it with `rerun FILE.rrd`); needs "
                             "pip install 'holoscene[rerun]'")


def with_rerun(args, pipeline: str, body) -> int:
    """``body(observer)`` with a :class:`~holoscene.viz.rerun_log.RerunLog` on ``args.rerun`` (None without the
    flag); the recording is closed (flushed) however ``body`` ends. Without rerun-sdk: the install hint, exit 2."""
    if args.rerun is None:
        return body(None)
    from ..viz.rerun_log import RerunLog

    try:
        view = RerunLog(args.rerun, f"holoscene {pipeline}", layout=pipeline)
    except ImportError as exc:
        print(f"holoscene {args.command}: error: {exc}", file=sys.stderr)
        return 2
    with view:
        return body(view)
