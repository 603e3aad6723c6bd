"""``holoscene stereo``: Semi-Global Matching disparity of a rectified pair, written as PFM or KITTI PNG;
``--ground`` also fits the ground line (v-disparity) and, given the calibration, the camera pitch and height."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from ..config import Config, ConfigError, option
from ..stereo.sgm import SGMConfig
from ._options import ConfigOptions


@dataclass
class StereoCommandConfig(Config):
    """Settings of ``holoscene stereo``: the matcher and the optional ground fit."""

    sgm: SGMConfig = field(default_factory=SGMConfig)
    ground: bool = option(False, doc="fit and print the ground line (v-disparity)")
    focal: float | None = option(None, gt=0, doc="focal length in px (for the ground's pitch and height)")
    baseline: float | None = option(None, gt=0, doc="baseline in m (for the ground's pitch and height)")
    cy: float | None = option(None, doc="principal point row in px (null: image centre)")
    doffs: float = option(0.0, doc="principal point x offset right - left in px (Middlebury doffs)")

    def check(self) -> None:
        if (self.focal is None) != (self.baseline is None):
            raise ConfigError("baseline", "focal and baseline must be given together (both or neither)")


def register(sub) -> None:
    p = sub.add_parser(
        "stereo",
        help="SGM disparity of a rectified stereo pair (+ ground plane with --ground)",
        description=__doc__.splitlines()[0].replace("``", ""),
    )
    p.add_argument("left", help="left image (any format OpenCV reads), or a ROS bag (.bag, ROS 2 folder, .db3, "
                                "or .mcap) with the left and right image topics")
    p.add_argument("right", nargs="?", default=None, help="right image (not with a bag)")
    p.add_argument("--out", required=True, metavar="FILE",
                   help="output disparity: .pfm (Middlebury) or .png (KITTI 16-bit); the config used is "
                        "written beside it as FILE's stem + .config.yaml. With a bag: a directory receiving "
                        "<stamp>.pfm per pair and stereo.config.yaml")
    opts = ConfigOptions(p, StereoCommandConfig, "stereo")
    opts.add("--max-disp", "sgm.max_disparity", "one past the largest disparity searched", metavar="N")
    opts.add("--min-disp", "sgm.min_disparity", "smallest disparity searched", metavar="M")
    opts.add("--paths", "sgm.paths", "aggregation paths (4 or 8)")
    opts.add("--fill", "sgm.fill", "fill invalid pixels (dense output)")
    opts.add("--ground", "ground", "fit and print the ground line (v-disparity)")
    opts.add("--focal", "focal", "focal length in px (for --ground pitch and height)")
    opts.add("--baseline", "baseline", "baseline in m (for --ground pitch and height)")
    opts.add("--cy", "cy", "principal point row in px", default_text="image centre")
    opts.add("--doffs", "doffs", "principal point x offset right - left in px (Middlebury doffs)")
    for flag, what in (("--left-topic", "left Image/CompressedImage"), ("--right-topic", "right Image/CompressedImage"),
                       ("--camera-info-topic", "right CameraInfo (focal and baseline from its P)")):
        p.add_argument(flag, default=None, metavar="TOPIC", help=f"bag: {what} topic (default: chosen by name)")
    p.add_argument("--max-dt", type=float, default=0.0, help="bag: left/right stamp tolerance in s (default: 0)")
    p.add_argument("--no-progress", action="store_true", help="bag: no progress bar")
    p.set_defaults(func=run, options=opts)


def run(args) -> int:
    from ..io.disparity import disparity_format, write_disparity
    from ..io.images import read_image
    from ..stereo import SGM
    from ..stereo.ground import estimate_ground

    cfg = args.options.config(args)
    from ..io.rosbag import is_bag

    if is_bag(args.left):
        return _run_bag(args, cfg)
    if args.right is None:
        raise ValueError(f"right: give the right image (or a ROS bag as the only input), got only {args.left!r}")
    disparity_format(args.out)  # unknown extension: fail before the work
    out = Path(args.out)
    if not out.resolve().parent.is_dir():
        raise OSError(f"--out: directory {str(out.parent)!r} does not exist")
    left = read_image(args.left, "grey")
    right = read_image(args.right, "grey")
    if left.shape != right.shape:
        raise ValueError(f"left and right must have the same size, got {left.shape} ({args.left}) and "
                         f"{right.shape} ({args.right})")
    disp = SGM.from_config(cfg.sgm).compute(left, right)
    # the ground fit runs before anything is written: a failure (no ground line) leaves no disparity file
    g = estimate_ground(disp, cfg.focal, cfg.baseline, cfg.cy, doffs=cfg.doffs) if cfg.ground else None
    write_disparity(out, disp)
    cfg.dump(out.with_name(out.stem + ".config.yaml"))
    valid = float((disp == disp).mean())
    print(f"wrote {args.out}: {disp.shape[1]}x{disp.shape[0]} disparity, {100.0 * valid:.1f} % valid")
    if g is not None:
        print(f"ground line: d = {g.slope:.5f} * v {g.intercept:+.3f} (horizon row {g.horizon_row:.1f}, "
              f"{g.votes} Hough votes, {100.0 * g.inlier_fraction:.1f} % inliers)")
        if g.pitch is not None:
            print(f"camera: pitch {math.degrees(g.pitch):.3f} deg, height {g.height:.4f} m")
    return 0


def _run_bag(args, cfg) -> int:
    """Every pair of a stereo bag -> OUT/<stamp>.pfm; focal, baseline and cy from the right CameraInfo unless
    given as flags."""
    from ..io.disparity import write_disparity
    from ..io.rosbag.stereo import read_stereo_bag
    from ..io.tum import format_timestamp
    from ..stereo import SGM
    from ..stereo.ground import estimate_ground

    if args.right is not None:
        raise ValueError(f"right: a bag holds both images, got a second input {args.right!r}")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise OSError(f"--out: {str(out)!r} exists and is not a directory (a bag writes one disparity per pair)")
    out.mkdir(parents=True, exist_ok=True)
    info: dict = {}
    sgm = SGM.from_config(cfg.sgm)
    n = 0
    for pair in read_stereo_bag(args.left, args.left_topic, args.right_topic, args.camera_info_topic,
                                args.max_dt, not args.no_progress, info):
        if n == 0:
            c = info["calibration"]
            if c is not None and cfg.focal is None:
                cfg = cfg.updated({"focal": c.focal, "baseline": c.baseline, "cy": c.cy})
            t = info["topics"]
            print(f"bag: {t.left} + {t.right}"
                  + (f", {t.camera_info}: focal {c.focal:.3f} px, baseline {c.baseline:.4f} m" if c else
                     ", no CameraInfo"))
        disp = sgm.compute(pair.left, pair.right)
        write_disparity(out / f"{format_timestamp(pair.timestamp)}.pfm", disp)
        if cfg.ground:
            try:
                g = estimate_ground(disp, cfg.focal, cfg.baseline, cfg.cy, doffs=cfg.doffs)
                extra = (f", pitch {math.degrees(g.pitch):.3f} deg, height {g.height:.4f} m"
                         if g.pitch is not None else "")
                print(f"{pair.timestamp:.6f}: ground d = {g.slope:.5f} * v {g.intercept:+.3f}{extra}")
            except ValueError as exc:
                print(f"{pair.timestamp:.6f}: no ground line ({exc})")
        n += 1
    if n == 0:
        raise ValueError(f"{args.left}: no left image has a right image within --max-dt {args.max_dt} s")
    cfg.dump(out / "stereo.config.yaml")
    print(f"wrote {n} disparities to {out}")
    return 0
