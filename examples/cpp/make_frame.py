"""Write one simulated street frame for the C++ example (``adas_chain FRAME_DIR``).

    PYTHONPATH=python python3 examples/cpp/make_frame.py FRAME_DIR [--seed 0] [--width 640] [--height 480]

renders a short street sequence with the simulator (:func:`holoscene.sim.street.generate_street`) and writes, for
its frame ``--frame`` (default 1; the frame before it gives the previous laser scan):

* ``left.png``, ``right.png``: the rectified stereo pair (RGB PNG, as the simulator wrote them);
* ``frame.json``: everything else the C++ chain takes, with the settings of the Python ADAS pipeline
  (:class:`holoscene.pipelines.adas.AdasConfig` defaults): SGM parameters; the previous and the current laser
  scan, the laser mounting and the odometry poses of both scans (the ICP's initial guess, as
  :class:`holoscene.registration.LaserOdometry` forms it); the ICP and grid settings; the pedestrian
  hypotheses (the Python stixel stage's, plus the simulator's labelled pedestrians so that HOG has people to
  score); the scene-region detections of the simulated detector; and the context model (the shipped default,
  flattened into arrays: classes, merges, potentials, the geometry model and the calibration) with its NBP
  settings.

Plain JSON numbers and lists only, so that ``cv::FileStorage`` reads it (no NaN or infinity).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

import holoscene
from holoscene.context import ContextModel
from holoscene.context.scenes import STREET_CLASS_MAP
from holoscene.io.carmen import read_carmen
from holoscene.io.images import read_image
from holoscene.pipelines.adas import DEFAULT_CONTEXT_MODEL, REGION_CLASSES, AdasConfig
from holoscene.sim.detector import SimulatedDetector, gt_boxes_from_labels
from holoscene.sim.street import StreetConfig, generate_street

IGNORE_SIDE_PX = 10.0  # regions smaller than this are not detections (as holoscene eval context)


def _hypotheses(left_grey, right_grey, seq: Path, cfg: AdasConfig, labels: dict) -> np.ndarray:
    """Pedestrian boxes to score: the stereo hypotheses of the Python pipeline (SGM -> ground -> stixels)
    and the labelled pedestrians."""
    from holoscene.detect.stixels import obstacles, stixels
    from holoscene.io.kitti import read_stereo_calib
    from holoscene.stereo import SGM, estimate_ground

    cal = read_stereo_calib(seq / "calib.txt")
    disp = SGM.from_config(cfg.sgm).compute(left_grey, right_grey)
    boxes = []
    try:
        ground = estimate_ground(disp, cal.focal, cal.baseline, cal.cy)
        blobs = obstacles(stixels(disp, ground, cal.focal, cal.baseline, cal.cy, cfg.stixel, cx=cal.cx), cfg.obstacle)
        boxes += blobs.hypotheses("pedestrian").tolist()
    except ValueError:
        pass  # no road or no stixel fit in this frame: labelled pedestrians only
    boxes += [list(o["box"]) for o in labels["objects"] 
              if o["class"] == "pedestrian" and o.get("truncated", 0.0) < 0.5]
    return np.asarray(boxes, np.float64).reshape(-1, 4)


def _regions(labels: dict, cfg: AdasConfig, size, k: int) -> list[dict]:
    """Scene-region detections of the simulated detector on the frame's labels (as the ADAS pipeline)."""
    det = SimulatedDetector(cfg.detector.updated({"seed": cfg.detector.seed + cfg.seed}))
    cats = [c for c, v in STREET_CLASS_MAP.items() if v in REGION_CLASSES]
    gt = gt_boxes_from_labels(labels, categories=cats, min_size=IGNORE_SIDE_PX, regions=True)
    return [{"category": STREET_CLASS_MAP.get(d.category, d.category), "box": list(d.box), "score": d.score}
            for d in det.detect(gt, size, frame_index=int(labels.get("frame", k))).detections]


def _ranges(ranges, max_range: float) -> list[float]:
    """The readings with a non-finite one (JSON has no NaN or infinity) as max_range: a no-return for the grid
    and the ICP alike."""
    r = np.asarray(ranges, np.float64)
    return np.where(np.isfinite(r), r, max_range).tolist()


def _context(model: ContextModel, cfg: AdasConfig, k: int) -> dict:
    """The context model as arrays (the C++ example builds its PairPotentials from them)."""
    P, c = model.potentials, model.config
    if not (np.isfinite(P.box_lo).all() and np.isfinite(P.box_hi).all()):
        raise ValueError("context model: the state box must be finite to be written as JSON")
    return {"classes": list(P.classes), "cooccurrence": P.cooccurrence.astype(float).tolist(),
            "offset_lo": P.offset_lo.tolist(), "offset_hi": P.offset_hi.tolist(), "relation": P.relation.tolist(),
            "phi": P.phi.tolist(), "volume": P.volume.tolist(),
            "box_lo": P.box_lo.tolist(), "box_hi": P.box_hi.tolist(),
            "merges": [{"left": list(a), "right": list(b), "link": list(l)} for a, b, l in model.tree.merges],
            "particles": c.particles, "votes": c.votes, "sigma": list(c.sigma), "exact": c.exact,
            "proposals": c.proposals, "outlier": c.outlier, "context_weight": c.context_weight,
            "seed": cfg.seed + k,  # the pipeline's seed of frame k
            **({"geometry": _geometry(model)} if model.geometry is not None else {}),  # absent: version 1
            "use_geometry": int(c.geometry), "use_containment": int(c.containment),
            # per class [calibrated, a, b, c, d, e] (ContextModel.infer's score model)
            "calibration": [[1, *(tuple(model.calibration[x]) + (0.0, 0.0))[:5]] if x in model.calibration
                            else [0, 0.0, 1.0, 0.0, 0.0, 0.0] for x in P.classes]}


