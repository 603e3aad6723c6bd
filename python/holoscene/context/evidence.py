"""How well the held-back frames of the training street show that a step helps a class: the paired frame
jackknife of the class's AP gain, and the rule that keeps a step only when the evidence bounds its loss.

Why: a step (the context terms of a score model, a box refinement) is learned per class on one training
street and checked on its own held-back frames. The AP gain measured there is a sample: for a class with few
labelled boxes, one box moves it by several points, so a held-back gain of +3 can come with a loss on the next
street. The rule therefore looks at the gain's lower confidence bound, not its sign:

    keep the step  <=>  gain > 0  and  LCB = gain - Z SE >= -TOLERANCE,

where SE is the gain's delete-a-block jackknife standard error (the held-back frames in contiguous blocks of
BLOCK, because one object is seen in consecutive frames; each block left out in turn, the same frames for the
ranking with and without the step: paired), Z the one-sided 95 % normal quantile, and TOLERANCE the issue's
own: a class may lose at most 1 AP point. The jackknife and not a bootstrap: a gain that rests on one box is
0 whenever that box's frame (or the false positive it overtook) is left out, so the jackknife's spread is as
large as the gain itself, while a bootstrap's resamples never show a loss and, centred on their own mean,
give such a gain a bound above 0. A class with thin evidence thus gets a wide bound and is left as the
detector gave it; a well-evidenced gain, even a small one, has a narrow bound and is kept. Nothing here is
fitted to data: ALPHA is the usual one-sided 5 %, TOLERANCE the issue's, BLOCK two frames.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from statistics import NormalDist
from typing import Sequence

import numpy as np

from ..detect.detection import Detection
from ..detect.evaluate import GroundTruthBox

__all__ = ["Evidence", "ap_gain_evidence", "weighted_ap", "ALPHA", "Z", "TOLERANCE", "BLOCK"]

#: one-sided level of the lower confidence bound, and its standard normal quantile
ALPHA = 0.05
Z = float(NormalDist().inv_cdf(1.0 - ALPHA))
#: the largest AP loss (points) a class may take from the context (the issue's no-loss condition)
TOLERANCE = 1.0
#: consecutive frames left out together (an object stays in view for several frames)
BLOCK = 2


@dataclass(frozen=True)
class Evidence:
    """A step's held-back AP gain for one class (points), its lower confidence bound, and the class's
    labelled (not ignored) boxes on the held-back frames."""

    gain: float
    lcb: float
    labelled: int

    @property
    def keep(self) -> bool:
        """The rule of the module doc: a positive gain whose bound stays within the tolerated loss."""
        return self.gain > 0.0 and self.lcb >= -TOLERANCE

    def to_dict(self) -> dict:
        """The JSON form written to the metrics' ``evidence`` block (rounded to 3 decimals)."""
        return {"gain": round(self.gain, 3), "lcb": round(self.lcb, 3), "labelled": self.labelled,
                "keep": self.keep}


def _outcomes(frames, gts, category: str, iou: float):
    """Per detection of ``category`` over the frames: score, 1 correct / 0 wrong, frame index (don't-care
    detections left out), and per frame its labelled boxes of the class."""
    from .calibration import match_detections

    s, y, f = [], [], []
    npos = np.zeros(len(frames))
    for k, (dets, g) in enumerate(zip(frames, gts)):
        dets, g = list(dets), list(g)
        npos[k] = sum(1 for b in g if b.category == category and not b.ignore)
        lab = match_detections(dets, g, iou)
        for d, v in zip(dets, lab):
            if d.category == category and v >= 0:
                s.append(d.score)
                y.append(float(v))
                f.append(k)
    order = np.argsort(-np.asarray(s, np.float64), kind="stable")
    return np.asarray(y, np.float64)[order], np.asarray(f, np.int64)[order], npos


def weighted_ap(correct: np.ndarray, frame: np.ndarray, npos: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """VOC all-point AP (as :func:`holoscene.detect.evaluate.average_precision`) of a ranked list of
    detections (``correct`` 1/0 in rank order, ``frame`` their frame index) under per-frame weights
    ``weights`` (B, n_frames): a frame drawn twice counts its detections and labelled boxes twice. (B,) APs."""
    w = np.asarray(weights, np.float64).reshape(-1, len(npos))
    total = w @ npos
    if not len(correct):
        return np.zeros(len(w))
    wd = w[:, frame]                                            # (B, n) each detection its frame's weight
    ctp = np.cumsum(wd * correct, axis=1)
    cfp = np.cumsum(wd * (1.0 - correct), axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        rec = np.where(total[:, None] > 0, ctp / total[:, None], 0.0)
        prec = np.where(ctp + cfp > 0, ctp / np.maximum(ctp + cfp, 1e-12), 0.0)
    env = np.maximum.accumulate(prec[:, ::-1], axis=1)[:, ::-1]
    steps = np.diff(np.concatenate([np.zeros((len(w), 1)), rec], axis=1), axis=1)
    return np.where(total > 0, np.sum(steps * env, axis=1), 0.0)


def _jackknife_weights(n: int, block: int) -> np.ndarray:
    """(m, n) frame weights: all frames but the j-th block of ``block`` consecutive ones, for each of the m
    blocks."""
    blocks = np.arange(n) // block
    return (blocks[None, :] != np.arange(blocks[-1] + 1)[:, None]).astype(np.float64)


def ap_gain_evidence(with_step: Sequence[Sequence[Detection]], without_step: Sequence[Sequence[Detection]],
                     ground_truth: Sequence[Sequence[GroundTruthBox]], category: str, iou: float = 0.5,
                     block: int = BLOCK) -> Evidence:
    """The held-back AP gain (points) of ``category`` from the detections ``without_step`` to ``with_step``
    (the same frames, each ranked by its own scores) and its paired delete-a-block jackknife bound (module doc)."""
    if not (len(with_step) == len(without_step) == len(ground_truth)):
        raise ValueError(f"with_step, without_step and ground_truth must list the same frames, got "
                         f"{len(with_step)}, {len(without_step)} and {len(ground_truth)}")
    if block < 1:
        raise ValueError(f"block must be >= 1, got {block}")
    n = len(ground_truth)
    a = _outcomes(with_step, ground_truth, category, iou)
    b = _outcomes(without_step, ground_truth, category, iou)
    labelled = int(a[2].sum())
    if n == 0 or labelled == 0:
        return Evidence(0.0, 0.0, labelled)
    one = np.ones((1, n))
    gain = float(weighted_ap(*a, one)[0] - weighted_ap(*b, one)[0])
    w = _jackknife_weights(n, block)
    if len(w) < 2:
        return Evidence(100.0 * gain, -100.0, labelled)  # one block: no spread to measure; the worst loss
    loo = weighted_ap(*a, w) - weighted_ap(*b, w)
    se = math.sqrt((len(w) - 1) / len(w) * float(np.sum((loo - loo.mean()) ** 2)))
    return Evidence(100.0 * gain, 100.0 * (gain - Z * se), labelled)
