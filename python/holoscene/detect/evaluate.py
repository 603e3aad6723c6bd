"""Detection metrics: PASCAL VOC average precision at an IoU threshold.

Per class, over all images: detections are sorted by score (highest first; ties keep their input order) and
matched greedily to the unmatched ground-truth box of the same image with the highest IoU >= ``iou``; a
detection that finds none is a false positive (so a duplicate of a matched box is one too). Ground-truth boxes
flagged ``ignore`` (e.g. heavily occluded or tiny objects) neither count as misses nor make a detection that
matches them a false positive. Precision and recall follow the ranked list; AP is the VOC 2010+ "all-point"
interpolation: the area under the precision envelope (precision made monotonically non-increasing from the right)
at every recall step. ``precision`` and ``recall`` in the summary are those of the whole list (all detections
kept).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterable, Sequence

import numpy as np

from .detection import Detection

__all__ = ["GroundTruthBox", "ClassMetrics", "iou_matrix", "average_precision", "evaluate_detections"]


@dataclass
class GroundTruthBox:
    """One ground-truth box; ``ignore`` boxes neither count as misses nor make a detection false."""
    category: str
    box: tuple[float, float, float, float]
    ignore: bool = False


@dataclass
class ClassMetrics:
    """Average precision, precision and recall of one class at the IoU threshold."""
    ap: float
    precision: float
    recall: float
    num_gt: int
    num_detections: int
    #: the ranked list's precision and recall after each detection (the curve AP integrates; plots)
    precision_curve: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False, compare=False)
    recall_curve: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False, compare=False)

    def to_dict(self) -> dict:
        """The metrics as JSON-ready numbers (rounded to 1e-6)."""
        return {"ap": round(self.ap, 6), "precision": round(self.precision, 6), "recall": round(self.recall, 6),
                "num_gt": self.num_gt, "num_detections": self.num_detections}


def iou_matrix(a, b) -> np.ndarray:
    """(len(a), len(b)) IoU of boxes [x0, y0, x1, y1] (x1/y1 exclusive)."""
    A = np.asarray(a, np.float64).reshape(-1, 4)
    B = np.asarray(b, np.float64).reshape(-1, 4)
    ix = np.clip(np.minimum(A[:, None, 2], B[None, :, 2]) - np.maximum(A[:, None, 0], B[None, :, 0]), 0, None)
    iy = np.clip(np.minimum(A[:, None, 3], B[None, :, 3]) - np.maximum(A[:, None, 1], B[None, :, 1]), 0, None)
    inter = ix * iy
    area_a = (A[:, 2] - A[:, 0]) * (A[:, 3] - A[:, 1])
    area_b = (B[:, 2] - B[:, 0]) * (B[:, 3] - B[:, 1])
    union = area_a[:, None] + area_b[None, :] - inter
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(union > 0, inter / union, 0.0)


def average_precision(precision: np.ndarray, recall: np.ndarray) -> float:
    """VOC all-point AP of a ranked list's precision/recall curve."""
    if len(recall) == 0:
        return 0.0
    r = np.concatenate([[0.0], np.asarray(recall, np.float64), [1.0]])
    p = np.concatenate([[0.0], np.asarray(precision, np.float64), [0.0]])
    p = np.maximum.accumulate(p[::-1])[::-1]  # precision envelope
    steps = np.nonzero(r[1:] != r[:-1])[0]
    return float(np.sum((r[steps + 1] - r[steps]) * p[steps + 1]))


def evaluate_detections(detections: Sequence[Iterable[Detection]], ground_truth: Sequence[Iterable[GroundTruthBox]],
                        category: str, iou: float = 0.5) -> ClassMetrics:
    """Metrics of ``category`` over images: ``detections[i]`` and ``ground_truth[i]`` belong to image i."""
    if len(detections) != len(ground_truth):
        raise ValueError(f"detections and ground_truth must list the same images, got {len(detections)} and "
                         f"{len(ground_truth)}")
    if not 0.0 < iou <= 1.0:
        raise ValueError(f"iou must be in (0, 1], got {iou}")
    ranked = []  # (score, order, image, box)
    gts, ignored, used = [], [], []
    num_gt = 0
    for i, (dets, gt) in enumerate(zip(detections, ground_truth)):
        g = [x for x in gt if x.category == category]
        gts.append(np.array([x.box for x in g], np.float64).reshape(-1, 4))
        ignored.append(np.array([x.ignore for x in g], bool))
        used.append(np.zeros(len(g), bool))
        num_gt += int((~ignored[-1]).sum())
        for d in dets:
            if d.category == category:
                ranked.append((-d.score, len(ranked), i, d.box))
    ranked.sort(key=lambda t: (t[0], t[1]))
    tp = np.zeros(len(ranked))
    fp = np.zeros(len(ranked))
    keep = np.ones(len(ranked), bool)
    for k, (_, _, i, box) in enumerate(ranked):
        if len(gts[i]) == 0:
            fp[k] = 1
            continue
        ious = iou_matrix([box], gts[i])[0]
        free = np.where(used[i], -1.0, ious)
        j = int(np.argmax(free))
        if free[j] >= iou:
            if ignored[i][j]:
                keep[k] = False  # matched a "don't care" box: neither a hit nor a false alarm
            else:
                tp[k] = 1
            used[i][j] = True
        elif ious.max() >= iou and ignored[i][int(np.argmax(ious))]:
            keep[k] = False
        else:
            fp[k] = 1
    tp, fp = tp[keep], fp[keep]
    ctp, cfp = np.cumsum(tp), np.cumsum(fp)
    recall = ctp / num_gt if num_gt else np.zeros_like(ctp)
    precision = ctp / np.maximum(ctp + cfp, 1e-12)
    ap = average_precision(precision, recall) if num_gt else 0.0
    return ClassMetrics(ap=ap, precision=float(precision[-1]) if len(precision) else 0.0,
                        recall=float(recall[-1]) if len(recall) else 0.0, num_gt=num_gt,
                        num_detections=int(keep.sum()), precision_curve=precision, recall_curve=recall)
