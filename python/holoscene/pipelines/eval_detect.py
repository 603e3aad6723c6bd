"""Detection evaluation on a simulated street sequence (``holoscene eval detect SEQ_DIR``).

Per frame: SGM disparity of the rectified pair -> v-disparity ground -> stixels -> obstacle blobs ->
pedestrian hypotheses searched by HOG in their neighbourhood and re-scored by their stereo geometry
(:func:`~holoscene.detect.pedestrians.detect_pedestrians_stereo`) and vehicle hypotheses verified by the
bag-of-visual-words classifier (:meth:`VehicleClassifier.verify`,
overlapping ones reduced by NMS); pedestrians also against the same HOG over
the full image (the sliding-window baseline, :meth:`HOGPedestrianDetector.detect`). Ground truth: the
simulator's ``labels/NNNNNN.json`` (visible-part boxes). A pedestrian GT box is *ignored* (neither a miss nor a
false alarm when detected, see :mod:`holoscene.detect.evaluate`) when it is shorter than the detector's smallest
person (``HOGConfig.min_height``), more than half occluded, or more than half outside the image. AP at IoU 0.5,
VOC all-point. Times are wall-clock per frame: ``hypotheses`` = stixels + blobs + HOG around the pedestrian windows + the vehicle classifier;
``sgm`` and ``ground`` (the v-disparity fit) are reported on their own, as the ADAS pipeline computes both for
every frame anyway (the stereo grid and the road labels use them); ``sliding_window`` is the full-image HOG;
``speedup`` = sliding_window / hypotheses. ``cpu_ms_per_frame`` holds the process CPU time (all threads) of the
same two stages, ``cpu_speedup`` their ratio.

The metrics JSON::

    {"classes": {"pedestrian": {"ap", "precision", "recall", "num_gt", "num_detections"}, "vehicle": {...}},
     "sliding_window": {"pedestrian": {...}},
     "ms_per_frame": {"sgm", "ground", "hypotheses", "sliding_window"},
     "cpu_ms_per_frame": {"hypotheses", "sliding_window"}, "frames", "speedup", "cpu_speedup", "config"}

With ``regions`` (``--regions``) also ``"regions": {"road" | "sidewalk" | "sky": {"ap", ...}}`` (the scene-region
detector on the SGM disparity and its ground, against the labels' region boxes) and ``ms_per_frame.regions``.
"""
from __future__ import annotations

import dataclasses
import json
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from ..config import Config, option
from ..detect.detection import Detection
from ..detect.evaluate import GroundTruthBox, evaluate_detections
from ..detect.hog import HOGConfig, HOGPedestrianDetector
from ..detect.hog import non_maximum_suppression
from ..detect.pedestrians import (StereoPedestrianConfig, detect_pedestrians_stereo, pedestrian_obstacle_config,
                                  pedestrian_stixel_config)
from ..detect.stixels import ObstacleConfig, StixelConfig, obstacles, stixels
from ..detect.vehicle import VehicleClassifier
from ..io.atomic import atomic_write_bytes
from ..io.kitti import read_stereo_calib
from ..stereo import SGM, SGMConfig, estimate_ground

__all__ = ["EvalDetectConfig", "run_eval_detect", "street_ground_truth"]


@dataclass
class EvalDetectConfig(Config):
    """Settings of :func:`run_eval_detect`."""

    sgm: SGMConfig = field(default_factory=lambda: SGMConfig(max_disparity=128))
    stixels: StixelConfig = field(default_factory=pedestrian_stixel_config)
    obstacles: ObstacleConfig = field(default_factory=pedestrian_obstacle_config)
    hog: HOGConfig = field(default_factory=HOGConfig)
    pedestrians: StereoPedestrianConfig = field(default_factory=StereoPedestrianConfig)
    threshold: float = option(0.0, doc="raw HOG score a detection needs, in both modes (AP is compared at the "
                                       "same operating range)")
    vehicle_model: str | None = option(None, doc="vehicle classifier model (null: the shipped default)")
    vehicle_threshold: float = option(0.0, ge=0, le=1, doc="vehicle score a hypothesis needs (0 keeps all, "
                                                           "ranked by score, for AP)")
    iou: float = option(0.5, gt=0, le=1, doc="IoU of a correct detection")
    max_occlusion: float = option(0.5, ge=0, le=1, doc="GT boxes more occluded than this are ignored")
    max_frames: int | None = option(None, ge=1, doc="evaluate at most this many frames (null: all)")
    regions: bool = option(False, doc="also score the scene-region detector (road / sidewalk / sky against the "
                                      "labels' regions; see docs/regions.md)")


