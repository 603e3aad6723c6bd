"""Context-model evaluation (``holoscene eval context --train TRAIN_DIR --test TEST_DIR``).
With ``detections`` (``--detections DIR``) the test detections are read from per-frame files instead, and the
oracle bounds are left out. With ``source: real`` (``--detector real``) the detectors are the ADAS pipeline's
(:mod:`holoscene.pipelines.eval_context_real`), on the test sequence and, for the calibration, the training one.

Train: the labelled scenes of the training street sequence (objects and background regions, mapped to the
context classes by :data:`~holoscene.context.scenes.STREET_CLASS_MAP`), once with the Algorithm 4.1 tree and
once with the Chow-Liu tree. Test: on every frame of the test sequence, the simulated detector
(:class:`~holoscene.sim.detector.SimulatedDetector`, its error model unchanged, context-inconsistent false
positives included) detects the simulator's classes (vehicles by their kind, pedestrians, trees, buildings,
and the sky / road / sidewalk / grass regions); its categories are mapped to the context classes; the raw
detections and the ones the model rescored are scored against the frame's ground truth (AP at IoU 0.5,
VOC all-point; GT boxes with a side under :data:`IGNORE_SIDE_PX` or more occluded than the detector's
max_occlusion are ignored). The same frames are run with
the exact message products to measure how well the sampled products agree with them.

The metrics JSON::

    {"ap_raw": {class: ap}, "ap_context": {class: ap}, "mean_ap_gain": points (x100),
     "tree": {"alg41": {"levels", "links", "ap_context", "mean_ap_gain"}, "chow_liu": {...}},
     "ms_per_frame": t, "nbp_vs_exact": correlation of sampled vs exact rescored scores,
     "nbp_vs_exact_detail": {...}, "oracle_mean_ap_gain": {"without_context_false_positives",
     "without_any_false_positive_or_duplicate"}, "ceiling_mean_ap_gain": gain if every detection that matches
     no GT box were dropped (any detector), "refinement": null | (with context.refine_boxes) {"classes",
     "guard", "ap_context_without", "mean_ap_gain_without", "ap_raw_refined", "mean_ap_gain_raw_refined",
     "fp_to_tp", "tp_to_fp"}, "splits": null | (with context.split_boxes) {"classes", "guard", "placement",
     "ap_context_without", "mean_ap_gain_without", "count", "correct", "precision", "per_frame"}, "proposals":
     null | (with context.propose) {"classes", "guard", the same figures}, "calibration": {class: [a, b, c]} | null,
     "context_guard": {class: [held-back AP gain of the context terms on each half, points]} | null,
     "evidence": {"context" | "boxes": {class: {"gain", "lcb", "labelled", "keep"}}} (context.evidence_context /
     evidence_boxes; empty without),
     "uncalibrated": {"ap_context", "mean_ap_gain"} | null, "source", "frames", "detections",
     "unknown_categories", "config", "errors": {"raw" | "context_detections" | "context": per class
     {"ap", "ap_ranked", "recall_ceiling", "localisation_misses", "misses", "labelled"}} (eval_context_errors:
     of the raw detections, the rescored ones without appended boxes, and the whole output)}
"""
from __future__ import annotations

import dataclasses
import json
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from ..config import Config, option
from ..context import ContextConfig, ContextModel, scenes_from_street
from ..context.calibration import match_detections
from ..context.proposals import PROPOSAL_SOURCE
from ..context.scenes import STREET_CLASS_MAP
from ..context.splits import SOURCE as SPLIT_SOURCE
from ..detect.detection import Detection, read_detections
from ..detect.evaluate import GroundTruthBox, evaluate_detections
from ..io.atomic import atomic_write_bytes
from ..sim.detector import DetectorConfig, GTBox, SimulatedDetector, gt_boxes_from_labels
from .context_fit import cross_fitted_models
from .eval_context_real import RealDetectorConfig, real_detections, real_ground_truth
from .eval_context_errors import error_analysis
from .eval_context_track import ContextTrackConfig, context_track_support, with_support

__all__ = ["EvalContextConfig", "run_eval_context", "simulated_frames", "IGNORE_SIDE_PX"]

#: GT boxes whose shorter side is below this many pixels are "don't care" (neither a miss nor, when detected,
#: a false alarm), as KITTI ignores objects under 25 px high in its moderate setting.
IGNORE_SIDE_PX = 10.0


