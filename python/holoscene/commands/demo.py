"""``holoscene demo``: the main job on built-in data, no download: the stereo demo on the Middlebury Motorcycle
pair, simulated street and indoor sequences through the ADAS and indoor pipelines, their evaluation against
the ground truth and example queries, all in one self-contained page ``--out``/report.html."""
from __future__ import annotations

import sys

from ._options import ConfigOptions, comma_list


def register(sub) -> None:
    from ..pipelines.demo import DemoConfig

    p = sub.add_parser(
        "demo",
        help="the main job: stereo, ADAS and indoor pipelines on built-in/simulated data -> OUT/report.html",
        description=" ".join(__doc__.replace("``", "").split()),
    )
    p.add_argument("--out", default="holoscene-demo", metavar="DIR",
                   help="output directory (created if missing; default: %(default)s)")
    opts = ConfigOptions(p, DemoConfig, "demo")
    opts.add("--parts", "parts", "comma-separated parts to run (stereo, street, indoor)", parse=comma_list,
             default_text="stereo,street,indoor")
    opts.add("--street-frames", "street_frames", "frames of the simulated street sequence")
    opts.add("--street-width", "street_width", "street image width")
    opts.add("--street-height", "street_height", "street image height")
    opts.add("--indoor-frames", "indoor_frames", "frames of the simulated indoor sequence")
    opts.add("--indoor-width", "indoor_width", "indoor image width (intrinsics scale with it)")
    opts.add("--indoor-height", "indoor_height", "indoor image height")
    opts.add("--street-seed", "street_seed", "seed of the street simulator")
    opts.add("--indoor-seed", "indoor_seed", "seed of the indoor simulator")
    opts.add("--paths", "stereo.paths", "SGM aggregation paths of the stereo demo")
    opts.add("--repeats", "stereo.repeats", "stereo demo: timed runs per method, the median is reported")
    p.add_argument("--no-progress", action="store_true", help="no progress bars (the stage lines stay)")
    p.add_argument("--quiet", action="store_true", help="no stage lines on stderr either")
    p.set_defaults(func=run, options=opts)


def run(args) -> int:
    import logging

    from ..pipelines.demo import run_demo

    logging.basicConfig(level=logging.WARNING, format="warning: %(message)s")  # frames the pipelines skip
    cfg = args.options.config(args)
    try:
        metrics = run_demo(args.out, cfg, progress=not args.no_progress and sys.stderr.isatty(),
                           log=None if args.quiet else sys.stderr)
    except ImportError as exc:
        print(f"holoscene demo: error: {exc}", file=sys.stderr)
        return 2
    if "stereo" in metrics:
        from ..pipelines.stereo_demo import format_metrics_table

        print(format_metrics_table(metrics["stereo"]), end="")
    if "street" in metrics:
        st = metrics["street"]
        print(f"street (ADAS, {st['frames']} frames): fused grid agreement {st['grid'].get('agreement')}, "
              f"mean AP raw {st['detection'].get('mean_ap_raw')} -> final {st['detection'].get('mean_ap_final')}")
    if "indoor" in metrics:
        g = metrics["indoor"]["graph"]["all"]
        found = sum(q["found"] for q in metrics["queries"])
        print(f"indoor (scene graph): object F1 {g['object']['f1']}, relation F1 {g['relation']['f1']}, "
              f"{found}/{len(metrics['queries'])} queries answered")
    print(f"demo finished in {metrics['wall_s']['total']:.1f} s")
    print(f"report: {metrics['report']}")
    return 0
