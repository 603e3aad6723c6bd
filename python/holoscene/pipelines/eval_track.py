"""Tracking evaluation on a simulated street sequence (``holoscene eval track SEQ_DIR --json M.json``).

The street tracker (:func:`~holoscene.pipelines.track_street.run_track_street`) and a peer, norfair (PyPI), get
the same detections in the same run. norfair tracks the image boxes (its IoU distance, the usual way to use
it), with the same birth and death counts and the classes merged into the tracker's class groups. Both report
the tracks detected in the frame with the box of that detection, and are scored the same way against the
simulator's GT tracks (the label files' object ids, visible-part boxes of cars, vans, trucks and pedestrians;
boxes shorter than ``min_height`` px, more occluded than ``max_occlusion`` or more truncated than
``max_truncation`` are ignored): CLEAR-MOT, IDF1 and HOTA (:mod:`holoscene.track.metrics`).

Velocity error: for every track older than ``velocity_min_age`` seconds matched (IoU >= ``iou``) to a GT
object, the norm of the difference between its velocity and the object's (central differences of the GT box
centres), both expressed in the current vehicle frame (so the slow heading drift of wheel odometry, which
rotates the whole odometry frame, is not counted as an error of the tracker); also split at 30 m from the
vehicle, as the stereo depth error grows with the square of the range (about 15 % at 60 m for the simulator's
rig), and so does the bias of the first positions of a far track; and split into moving and static GT objects
(``moving_speed``), as a parked car's visible surface slides along it while the vehicle passes.

Track support (temporal context): the detection AP (IoU ``iou``, VOC, the same GT with the same ignore
rules) of the raw detector scores and of the scores fused with each detection's offline track support.

Moving cells (DATMO): the share of the laser cells flagged as appeared that lie on a moving object's GT
footprint (``occupancy_gt.npz``: the frame's grid minus the static one, dilated by two cells), and the share
of moving-cell clusters associated with a track.

The metrics JSON::

    {"holoscene": {"mota", "motp", "idf1", "hota", "id_switches", ...}, "norfair": {...},
     "norfair_detected": {...} (norfair reporting like holoscene: detected tracks, detection boxes),
     "velocity_error": {"mean", "median", "p90", "count", "min_age", "within_30m": {...}, "beyond_30m": {...},
                        "moving": {...}, "static": {...}}, "ms_per_frame": {"holoscene", "holoscene_cpu", "norfair"},
     "datmo": {"precision", "flagged_cells", "clusters", "clusters_with_track"},
     "track_support": {"vehicle": {"ap_raw", "ap_with_support", "num_gt"}, "pedestrian": {...}},
     "frames", "sequence", "config"}
"""
from __future__ import annotations

import json
import math
import os
import time
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from scipy.optimize import linear_sum_assignment

from ..config import Config, option
from ..io.atomic import atomic_write_bytes
from ..track.metrics import FrameBoxes, iou_matrix, tracking_metrics
from ..track.support import fuse_support, track_support
from .track_street import STREET_CLASSES, TrackRun, TrackStreetConfig, run_track_street

__all__ = ["EvalTrackConfig", "run_eval_track", "street_gt_tracks", "run_norfair"]


@dataclass
class EvalTrackConfig(Config):
    """Settings of :func:`run_eval_track`."""

    track: TrackStreetConfig = field(default_factory=lambda: TrackStreetConfig(overlays=False))
    iou: float = option(0.5, gt=0, le=1, doc="IoU of a correct track box")
    min_height: float = option(20.0, ge=0, doc="GT boxes shorter than this (px) are ignored")
    max_occlusion: float = option(0.6, ge=0, le=1, doc="GT boxes more occluded than this are ignored")
    max_truncation: float = option(0.5, ge=0, le=1, doc="GT boxes more truncated than this are ignored")
    velocity_min_age: float = option(1.0, ge=0, doc="velocity error of tracks older than this (s)")
    moving_speed: float = option(0.5, ge=0, doc="GT objects at least this fast (m/s) count as moving in the "
                                                "velocity error's moving / static split")
    norfair_distance_threshold: float = option(0.7, gt=0, le=1, doc="norfair: largest 1 - IoU of a match")
    peer: bool = option(True, doc="also run norfair (the peer)")
    norfair_report: Literal["all", "detected"] = option(
        "all", doc="norfair's output: every initialised track with its estimate (its usual use), or the tracks "
                   "detected in the frame with the detection's box")