@dataclass
class EvalContextConfig(Config):
    """Settings of :func:`run_eval_context`."""

    context: ContextConfig = field(default_factory=ContextConfig)
    detector: DetectorConfig = field(default_factory=DetectorConfig)
    iou: float = option(0.5, gt=0, le=1, doc="IoU of a correct detection")
    max_frames: int | None = option(None, ge=1, doc="evaluate at most this many test frames")
    exact_frames: int = option(10, ge=0, doc="test frames also run with exact products (nbp_vs_exact)")
    source: Literal["simulated", "real"] = option(
        "simulated", doc="test detector: the simulator's simulated detector, or the ADAS pipeline's real detectors")
    real: RealDetectorConfig = field(default_factory=RealDetectorConfig)
    detections: str | None = option(None, doc="directory of per-frame detection JSON (NNNNNN.json, or a holoscene "
                                              "adas output) to rescore instead of running the detector")
    calibrate: bool = option(True, doc="fit the per-class score models on the training sequence's detections")
    calibration_l2: float = option(1.0, ge=0, doc="penalty pulling each score model towards the uncalibrated rule")
    calibration_guard: bool = option(False, doc="a class keeps its score model's context terms only if they "
                                                "raise its held-back AP on both halves of the training frames (off: "
                                                "on held-out streets it dropped context that transferred)")
    train_detections: str | None = option(None, doc="the training sequence's detections for the calibration, as "
                                                    "'detections' (null: run the detector; with 'detections' "
                                                    "given and this null, no calibration)")
    track: ContextTrackConfig = field(default_factory=ContextTrackConfig)


def _frame_gt(labels: dict) -> list[GTBox]:
    """The detector's input: visible boxes of the mapped object classes plus the regions, those with a
    side of at least :data:`IGNORE_SIDE_PX` (a detector does not fire on a 2 px wide pedestrian, and a box
    that small cannot reach IoU 0.5 under the detector's jitter, so it would only add false alarms)."""
    return gt_boxes_from_labels(labels, categories=list(STREET_CLASS_MAP), min_size=IGNORE_SIDE_PX, regions=True)


def _context_gt(labels: dict, detector: DetectorConfig, min_size: float) -> list[GroundTruthBox]:
    """Context-class GT of one frame; boxes the detector cannot find (visible side below ``min_box_px``, or
    more occluded than ``max_occlusion``) and objects below ``ignore_size`` px are flagged ignore."""
    out = []
    for r in labels.get("objects", []):
        cls, box = STREET_CLASS_MAP.get(r["class"]), r.get("box_visible")
        if cls is None or box is None or min(box[2] - box[0], box[3] - box[1]) < min_size:
            continue
        side = min(box[2] - box[0], box[3] - box[1])
        hard = side < max(detector.min_box_px, IGNORE_SIDE_PX) or float(r.get("occluded", 0.0)) > detector.max_occlusion
        out.append(GroundTruthBox(cls, tuple(float(v) for v in box), ignore=hard))
    for r in labels.get("regions", []):
        cls = STREET_CLASS_MAP.get(r["class"])
        if cls is not None:
            box = r["box"]
            out.append(GroundTruthBox(cls, tuple(float(v) for v in box),
                                      ignore=min(box[2] - box[0], box[3] - box[1]) < IGNORE_SIDE_PX))
    return out


Frame = tuple[list[Detection], list[GroundTruthBox], tuple[int, int], list[str] | None]


def _label_files(seq_dir, max_frames: int | None) -> list[Path]:
    files = sorted((Path(seq_dir) / "labels").glob("*.json"))
    if not files:
        raise OSError(f"sequence {seq_dir} has no labels/*.json (not a labelled street sequence)")
    return files[:max_frames] if max_frames else files


def simulated_frames(seq_dir: str | os.PathLike, detector: DetectorConfig, max_frames: int | None = None,
                     min_size: float = 2.0, detections_dir: str | os.PathLike | None = None,
                     real: RealDetectorConfig | None = None) -> list[Frame]:
    """Per test frame: detections (context classes; unknown categories kept as they are), the context-class
    ground truth, the image size, and the simulated detector's record kind of each detection (tp,
    duplicate, confusion, fp, fp_context: used only for the oracle bounds, never by the model).
    ``detections_dir``: read the detections instead from ``DIR/NNNNNN.json`` (one per-frame detection file
    per label file; kinds are then None). ``real``: the real detectors' detections and ground truth
    (:mod:`holoscene.pipelines.eval_context_real`)."""
    files = _label_files(seq_dir, max_frames)
    labs = []
    for f in files:
        lab = json.loads(f.read_text())
        if "regions" not in lab:
            raise ValueError(f"{f}: no 'regions' (written by an older simulator); regenerate the sequence")
        labs.append(lab)
    found = None
    if real is not None:
        found = real_detections(seq_dir, [f.stem for f in files], real, max_frames, detections_dir)
    det = SimulatedDetector(detector)
    out = []
    for k, (f, lab) in enumerate(zip(files, labs)):
        size = (int(lab["image_size"][0]), int(lab["image_size"][1]))
        gt = _context_gt(lab, detector, min_size)
        if real is not None:
            raw, kinds, gt = found[k], None, real_ground_truth(lab, gt, real)
        elif detections_dir is not None:
            raw, kinds = read_detections(Path(detections_dir) / f.name), None
        else:
            r = det.detect(_frame_gt(lab), size, frame_index=int(lab.get("frame", k)))
            raw, kinds = r.detections, [rec["kind"] for rec in r.records]
        dets = [dataclasses.replace(d, category=STREET_CLASS_MAP.get(d.category, d.category)) for d in raw]
        out.append((dets, gt, size, kinds))
    return out