def _geometry(model: ContextModel) -> dict:
    """The geometry model per class of the potentials ([] for a class without a distribution)."""
    g = model.geometry
    cls = model.potentials.classes
    return {"horizon": list(g.horizon), "r_any": g.r_any.tolist(),
            "r_prob": [g.r_prob[x].tolist() if x in g.r_prob else [] for x in cls],
            "ground": [int(x in g.ground and x in g.r_prob) for x in cls],
            "cont_prob": [g.cont_prob[x].tolist() if x in g.cont_prob else [] for x in cls]}


def write_frame(out_dir: str | Path, seed: int = 0, width: int = 640, height: int = 480, frame: int = 1,
                hog_threshold: float | None = None) -> Path:
    """Render the sequence and write ``left.png``, ``right.png`` and ``frame.json`` into ``out_dir``."""
    import cv2

    if frame < 1:
        raise ValueError(f"frame must be >= 1 (frame - 1 gives the previous scan), got {frame}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    cfg = AdasConfig()
    with tempfile.TemporaryDirectory() as tmp:
        seq = Path(tmp) / "seq"
        generate_street(seq, StreetConfig(frames=frame + 1, seed=seed).updated(
            {"camera.width": width, "camera.height": height}), progress=False)
        name = f"{frame:06d}"
        for side, folder in (("left", "image_2"), ("right", "image_3")):
            shutil.copyfile(seq / folder / f"{name}.png", out / f"{side}.png")
        labels = json.loads((seq / "labels" / f"{name}.json").read_text())
        log = read_carmen(seq / "laser.carmen.log")
        grey = [np.ascontiguousarray(cv2.cvtColor(read_image(out / f"{s}.png", "rgb"), cv2.COLOR_RGB2GRAY))
                for s in ("left", "right")]
        hyp = _hypotheses(*grey, seq, cfg, labels)
    # One scan per frame here (the simulator writes them at the camera's times); frame k uses scan k.
    prev, cur = log.scans[frame - 1], log.scans[frame]
    max_range = float(log.max_range or 80.0)
    odo, icp = cfg.odometry, cfg.odometry.icp
    sgm = cfg.sgm if cfg.sgm.max_disparity <= width else cfg.sgm.updated({"max_disparity": width // 2})
    doc = {
        "image_size": [width, height],
        "sgm": sgm.to_dict(),
        "laser": {"angles": list(cur.angles), "ranges_prev": _ranges(prev.ranges, max_range),
                  "ranges": _ranges(cur.ranges, max_range), "max_range": max_range, "min_range": odo.min_range,
                  "voxel": odo.map_voxel,
                  "T_base_laser": log.T_base_laser().ravel().tolist(),
                  "odom_prev": list(prev.laser_pose), "odom": list(cur.laser_pose),
                  "max_correction_translation": odo.max_correction_translation,
                  "max_correction_rotation": odo.max_correction_rotation},
        "icp": {**{k: v for k, v in icp.to_dict().items() if k != "max_rmse"},
                "max_rmse": -1.0 if icp.max_rmse is None else icp.max_rmse},
        "grid": {"resolution": cfg.resolution, "width_m": cfg.ahead + cfg.behind, "height_m": 2 * cfg.side,
                 "origin": [-cfg.behind, -cfg.side], **cfg.sensor_model.to_dict()},
        "hog": {**{k: v for k, v in cfg.hog.to_dict().items() if k not in ("max_height", "hit_threshold")},
                "max_height": cfg.hog.max_height or 0.0,
                "hit_threshold": cfg.hog.hit_threshold if hog_threshold is None else hog_threshold},
        "hypotheses": hyp.tolist(),
        "regions": _regions(labels, cfg, (width, height), frame),
        "context": _context(ContextModel.load(DEFAULT_CONTEXT_MODEL), cfg, frame),
    }
    (out / "frame.json").write_text(json.dumps(doc, indent=1) + "\n")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out_dir", help="folder to write left.png, right.png and frame.json into")
    ap.add_argument("--seed", type=int, default=0, help="simulator seed")
    ap.add_argument("--width", type=int, default=640, help="image width (px)")
    ap.add_argument("--height", type=int, default=480, help="image height (px)")
    ap.add_argument("--frame", type=int, default=1, help="frame of the sequence (>= 1)")
    ap.add_argument("--hog-threshold", type=float, default=None,
                    help="HOG hit threshold (default: the pipeline's; very low: every hypothesis is a detection)")
    a = ap.parse_args(argv)
    holoscene.set_num_threads(2)
    try:
        out = write_frame(a.out_dir, a.seed, a.width, a.height, a.frame, a.hog_threshold)
    except (OSError, ValueError) as exc:
        print(f"make_frame: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {out}/left.png, right.png, frame.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
