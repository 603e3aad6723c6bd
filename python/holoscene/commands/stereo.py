"""``holoscene stereo``: Semi-Global Matching disparity of a rectified pair, written as PFM or KITTI PNG;
``--ground`` also fits the ground line (v-disparity) and, given the calibration, the camera pitch and height."""
from __future__ import annotations

import math
from pathlib import Path


def register(sub) -> None:
    p = sub.add_parser(
        "stereo",
        help="SGM disparity of a rectified stereo pair (+ ground plane with --ground)",
        description=__doc__.splitlines()[0].replace("``", ""),
    )
    p.add_argument("left", help="left image (any format OpenCV reads)")
    p.add_argument("right", help="right image")
    p.add_argument("--max-disp", type=int, required=True, metavar="N",
                   help="one past the largest disparity searched")
    p.add_argument("--min-disp", type=int, default=0, metavar="M", help="smallest disparity searched (default 0)")
    p.add_argument("--paths", type=int, choices=(4, 8), default=8, help="aggregation paths (default 8)")
    p.add_argument("--fill", action="store_true", help="fill invalid pixels (dense output)")
    p.add_argument("--out", required=True, metavar="FILE",
                   help="output disparity: .pfm (Middlebury) or .png (KITTI 16-bit)")
    p.add_argument("--ground", action="store_true", help="fit and print the ground line (v-disparity)")
    p.add_argument("--focal", type=float, help="focal length in px (for --ground pitch and height)")
    p.add_argument("--baseline", type=float, help="baseline in m (for --ground pitch and height)")
    p.add_argument("--cy", type=float, help="principal point row in px (default: image centre)")
    p.add_argument("--doffs", type=float, default=0.0,
                   help="principal point x offset right - left in px (Middlebury doffs; default 0)")
    p.set_defaults(func=run)


def _read_image(path: str):
    import cv2

    p = Path(path)
    if not p.is_file():
        raise OSError(f"cannot read image {path!r}: no such file")
    img = cv2.imread(str(p), cv2.IMREAD_GRAYSCALE)
    if img is None:
        raise OSError(f"cannot read image {path!r}: not an image OpenCV can decode")
    return img


def run(args) -> int:
    from ..io.disparity import disparity_format, write_disparity
    from ..stereo import SGM
    from ..stereo.ground import estimate_ground

    disparity_format(args.out)  # unknown extension: fail before the work
    if (args.focal is None) != (args.baseline is None):
        raise ValueError("--focal and --baseline must be given together")
    if not Path(args.out).resolve().parent.is_dir():
        raise OSError(f"--out: directory {str(Path(args.out).parent)!r} does not exist")
    left = _read_image(args.left)
    right = _read_image(args.right)
    if left.shape != right.shape:
        raise ValueError(f"left and right must have the same size, got {left.shape} ({args.left}) and "
                         f"{right.shape} ({args.right})")
    sgm = SGM(max_disparity=args.max_disp, min_disparity=args.min_disp, paths=args.paths, fill=args.fill)
    disp = sgm.compute(left, right)
    write_disparity(args.out, disp)
    valid = float((disp == disp).mean())
    print(f"wrote {args.out}: {disp.shape[1]}x{disp.shape[0]} disparity, {100.0 * valid:.1f} % valid")
    if args.ground:
        g = estimate_ground(disp, args.focal, args.baseline, args.cy, doffs=args.doffs)
        print(f"ground line: d = {g.slope:.5f} * v {g.intercept:+.3f} (horizon row {g.horizon_row:.1f}, "
              f"{g.votes} Hough votes, {100.0 * g.inlier_fraction:.1f} % inliers)")
        if g.pitch is not None:
            print(f"camera: pitch {math.degrees(g.pitch):.3f} deg, height {g.height:.4f} m")
    return 0