VEHICLE_CLASSES = ("car", "van", "truck")


def street_ground_truth(labels: dict, min_height: float, max_occlusion: float,
                        min_vehicle_height: float = 20.0) -> list[GroundTruthBox]:
    """Pedestrian and vehicle (car, van, truck) GT boxes of one street label file (visible-part boxes), with
    the ignore flags above (vehicles: shorter than ``min_vehicle_height`` px)."""
    out = []
    for o in labels.get("objects", []):
        cls = o.get("class")
        if cls not in ("pedestrian", *VEHICLE_CLASSES) or o.get("box_visible") is None:
            continue
        x0, y0, x1, y1 = (float(v) for v in o["box_visible"])
        small = y1 - y0 < (min_height if cls == "pedestrian" else min_vehicle_height)
        ignore = small or float(o.get("occluded", 0.0)) > max_occlusion or float(o.get("truncated", 0.0)) > 0.5
        out.append(GroundTruthBox("pedestrian" if cls == "pedestrian" else "vehicle", (x0, y0, x1, y1), ignore))
    return out


def _frames(seq: Path, max_frames: int | None) -> list[str]:
    names = sorted(p.stem for p in (seq / "image_2").glob("*.png"))
    if not names:
        raise OSError(f"{str(seq)!r} has no image_2/*.png (not a street sequence)")
    return names[:max_frames] if max_frames else names


