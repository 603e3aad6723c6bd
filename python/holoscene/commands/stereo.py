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
    p.add_argument("left", help="left image (any format OpenCV reads)")
    p.add_argument("right", help="right image")
    p.add_argument("--out", required=True, metavar="FILE",
                   help="output disparity: .pfm (Middlebury) or .png (KITTI 16-bit); the config used is "
                        "written beside it as FILE's stem + .config.yaml")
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
    p.set_defaults(func=run, options=opts)


def run(args) -> int:
    from ..io.disparity import disparity_format, write_disparity
    from ..io.images import read_image
    from ..stereo import SGM
    from ..stereo.ground import estimate_ground

    cfg = args.options.config(args)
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
