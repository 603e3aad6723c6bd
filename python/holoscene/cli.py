"""The ``holoscene`` command. Each subcommand is one module in ``holoscene.commands`` that defines
``register(subparsers)``; the command module writes its flags into the pipeline's config object
(``commands/_options.py``) and calls the pipeline."""
from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

from . import __version__, commands


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="holoscene", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"holoscene {__version__}")
    parser.add_argument("--threads", type=int, default=0, help="C++ threads (0: all cores, at most 1024)")
    parser.add_argument("--memory-limit", default=None, metavar="BYTES",
                        help="budget of one input-sized allocation, e.g. 16G (default: $HOLOSCENE_MEMORY_LIMIT or 4G)")
    parser.add_argument("--fsync", action="store_true",
                        help="fsync every output file and its directory before it counts as written (power loss)")
    parser.add_argument("--debug", action="store_true", help="show a traceback on errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda i: i.name):
        if info.name.startswith("_"):
            continue
        importlib.import_module(f"{commands.__name__}.{info.name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    from . import set_memory_limit, set_num_threads
    from .io import atomic

    try:
        set_num_threads(args.threads)
        set_memory_limit(args.memory_limit)
    except ValueError as exc:  # a bad global flag: usage error, like argparse's own
        parser.error(str(exc).replace("n must", "--threads must", 1).replace("limit must", "--memory-limit must", 1))
    if args.fsync:
        atomic.set_fsync(True)
    try:
        return int(args.func(args) or 0)
    except (ValueError, OSError) as exc:  # bad input or config: one line, exit 2 (traceback with --debug)
        if args.debug:
            raise
        print(f"holoscene {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