def run_eval_detect(seq_dir: str | os.PathLike, json_path: str | os.PathLike | None = None,
                    config: EvalDetectConfig | None = None, progress: bool = False) -> dict:
    """Evaluate the pedestrian detectors on ``seq_dir``; returns the metrics and writes them to ``json_path``."""
    cfg = (config or EvalDetectConfig()).validate()
    seq = Path(seq_dir)
    calib = read_stereo_calib(seq / "calib.txt")
    names = _frames(seq, cfg.max_frames)
    sgm = SGM.from_config(cfg.sgm)
    hog = HOGPedestrianDetector(dataclasses.replace(cfg.hog, hit_threshold=cfg.threshold))
    vehicles = VehicleClassifier.default() if cfg.vehicle_model is None else VehicleClassifier.load(cfg.vehicle_model)
    hyp_dets, sw_dets, gts = [], [], []
    t_sgm = t_ground = t_hyp = t_sw = 0.0
    c_hyp = c_sw = 0.0  # process CPU time (all threads)
    region_det, reg_dets, t_reg = None, [], 0.0
    if cfg.regions:
        from ..detect.regions import RegionDetector

        region_det = RegionDetector.load_default()
    it = names
    if progress:
        from tqdm import tqdm

        it = tqdm(names, desc="eval detect", unit="frame", file=sys.stderr)
    for name in it:
        left = cv2.imread(str(seq / "image_2" / f"{name}.png"), cv2.IMREAD_COLOR)
        right = cv2.imread(str(seq / "image_3" / f"{name}.png"), cv2.IMREAD_COLOR)
        if left is None or right is None:
            raise OSError(f"cannot read the stereo pair of frame {name} in {str(seq)!r}")
        rgb = np.ascontiguousarray(left[:, :, ::-1])
        grey_l, grey_r = cv2.cvtColor(left, cv2.COLOR_BGR2GRAY), cv2.cvtColor(right, cv2.COLOR_BGR2GRAY)
        labels_path = seq / "labels" / f"{name}.json"
        labels = json.loads(labels_path.read_text(encoding="utf-8")) if labels_path.is_file() else {}
        gts.append(street_ground_truth(labels, cfg.hog.min_height, cfg.max_occlusion))

        t0 = time.perf_counter()
        disp = sgm.compute(grey_l, grey_r)
        t1 = time.perf_counter()
        dets: list[Detection] = []
        try:
            ground = estimate_ground(disp, calib.focal, calib.baseline, calib.cy)
        except ValueError:
            ground = None  # no ground line in this frame: no hypotheses (its people count as misses)
        tg = time.perf_counter()
        cg = time.process_time()
        if ground is not None:
            st = stixels(disp, ground, calib.focal, calib.baseline, calib.cy, cfg.stixels, cx=calib.cx)
            blobs = obstacles(st, cfg.obstacles)
            dets = detect_pedestrians_stereo(hog, rgb, disp, blobs, cfg.pedestrians, cfg.stixels)
            vboxes = blobs.hypotheses("vehicle")
            if len(vboxes):
                v = vehicles.verify(rgb, vboxes, threshold=cfg.vehicle_threshold)
                if v:
                    keep = non_maximum_suppression(np.array([d.box for d in v]), np.array([d.score for d in v]),
                                                   0.5)
                    dets = dets + [v[i] for i in keep]
        t2, c2 = time.perf_counter(), time.process_time()
        full = hog.detect(rgb)
        t3, c3 = time.perf_counter(), time.process_time()
        c_hyp += c2 - cg
        c_sw += c3 - c2
        hyp_dets.append(dets)
        sw_dets.append(full)
        if region_det is not None:
            t4 = time.perf_counter()
            reg_dets.append(region_det.detect(rgb, disp, ground))
            t_reg += time.perf_counter() - t4
        t_sgm += t1 - t0
        t_ground += tg - t1
        t_hyp += t2 - tg
        t_sw += t3 - t2

    n = len(names)
    hyp = evaluate_detections(hyp_dets, gts, "pedestrian", cfg.iou)
    veh = evaluate_detections(hyp_dets, gts, "vehicle", cfg.iou)
    sw = evaluate_detections(sw_dets, gts, "pedestrian", cfg.iou)
    ms = {"sgm": round(1000 * t_sgm / n, 2), "ground": round(1000 * t_ground / n, 2),
          "hypotheses": round(1000 * t_hyp / n, 2),
          "sliding_window": round(1000 * t_sw / n, 2)}
    cpu = {"hypotheses": round(1000 * c_hyp / n, 2), "sliding_window": round(1000 * c_sw / n, 2)}
    metrics = {"sequence": str(seq), "frames": n, "classes": {"pedestrian": hyp.to_dict(), "vehicle": veh.to_dict()},
               "sliding_window": {"pedestrian": sw.to_dict()}, "ms_per_frame": ms,
               "cpu_ms_per_frame": cpu, "speedup": round(t_sw / max(t_hyp, 1e-9), 2),
               "cpu_speedup": round(c_sw / max(c_hyp, 1e-9), 2), "config": cfg.to_dict()}
    if region_det is not None:
        metrics["regions"] = _region_metrics(seq, names, reg_dets, cfg.iou)
        ms["regions"] = round(1000 * t_reg / n, 2)
    if json_path is not None:
        atomic_write_bytes(json_path, (json.dumps(metrics, indent=1) + "\n").encode("utf-8"))
    return metrics


def _region_metrics(seq: Path, names: list[str], dets: list[list[Detection]], iou: float) -> dict:
    """Region AP of road / sidewalk / sky against the labels' ``regions`` (the same connected-component boxes;
    building and tree are scored on rendered per-pixel GT by benchmarks/regions_street.py, as the labels hold
    them per object)."""
    gts = []
    for name in names:
        lab = json.loads((seq / "labels" / f"{name}.json").read_text(encoding="utf-8"))
        if "regions" not in lab:
            raise ValueError(f"{str(seq)!r}: labels/{name}.json has no 'regions' (older simulator); regenerate it")
        gts.append([GroundTruthBox(r["class"], tuple(r["box"])) for r in lab["regions"]])
    return {c: evaluate_detections(dets, gts, c, iou).to_dict() for c in ("road", "sidewalk", "sky")}
