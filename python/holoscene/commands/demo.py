"""``holoscene demo``: stereo SGM + ground (floor) estimation on the Middlebury Motorcycle pair from scikit-image,
side by side with OpenCV StereoSGBM; writes images, a PFM and a metrics table into ``--out``."""
from __future__ import annotations

import sys


def register(sub) -> None:
    p = sub.add_parser(
        "demo",
        help="stereo demo on the built-in Middlebury Motorcycle pair (no download)",
        description=__doc__.splitlines()[0].replace("``", ""),
    )
    p.add_argument("--out", default="holoscene-demo", metavar="DIR",
                   help="output directory (created if missing; default: %(default)s)")
    p.add_argument("--paths", type=int, choices=(4, 8), default=8, help="SGM aggregation paths (default: 8)")
    p.add_argument("--repeats", type=int, default=3, help="timed runs per method, the median is reported")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..pipelines.stereo_demo import run_stereo_demo

    if args.repeats < 1:
        raise ValueError(f"--repeats must be >= 1, got {args.repeats}")
    try:
        metrics = run_stereo_demo(args.out, paths=args.paths, repeats=args.repeats,
                                  progress=not args.no_progress and sys.stderr.isatty())
    except ImportError as exc:
        print(f"holoscene demo: error: {exc}", file=sys.stderr)
        return 2
    print(metrics["table"], end="")
    print(f"\nwrote {args.out}/: disparity.png disparity_opencv.png error.png v_disparity.png labels.png "
          "disparity.pfm metrics.md metrics.json")
    return 0