def street_gt_tracks(labels: dict, cfg: EvalTrackConfig) -> tuple[FrameBoxes, np.ndarray]:
    """GT boxes (ids = object ids) and the ignored boxes of one label file."""
    ids, boxes, ignored = [], [], []
    for o in labels.get("objects", []):
        if o.get("class") not in STREET_CLASSES or o.get("box_visible") is None:
            continue
        b = [float(v) for v in o["box_visible"]]
        if (b[3] - b[1] < cfg.min_height or float(o.get("occluded", 0)) > cfg.max_occlusion
                or float(o.get("truncated", 0)) > cfg.max_truncation):
            ignored.append(b)
        else:
            ids.append(int(o["id"]))
            boxes.append(b)
    return FrameBoxes(np.array(ids, np.int64), np.array(boxes).reshape(-1, 4)), np.array(ignored).reshape(-1, 4)


def run_norfair(run: TrackRun, cfg: EvalTrackConfig) -> tuple[list[FrameBoxes], list[float]]:
    """norfair on the detections of ``run`` (module docstring); per frame its tracks and its time (ms)."""
    try:
        import norfair
    except ImportError:
        raise OSError("eval track: the peer norfair is not installed (pip install norfair --no-deps; "
                      "or set peer: false)") from None
    tc = run.sequence.cfg.tracker
    keep = set(tc.categories)
    tracker = norfair.Tracker(distance_function="iou", distance_threshold=cfg.norfair_distance_threshold,
                              hit_counter_max=tc.max_misses, initialization_delay=tc.birth_hits - 1)
    out, ms = [], []
    for dets in run.detections:
        nd = [norfair.Detection(np.array([[d.box[0], d.box[1]], [d.box[2], d.box[3]]]), scores=np.array([d.score] * 2),
                                label=tc.class_groups.get(d.category, d.category))
              for d in dets if (not keep or d.category in keep) and d.score >= tc.min_score]
        t0 = time.perf_counter()
        objs = tracker.update(detections=nd)   # norfair counts frames, not seconds (the sequence is at a fixed rate)
        ms.append(1000.0 * (time.perf_counter() - t0))
        this = {id(d) for d in nd}
        ids, boxes = [], []
        for o in objs:
            if cfg.norfair_report == "all":
                p = o.estimate
            elif o.last_detection is not None and id(o.last_detection) in this:
                p = o.last_detection.points
            else:
                continue
            if not np.isfinite(p).all() or p[1, 0] <= p[0, 0] or p[1, 1] <= p[0, 1]:
                continue
            ids.append(int(o.id))
            boxes.append([p[0, 0], p[0, 1], p[1, 0], p[1, 1]])
        out.append(FrameBoxes(np.array(ids, np.int64), np.array(boxes).reshape(-1, 4)))
    return out, ms


def _gt_velocities(run: TrackRun) -> list[dict]:
    """Per frame: object id -> GT velocity (vx, vy) in the world frame (central differences)."""
    seq = run.sequence
    centres = [{b["id"]: np.array(b["center_world"][:2]) for b in seq.labels(k).get("boxes_3d", [])}
               for k in range(len(seq.names))]
    t = seq.timestamps
    out = []
    for k in range(len(centres)):
        a, b = max(k - 1, 0), min(k + 1, len(centres) - 1)
        v = {}
        if b > a:
            for oid, c in centres[k].items():
                if oid in centres[a] and oid in centres[b]:
                    v[oid] = (centres[b][oid] - centres[a][oid]) / (t[b] - t[a])
        out.append(v)
    return out