def _aps(frames_dets, frames_gt, classes, iou) -> dict[str, float]:
    return {c: round(evaluate_detections(frames_dets, frames_gt, c, iou).ap, 6) for c in classes}


def _gain(raw: dict, ctx: dict) -> float:
    return round(100.0 * float(np.mean([ctx[c] - raw[c] for c in raw])), 3)


def _refinement(model: ContextModel, frames, refined, gts, classes, ap_raw, cfg: EvalContextConfig) -> dict:
    """What the box refinement did: the refined classes and the guard's counts, AP without refinement (same
    scores, the detector's boxes), the raw scores on the refined boxes, and per class how many detections
    the matching turned from wrong to correct and from correct to wrong."""
    plain = [[dataclasses.replace(r, box=d.box) for r, d in zip(rf, f[0])] for rf, f in zip(refined, frames)]
    raw_ref = [[dataclasses.replace(d, box=r.box) for r, d in zip(rf, f[0])] for rf, f in zip(refined, frames)]
    ap_plain = _aps(plain, gts, classes, cfg.iou)
    ap_rr = _aps(raw_ref, gts, classes, cfg.iou)
    fp_tp = {c: 0 for c in classes}
    tp_fp = {c: 0 for c in classes}
    for p, r, g in zip(plain, refined, gts):
        y0, y1 = match_detections(p, g, cfg.iou), match_detections(r, g, cfg.iou)
        for d, a, b in zip(p, y0, y1):
            if d.category in fp_tp:
                fp_tp[d.category] += int(a == 0 and b == 1)
                tp_fp[d.category] += int(a == 1 and b == 0)
    return {"classes": model.box_model.classes if model.box_model else [], "guard": dict(model.box_guard),
            "ap_context_without": ap_plain, "mean_ap_gain_without": _gain(ap_raw, ap_plain),
            "ap_raw_refined": ap_rr, "mean_ap_gain_raw_refined": _gain(ap_raw, ap_rr),
            "fp_to_tp": fp_tp, "tp_to_fp": tp_fp}


def _added(out, source: str, gts, classes, ap_raw, cfg: EvalContextConfig) -> dict:
    """What one step that appends boxes (``source`` "split" or "context") did: the AP without its boxes (the
    rest of the output the same; the step's own gain is mean_ap_gain minus mean_ap_gain_without), and per
    class the boxes added, how many matched a labelled box at IoU ``cfg.iou`` (one no better-scored output box
    matched), their precision, and boxes per frame."""
    without = [[d for d in o if d.source != source] for o in out]
    ap_without = _aps(without, gts, classes, cfg.iou)
    n, ok = {c: 0 for c in classes}, {c: 0 for c in classes}
    for o, g in zip(out, gts):
        for d, v in zip(o, match_detections(o, g, cfg.iou)):
            if d.source == source and d.category in n:
                n[d.category] += 1
                ok[d.category] += int(v == 1)
    return {"ap_context_without": ap_without, "mean_ap_gain_without": _gain(ap_raw, ap_without),
            "count": n, "correct": ok, "per_frame": round(sum(n.values()) / max(len(out), 1), 3),
            "precision": {c: round(ok[c] / n[c], 4) for c in n if n[c]}}


def _splits(model: ContextModel, out, gts, classes, ap_raw, cfg: EvalContextConfig) -> dict:
    """The split step (holoscene.context.splits): its classes, the guard's figures and placements, and
    :func:`_added`'s figures."""
    sm = model.split_model
    return {"classes": sorted(sm.classes) if sm else [], "guard": dict(model.split_guard),
            "placement": {c: v.placement for c, v in sorted(sm.classes.items())} if sm else {},
            **_added(out, SPLIT_SOURCE, gts, classes, ap_raw, cfg)}


