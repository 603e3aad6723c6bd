"""Where the AP points of ``holoscene eval context`` are: per class, of one set of per-frame detections, the AP
as ranked, the AP of the same boxes perfectly ranked (every correct box above every wrong one: the ranking
ceiling), the recall ceiling (the fraction of labelled boxes some detection of the class overlaps at IoU
``iou``: no ranking can reach more), and the localisation misses (labelled boxes whose best detection of the
class overlaps them by IoU ``loose`` to ``iou``: a better box would find them) beside the plain misses (no
detection of the class at IoU ``loose``). Tells whether more gain is in the scores, the boxes or the recall.
"""
from __future__ import annotations

import dataclasses
from typing import Sequence

import numpy as np

from ..context.calibration import match_detections
from ..detect.detection import Detection
from ..detect.evaluate import GroundTruthBox, evaluate_detections, iou_matrix

__all__ = ["error_analysis"]


def _perfectly_ranked(frames: Sequence[Sequence[Detection]], gts, iou: float) -> list[list[Detection]]:
    """The same boxes, each scored (1 + its score) / 2 when the matching calls it correct (or don't care), else
    its score / 2: correct boxes first, the order within each group kept."""
    out = []
    for dets, g in zip(frames, gts):
        y = match_detections(dets, g, iou)
        out.append([dataclasses.replace(d, score=0.5 * (float(d.score) + (1.0 if v != 0 else 0.0)))
                    for d, v in zip(dets, y)])
    return out


def error_analysis(frames: Sequence[Sequence[Detection]], gts: Sequence[Sequence[GroundTruthBox]],
                   classes: Sequence[str], iou: float = 0.5, loose: float = 0.3) -> dict[str, dict]:
    """Per class {"ap", "ap_ranked", "recall_ceiling", "localisation_misses", "misses", "labelled"} (module
    doc; APs and the ceiling in [0, 1], the misses as counts of labelled, not ignored, boxes)."""
    if not 0.0 < loose < iou <= 1.0:
        raise ValueError(f"loose, iou: need 0 < loose < iou <= 1, got {loose}, {iou}")
    if len(frames) != len(gts):
        raise ValueError(f"gts: {len(gts)} frames for {len(frames)} detection frames")
    ranked = _perfectly_ranked(frames, gts, iou)
    out = {}
    for c in classes:
        n = found = loc = miss = 0
        for dets, g in zip(frames, gts):
            G = np.array([b.box for b in g if b.category == c and not b.ignore], np.float64).reshape(-1, 4)
            D = np.array([d.box for d in dets if d.category == c], np.float64).reshape(-1, 4)
            best = iou_matrix(G, D).max(axis=1) if len(G) and len(D) else np.zeros(len(G))
            n += len(G)
            found += int((best >= iou).sum())
            loc += int(((best >= loose) & (best < iou)).sum())
            miss += int((best < loose).sum())
        out[c] = {"ap": round(evaluate_detections(frames, gts, c, iou).ap, 6),
                  "ap_ranked": round(evaluate_detections(ranked, gts, c, iou).ap, 6),
                  "recall_ceiling": round(found / n, 6) if n else 0.0,
                  "localisation_misses": loc, "misses": miss, "labelled": n}
    return out