def _velocity_error(run: TrackRun, gt: list[FrameBoxes], cfg: EvalTrackConfig) -> dict:
    from ..io.tum import read_tum

    _, T_gt = read_tum(run.sequence.dir / "poses.tum")
    vel = _gt_velocities(run)
    errs, ranges, speeds = [], [], []
    for k, (ft, g) in enumerate(zip(run.frames, gt)):
        old = [t for t in ft.tracks if t.age > cfg.velocity_min_age]
        if not old or not len(g.ids):
            continue
        sim = iou_matrix(g.boxes, np.array([t.box for t in old]))
        rows, cols = linear_sum_assignment(-sim)
        R_est = run.sequence.poses[k][:2, :2]
        R_gt = T_gt[k][:2, :2]
        for r, c in zip(rows, cols):
            oid = int(g.ids[r])
            if sim[r, c] < cfg.iou or oid not in vel[k]:
                continue
            v_est = R_est.T @ np.array(old[c].velocity)
            v_gt = R_gt.T @ vel[k][oid]
            errs.append(float(np.linalg.norm(v_est - v_gt)))
            speeds.append(float(np.linalg.norm(v_gt)))
            ranges.append(float(np.hypot(*(np.array(old[c].position) - run.sequence.poses[k][:2, 3]))))
    e, r, sp = np.array(errs), np.array(ranges), np.array(speeds)

    def summary(x: np.ndarray) -> dict:
        if not len(x):
            return {"mean": None, "median": None, "p90": None, "count": 0}
        return {"mean": round(float(x.mean()), 4), "median": round(float(np.median(x)), 4),
                "p90": round(float(np.quantile(x, 0.9)), 4), "count": int(len(x))}

    out = summary(e)
    out["min_age"] = cfg.velocity_min_age
    out["within_30m"] = summary(e[r < 30.0]) if len(e) else summary(e)
    out["beyond_30m"] = summary(e[r >= 30.0]) if len(e) else summary(e)
    out["moving"] = summary(e[sp >= cfg.moving_speed]) if len(e) else summary(e)
    out["static"] = summary(e[sp < cfg.moving_speed]) if len(e) else summary(e)
    return out


def _datmo_metrics(run: TrackRun) -> dict | None:
    """Flagged moving cells that lie on a moving object's GT footprint (dilated by two cells), and the share of
    moving-cell clusters given to a track."""
    from scipy import ndimage

    p = run.sequence.dir / "occupancy_gt.npz"
    if not run.datmo or not p.is_file():
        return None
    gt = np.load(p)
    res, org = float(gt["resolution"]), np.asarray(gt["origin"], np.float64)
    static = gt["static"].astype(bool)
    g = run.moving_cells.static
    on = flagged = clusters = tracked = 0
    for k, f in enumerate(run.datmo):
        moving = ndimage.binary_dilation(gt["frames"][k].astype(bool) & ~static, iterations=2)
        rows, cols = np.nonzero(f.appeared)
        ij = np.floor((g.cell_to_world(np.stack([cols, rows], 1)) - org) / res).astype(np.int64)
        inside = (ij >= 0).all(1) & (ij[:, 0] < moving.shape[1]) & (ij[:, 1] < moving.shape[0])
        on += int(moving[ij[inside, 1], ij[inside, 0]].sum())
        flagged += len(rows)
        clusters += sum(1 for c in f.clusters if c.appeared)
        tracked += sum(1 for c in f.clusters if c.appeared and c.track_id >= 0)
    return {"precision": round(on / flagged, 4) if flagged else None, "flagged_cells": flagged,
            "clusters": clusters, "clusters_with_track": round(tracked / clusters, 4) if clusters else None}


