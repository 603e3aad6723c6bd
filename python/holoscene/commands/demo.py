"""``holoscene demo``: stereo SGM + ground (floor) estimation on the Middlebury Motorcycle pair from scikit-image,
side by side with OpenCV StereoSGBM; writes images, a PFM and a metrics table into ``--out``."""
from __future__ import annotations

import sys

from ._options import ConfigOptions


def register(sub) -> None:
    from ..pipelines.stereo_demo import StereoDemoConfig

    p = sub.add_parser(
        "demo",
        help="stereo demo on the built-in Middlebury Motorcycle pair (no download)",
        description=__doc__.splitlines()[0].replace("``", ""),
    )
    p.add_argument("--out", default="holoscene-demo", metavar="DIR",
                   help="output directory (created if missing; default: %(default)s)")
    opts = ConfigOptions(p, StereoDemoConfig, "demo")
    opts.add("--paths", "paths", "SGM aggregation paths")
    opts.add("--repeats", "repeats", "timed runs per method, the median is reported")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run, options=opts)


def run(args) -> int:
    from ..pipelines.stereo_demo import run_stereo_demo

    cfg = args.options.config(args)
    try:
        metrics = run_stereo_demo(args.out, cfg, progress=not args.no_progress and sys.stderr.isatty())
    except ImportError as exc:
        print(f"holoscene demo: error: {exc}", file=sys.stderr)
        return 2
    print(metrics["table"], end="")
    print(f"\nwrote {args.out}/: disparity.png disparity_opencv.png error.png v_disparity.png labels.png "
          "disparity.pfm metrics.md metrics.json demo_config.yaml")
    return 0
