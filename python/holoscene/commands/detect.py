"""``holoscene detect IMAGE --detector apriltag|onnx|hog|vehicle|regions --out det.json``: detections on one image as the per-frame JSON,
with an overlay PNG and the config used beside it."""
from __future__ import annotations

from ._options import ConfigOptions


def register(sub) -> None:
    from ..pipelines.detect_image import DetectImageConfig

    p = sub.add_parser("detect", help="run a detector on one image (JSON + overlay PNG)",
                       description=__doc__.splitlines()[0].replace("``", ""))
    p.add_argument("image", help="image file (any format OpenCV reads)")
    p.add_argument("--out", required=True, metavar="FILE.json",
                   help="detections JSON; FILE.png (overlay) and FILE.config.yaml are written beside it")
    opts = ConfigOptions(p, DetectImageConfig, "detect")
    opts.add("--detector", "detector", "which detector runs")
    opts.add("--focal", "focal", "focal length in px (tag poses)")
    opts.add("--cx", "cx", "principal point x in px", default_text="image centre")
    opts.add("--cy", "cy", "principal point y in px", default_text="image centre")
    opts.add("--tag-size", "tag_size", "side of the tags' detected quad in m (tag poses with --focal)")
    opts.add("--family", "apriltag.family", "AprilTag family")
    opts.add("--model", "model", "ONNX model file (YOLOv5 or YOLOv8 layout)", metavar="M.onnx")
    opts.add("--classes", "classes", "class names, one per line", metavar="names.txt")
    opts.add("--input-size", "onnx.input_size", "network input size (square, letterboxed)")
    opts.add("--conf", "onnx.conf", "score threshold")
    opts.add("--disparity", "disparity", "disparity map of the image (stereo hypotheses for hog / vehicle)",
             metavar="D.pfm")
    opts.add("--baseline", "baseline", "stereo baseline in m (with --disparity)")
    opts.add("--region-model", "region_model", "scene-region classifier (.npz; detector regions)",
             default_text="the shipped model")
    p.set_defaults(func=run, options=opts)


def run(args) -> int:
    from ..pipelines.detect_image import run_detect_image

    cfg = args.options.config(args)
    res = run_detect_image(args.image, args.out, cfg)
    print(f"{len(res.detections)} detections ({cfg.detector}) -> {res.json_path}, {res.overlay_path}")
    for d in res.detections:
        tag = f" tag {d.tag_id}" if d.tag_id is not None else ""
        pose = ""
        if d.T_camera_tag is not None:
            t = d.T_camera_tag[:3, 3]
            pose = f" at ({t[0]:.3f}, {t[1]:.3f}, {t[2]:.3f}) m"
        print(f"  {d.category}{tag} {d.score:.2f} [{', '.join(f'{v:.1f}' for v in d.box)}]{pose}")
    return 0