def _support_ablation(run: TrackRun, cfg: EvalTrackConfig) -> dict:
    """Detection AP (IoU ``iou``) of the frame detections with their raw scores and with the scores fused with
    their track support (:func:`holoscene.track.support.fuse_support`), per class group."""
    import dataclasses

    from ..detect.evaluate import evaluate_detections
    from .eval_detect import street_ground_truth

    groups = {"car": "vehicle", "van": "vehicle", "truck": "vehicle", "pedestrian": "pedestrian"}
    sup = track_support(run.frames, run.sequence.cfg.tracker.birth_hits)
    raw, fused, gts = [], [], []
    for k, (dets, s) in enumerate(zip(run.detections, sup)):
        d = [dataclasses.replace(x, category=groups.get(x.category, x.category)) for x in dets]
        raw.append(d)
        fused.append([dataclasses.replace(x, score=fuse_support(x.score, v)) for x, v in zip(d, s)])
        gts.append(street_ground_truth(run.sequence.labels(k), cfg.min_height, cfg.max_occlusion, cfg.min_height))
    out = {}
    for cls in ("vehicle", "pedestrian"):
        a = evaluate_detections(raw, gts, cls, cfg.iou)
        b = evaluate_detections(fused, gts, cls, cfg.iou)
        if a.num_gt:
            out[cls] = {"ap_raw": round(a.ap, 4), "ap_with_support": round(b.ap, 4), "num_gt": a.num_gt}
    return out


def _rounded(m: dict) -> dict:
    return {k: (round(float(v), 4) if isinstance(v, (float, np.floating)) and math.isfinite(v) else
                (None if isinstance(v, (float, np.floating)) else v)) for k, v in m.items()}


def run_eval_track(seq_dir: str | os.PathLike, json_path: str | os.PathLike | None = None,
                   config: EvalTrackConfig | None = None, progress: bool = False) -> dict:
    """Evaluate the tracker (and norfair) on ``seq_dir``; returns the metrics and writes them to ``json_path``."""
    cfg = (config or EvalTrackConfig()).validate()
    run = run_track_street(seq_dir, None, cfg.track, progress=progress)
    seq = run.sequence
    gt, ign = zip(*(street_gt_tracks(seq.labels(k), cfg) for k in range(len(seq.names))))
    gt, ign = list(gt), list(ign)
    hyp = [FrameBoxes(np.array([t.id for t in f.tracks], np.int64), np.array([t.box for t in f.tracks]).reshape(-1, 4))
           for f in run.frames]
    metrics = {"sequence": str(seq.dir), "frames": len(seq.names),
               "holoscene": _rounded(tracking_metrics(gt, hyp, ign, cfg.iou)),
               "velocity_error": _velocity_error(run, gt, cfg),
               "ms_per_frame": {"holoscene": round(float(np.mean(run.ms_tracker)), 4),
                                "holoscene_cpu": round(float(np.mean(run.cpu_ms_tracker)), 4)},
               "detections_without_depth": run.invalid_depth, "datmo": _datmo_metrics(run),
               "track_support": _support_ablation(run, cfg)}
    if cfg.peer:
        nf, ms = run_norfair(run, cfg)
        metrics["norfair"] = _rounded(tracking_metrics(gt, nf, ign, cfg.iou))
        metrics["ms_per_frame"]["norfair"] = round(float(np.mean(ms)), 4)
        other = "detected" if cfg.norfair_report == "all" else "all"
        nf2, _ = run_norfair(run, cfg.updated({"norfair_report": other}))
        metrics[f"norfair_{other}"] = _rounded(tracking_metrics(gt, nf2, ign, cfg.iou))
    metrics["config"] = cfg.to_dict()
    if json_path is not None:
        atomic_write_bytes(json_path, (json.dumps(metrics, indent=1) + "\n").encode("utf-8"))
    return metrics
