"""Evaluation of the ADAS pipeline against the street simulator's ground truth (when the sequence has it).

* ``grid``: the fused grid of each frame (vehicle frame) placed in the world by the GT vehicle pose
  (``poses.tum``) and compared with the frame's GT occupancy (``occupancy_gt.npz`` ``frames``): over the
  *decided* cells (observed, probability >= 1 - free_threshold: occupied, <= free_threshold: free, the
  defaults of the pipeline's thresholds, 0.3 / 0.7) inside the GT grid: ``agreement`` (fraction labelled as
  the GT), ``free_accuracy`` (decided-free cells that are GT free), ``occupied_precision`` (decided-occupied
  cells with a GT occupied cell within one cell: footprints vs laser hits on their surface), ``decided``.
* ``detection``: AP at IoU ``iou`` (VOC all-point) of the raw detections, of the context stage's output
  (``ap_context``: re-weighted, boxes refined when the model has a box model) and of the final (context,
  then free-space suppressed) ones per context class and their means; GT boxes as
  ``holoscene eval context`` builds them (tiny or heavily occluded ones are don't-care).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["evaluate_adas"]


def _dilate1(mask: np.ndarray) -> np.ndarray:
    out = mask.copy()
    out[1:] |= mask[:-1]
    out[:-1] |= mask[1:]
    out[:, 1:] |= mask[:, :-1]
    out[:, :-1] |= mask[:, 1:]
    return out


def _grid_counts(p, observed, T_world_base, res, origin, gt, free_threshold) -> np.ndarray:
    """[decided, agree, free, free_ok, occ, occ_ok] of one frame."""
    H, W = p.shape
    ix, iy = np.meshgrid(np.arange(W), np.arange(H))
    xy = np.stack([origin[0] + (ix + 0.5) * res, origin[1] + (iy + 0.5) * res], axis=-1)
    R, t = T_world_base[:2, :2], T_world_base[:2, 3]
    w = xy @ R.T + t
    gi = np.floor((w[..., 1] - gt["origin"][1]) / gt["res"]).astype(np.int64)
    gj = np.floor((w[..., 0] - gt["origin"][0]) / gt["res"]).astype(np.int64)
    GH, GW = gt["occ"].shape
    inside = (gi >= 0) & (gi < GH) & (gj >= 0) & (gj < GW)
    occ = observed & (p >= 1.0 - free_threshold) & inside
    free = observed & (p <= free_threshold) & inside
    gi_c, gj_c = np.clip(gi, 0, GH - 1), np.clip(gj, 0, GW - 1)
    g = gt["occ"][gi_c, gj_c]
    g_near = gt["near"][gi_c, gj_c]
    return np.array([occ.sum() + free.sum(), (occ & g).sum() + (free & ~g).sum(), free.sum(), (free & ~g).sum(),
                     occ.sum(), (occ & g_near).sum()], dtype=np.int64)


def evaluate_adas(seq: Path, frames: list[dict], iou: float, free_threshold: float = 0.3) -> dict:
    """``frames``: per frame a dict of ``raw``/``context``/``final`` detections, ``labels`` (or None), the fused grid's
    ``p`` (probabilities), ``observed`` mask, ``res`` and ``origin`` (vehicle frame)."""
    from ..context.scenes import STREET_CLASS_MAP
    from ..detect.evaluate import evaluate_detections
    from ..io.tum import read_tum
    from ..sim.detector import DetectorConfig
    from .eval_context import _context_gt

    out: dict = {}
    gt_path, pose_path = seq / "occupancy_gt.npz", seq / "poses.tum"
    if gt_path.exists() and pose_path.exists():
        z = np.load(gt_path)
        _, poses = read_tum(pose_path)
        counts = np.zeros(6, np.int64)
        for k, f in enumerate(frames):
            if k >= len(z["frames"]) or k >= len(poses):
                break
            occ = z["frames"][k] > 0
            gt = {"occ": occ, "near": _dilate1(occ), "res": float(z["resolution"]), "origin": z["origin"]}
            counts += _grid_counts(f["p"], f["observed"], poses[k], f["res"], f["origin"], gt, free_threshold)
        dec, agree, fr, fr_ok, oc, oc_ok = (int(c) for c in counts)
        out["grid"] = {"decided": dec, "agreement": round(agree / dec, 4) if dec else None,
                       "free_accuracy": round(fr_ok / fr, 4) if fr else None,
                       "occupied_precision": round(oc_ok / oc, 4) if oc else None}
    labelled = [f for f in frames if f["labels"] is not None]
    if labelled and len(labelled) == len(frames):
        gts = [_context_gt(f["labels"], DetectorConfig(), 2.0) for f in frames]
        classes = sorted(set(STREET_CLASS_MAP.values()))
        stages = ("raw", "context", "final")
        det: dict = {f"ap_{s}": {} for s in stages}
        for c in classes:
            if not any(g.category == c and not g.ignore for gg in gts for g in gg):
                continue
            for s in stages:
                det[f"ap_{s}"][c] = round(evaluate_detections([f[s] for f in frames], gts, c, iou).ap, 4)
        if det["ap_raw"]:
            for s in stages:
                det[f"mean_ap_{s}"] = round(float(np.mean(list(det[f"ap_{s}"].values()))), 4)
        out["detection"] = det
    return out