def _proposal_metrics(model: ContextModel, out, gts, classes, ap_raw, cfg: EvalContextConfig) -> dict:
    """The proposal step (holoscene.context.proposals): the proposing classes, the guard's AP changes, and
    :func:`_added`'s figures."""
    pm = model.proposal_model
    return {"classes": pm.classes if pm else [], "guard": dict(pm.guard) if pm else {},
            **_added(out, PROPOSAL_SOURCE, gts, classes, ap_raw, cfg)}


def run_eval_context(train_dir: str | os.PathLike, test_dir: str | os.PathLike, json_path: str | os.PathLike | None,
                     config: EvalContextConfig | None = None, progress: bool = True) -> dict:
    """Learn both tree structures on ``train_dir``, rescore ``test_dir``; return the metrics (also written to
    ``json_path`` when given)."""
    cfg = (config or EvalContextConfig()).validate()
    scenes = scenes_from_street(train_dir)
    models = {kind: ContextModel.fit(scenes, dataclasses.replace(cfg.context, structure=kind))
              for kind in ("alg41", "chow_liu")}
    classes = models["alg41"].classes
    real = cfg.real if cfg.source == "real" else None
    frames = simulated_frames(test_dir, cfg.detector, cfg.max_frames, detections_dir=cfg.detections, real=real)
    uncal, tr = None, None
    has_train = cfg.detections is None or cfg.train_detections is not None
    c = cfg.context
    if has_train and (cfg.calibrate or c.refine_boxes or c.split_boxes or c.propose):
        # the training sequence's own detections (same detector; its labels gave the potentials)
        tr = simulated_frames(train_dir, cfg.detector, detections_dir=cfg.train_detections, real=real)
    if tr is not None and cfg.context.refine_boxes:
        models = {k: m.fit_boxes([f[0] for f in tr], [f[1] for f in tr], tr[0][2]) for k, m in models.items()}
    if tr is not None and cfg.calibrate:
        fit = {k: m.calibrate([f[0] for f in tr], [f[1] for f in tr], tr[0][2], cfg.iou, cfg.context.seed,
                              cfg.calibration_l2, cross_fitted_models(m, scenes, len(tr)),
                              guard_context=cfg.calibration_guard)
               for k, m in models.items()}
        uncal = models["alg41"]
        models = fit
    if tr is not None and cfg.context.split_boxes:  # learned on the calibrated, refined output
        models = {k: m.fit_splits([f[0] for f in tr], [f[1] for f in tr], tr[0][2], cfg.context.seed)
                  for k, m in models.items()}
    if tr is not None and cfg.context.propose:  # learned on the rescored detections (not on the splits)
        models = {k: m.fit_proposals([f[0] for f in tr], [f[1] for f in tr], tr[0][2], cfg.context.seed)
                  for k, m in models.items()}
    raw = [f[0] for f in frames]
    gts = [f[1] for f in frames]
    ap_raw = _aps(raw, gts, classes, cfg.iou)
    trees, rescored, times = {}, {}, []
    unknown: set[str] = set()
    for kind, model in models.items():
        out = []
        for k, (dets, _, size, _) in enumerate(frames):
            t0 = time.perf_counter()
            res = model.infer(dets, size, seed=cfg.context.seed + k)
            if kind == "alg41":
                times.append(time.perf_counter() - t0)
            unknown.update(res.unknown)
            out.append(res.detections)
            if progress and sys.stderr.isatty():
                print(f"\reval context [{kind}] {k + 1}/{len(frames)}", end="", file=sys.stderr)
        rescored[kind] = out
        ap = _aps(out, gts, classes, cfg.iou)
        trees[kind] = {"levels": [[list(n) for n in lv] for lv in model.tree.levels],
                       "links": [list(l) for l in model.tree.links], "ap_context": ap,
                       "mean_ap_gain": _gain(ap_raw, ap)}
    if progress and sys.stderr.isatty():
        print(file=sys.stderr)
    uncalibrated = None
    if uncal is not None:
        ap_u = _aps([uncal.infer(d, size, seed=cfg.context.seed + k).detections
                     for k, (d, _, size, _) in enumerate(frames)], gts, classes, cfg.iou)
        uncalibrated = {"ap_context": ap_u, "mean_ap_gain": _gain(ap_raw, ap_u)}
    # the rescored detections alone, without the appended split hypotheses and proposals
    plain = [r[:len(f[0])] for r, f in zip(rescored["alg41"], frames)]
    splits = _splits(models["alg41"], rescored["alg41"], gts, classes, ap_raw, cfg) \
        if cfg.context.split_boxes else None
    proposals = _proposal_metrics(models["alg41"], rescored["alg41"], gts, classes, ap_raw, cfg) \
        if cfg.context.propose else None
    # Sampled vs exact products on the first frames.
    exact = ContextModel(models["alg41"].potentials, models["alg41"].tree,
                         dataclasses.replace(models["alg41"].config, exact=True), models["alg41"].image_size,
                         models["alg41"].calibration, models["alg41"].geometry)
    a, b = [], []
    for k, (dets, _, size, _) in enumerate(frames[:cfg.exact_frames]):
        a += [d.score for d in plain[k]]
        b += [d.score for d in exact.infer(dets, size, seed=cfg.context.seed + k).detections]
    a_, b_ = np.asarray(a), np.asarray(b)
    corr = float(np.corrcoef(a_, b_)[0, 1]) if len(a_) > 1 and a_.std() > 0 and b_.std() > 0 else 1.0
    # What a perfect re-weighting could reach: drop the detector's context-inconsistent false positives,
    # or all its false positives and duplicates (the detector's own records say which they are).
    bounds = {}
    if all(f[3] is not None for f in frames):
        for name, drop in (("without_context_false_positives", {"fp_context"}),
                           ("without_any_false_positive_or_duplicate", {"fp_context", "fp", "duplicate"})):
            kept = [[d for d, q in zip(f[0], f[3]) if q not in drop] for f in frames]
            bounds[name] = _gain(ap_raw, _aps(kept, gts, classes, cfg.iou))
    matched = [[d for d, y in zip(f[0], match_detections(f[0], f[1], cfg.iou)) if y != 0] for f in frames]
    ceiling = _gain(ap_raw, _aps(matched, gts, classes, cfg.iou))
    refinement = _refinement(models["alg41"], frames, plain, gts, classes, ap_raw, cfg) \
        if cfg.context.refine_boxes else None
    temporal = None
    if cfg.track.enabled:
        sup = context_track_support(test_dir, raw, cfg.track)
        rows = {"raw": ap_raw, "context": trees["alg41"]["ap_context"],
                "track": _aps(with_support(raw, sup, cfg.track.weight), gts, classes, cfg.iou),
                # the whole output, as the context row: the added boxes kept as they are (no track support)
                "context_track": _aps(with_support(rescored["alg41"], sup, cfg.track.weight), gts, classes,
                                      cfg.iou)}
        temporal = {"ap": rows, "mean_ap_gain": {k: _gain(ap_raw, v) for k, v in rows.items() if k != "raw"},
                    "offline": cfg.track.offline,
                    "tracked_detections": int(sum(int((s != 0.5).sum()) for s in sup))}
    metrics = {
        "ap_raw": ap_raw, "ap_context": trees["alg41"]["ap_context"], "mean_ap_gain": trees["alg41"]["mean_ap_gain"],
        "tree": trees, "ms_per_frame": round(1000.0 * float(np.mean(times)), 3) if times else 0.0,
        "nbp_vs_exact": round(corr, 6),
        "nbp_vs_exact_detail": {"frames": min(cfg.exact_frames, len(frames)), "detections": len(a),
                                "score_correlation": round(corr, 6),
                                "mean_abs_score_difference": round(float(np.mean(np.abs(a_ - b_))), 6) if a else 0.0},
        "oracle_mean_ap_gain": bounds, "ceiling_mean_ap_gain": ceiling, "refinement": refinement,
        "splits": splits,
        "proposals": proposals,
        "errors": {"raw": error_analysis(raw, gts, classes, cfg.iou),
                   "context_detections": error_analysis(plain, gts, classes, cfg.iou),
                   "context": error_analysis(rescored["alg41"], gts, classes, cfg.iou)},
        "source": cfg.source,
        "calibration": {c: [round(x, 4) for x in v] for c, v in models["alg41"].calibration.items()}
        if uncal is not None else None,
        "context_guard": dict(models["alg41"].context_guard) if uncal is not None else None,
        "evidence": {step: {c: e.to_dict() for c, e in sorted(ev.items())}
                     for step, ev in models["alg41"].evidence.items()},
        "uncalibrated": uncalibrated, "temporal_context": temporal, "frames": len(frames), "detections": int(sum(len(d) for d in raw)),
        "detections_per_frame": round(float(np.mean([len(d) for d in raw])), 2),
        "unknown_categories": sorted(unknown), "train": str(train_dir), "test": str(test_dir),
        "config": cfg.to_dict()}
    if json_path:
        atomic_write_bytes(json_path, (json.dumps(metrics, indent=1) + "\n").encode())
    return metrics
