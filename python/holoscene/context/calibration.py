"""Learned score models: how a detector's score and the context likelihood ratio combine, per class.

Without calibration :class:`~holoscene.context.ContextModel` treats a detection's score s as the probability
that it is correct and adds the context as a likelihood ratio: logit s' = logit s + beta log LR. Real
detectors' scores are not probabilities (a HOG margin squashed by a fixed Platt curve, a region's mean pixel
probability), and how much the learned context says about a class depends on its detector; so for every class
a logistic model is fitted on a labelled calibration sequence (detections matched to its ground truth):

    logit s' = a + b logit s + c log LR + d log f_geo + e log f_cont,      b > 0, c, d, e >= 0,

by penalised maximum likelihood (scipy L-BFGS-B) with the penalty l2 ((b - 1)^2 + (c - beta)^2 + d^2 + e^2): shrunk
towards the uncalibrated NBP rule (0, 1, beta) and towards not using the geometry and containment factors (d = e = 0;
their exponents are only as large as the class's own calibration detections show them to help), so a class with
few calibration detections stays near it. b > 0 keeps the raw ranking when LR = 1; c, d, e >= 0 let a class whose
context does not help fall back to its calibrated raw score (c = 0) instead of learning an inverted context. A class with too few correct or wrong detections keeps its score, (0, 1, 0):
nothing shows that the context helps its detector (:meth:`ContextModel.calibrate`).

Guard (cross-fitting, :func:`context_guard`): a score model fitted on one half of the calibration frames is
applied to the other half (and the other way round), and the held-back AP of the class with the context terms
is compared with its AP by the raw score alone. A class keeps its context terms only when they raise the
held-back AP on BOTH halves; otherwise it keeps a calibration of its raw score alone (c = d = e = 0: the raw
ranking). One training sequence's in-sample fit can pass a context that does not transfer; a gain that holds
on two disjoint halves of the street is less likely to be such an accident. Off by default
(``ContextModel.calibrate(guard_context=True)``, ``eval context`` config ``calibration_guard: true``): on
held-out streets its 20-frame halves were too noisy and dropped context that transferred (BENCHMARKS.md,
"The no-loss condition").

Evidence guard (:func:`context_evidence`, ``ContextConfig.evidence_context``, off by default): the same question
asked with the sampling noise in view. Each of :data:`FOLDS` contiguous blocks of frames is ranked by the score
model fitted on the others, and a class keeps its context terms only when the pooled held-back AP gain is
positive and its paired-frame jackknife lower bound stays above -1 point (:mod:`holoscene.context.evidence`);
a class too thin to fit on every complement keeps its raw ranking. Off because on the development streets the
held-back gains did not predict the test street's (BENCHMARKS.md, "Evidence guards").
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from ..detect.detection import Detection
from ..detect.evaluate import GroundTruthBox, iou_matrix

__all__ = ["match_detections", "logit", "fit_score_model", "context_guard", "raw_score_model", "context_evidence",
           "MIN_EACH", "FOLDS"]

#: a class needs this many correct and this many wrong calibration detections to get its own score model
MIN_EACH = 5
#: contiguous blocks of the training frames the evidence guard cross-fits over (each fit sees 3/4 of them)
FOLDS = 4


def logit(s) -> np.ndarray:
    """logit of scores clipped to [1e-6, 1 - 1e-6] (scores 0 and 1 stay finite)."""
    s = np.clip(np.asarray(s, np.float64), 1e-6, 1.0 - 1e-6)
    return np.log(s / (1.0 - s))


def match_detections(dets: Sequence[Detection], gts: Sequence[GroundTruthBox], iou: float = 0.5) -> np.ndarray:
    """Per detection of one frame: 1 correct, 0 wrong, -1 don't care (matched an ignored GT box), by the
    greedy matching of :mod:`holoscene.detect.evaluate` (per class, best score first, the unmatched GT box of
    highest IoU >= ``iou``; a duplicate of a matched box is wrong)."""
    y = np.zeros(len(dets), np.int64)
    for c in {d.category for d in dets}:
        idx = [i for i, d in enumerate(dets) if d.category == c]
        g = [b for b in gts if b.category == c]
        if not g:
            continue
        M = iou_matrix(np.array([dets[i].box for i in idx], np.float64), np.array([b.box for b in g], np.float64))
        used = np.zeros(len(g), bool)
        for k in np.argsort([-dets[i].score for i in idx], kind="stable"):
            ok = np.flatnonzero((M[k] >= iou) & ~used)
            if len(ok):
                j = ok[np.argmax(M[k, ok])]
                used[j] = True
                y[idx[k]] = -1 if g[j].ignore else 1
    return y


def fit_score_model(score: np.ndarray, log_lr: np.ndarray, correct: np.ndarray, beta: float,
                    l2: float = 1.0) -> tuple[float, ...] | None:
    """(a, b, c_1..c_k) of one class from its calibration detections (raw score, the k log context factors
    (n,) or (n, k), 1/0 correct), or None when there are fewer than :data:`MIN_EACH` correct or wrong ones.
    Every c_j >= 0; the penalty pulls b towards 1, c_1 (the NBP ratio) towards beta and the others towards 0."""
    from scipy.optimize import minimize

    y = np.asarray(correct, np.float64)
    if int(y.sum()) < MIN_EACH or int((1 - y).sum()) < MIN_EACH:
        return None
    x1 = logit(score)
    X = np.nan_to_num(np.asarray(log_lr, np.float64), nan=0.0, posinf=30.0, neginf=-30.0).reshape(len(y), -1)
    k = X.shape[1]
    target = np.array([1.0, beta] + [0.0] * (k - 1))  # the NBP ratio towards beta, the extra factors towards 0

    def loss(p):
        z = p[0] + p[1] * x1 + X @ p[2:]
        q = 1.0 / (1.0 + np.exp(-z))
        f = float(np.sum(np.logaddexp(0.0, z) - y * z) + l2 * np.sum((p[1:] - target) ** 2))
        r = q - y
        return f, np.concatenate([[r.sum(), r @ x1], r @ X]) + np.concatenate([[0.0], 2 * l2 * (p[1:] - target)])

    res = minimize(loss, np.concatenate([[0.0], target]), jac=True, method="L-BFGS-B",
                   bounds=[(None, None), (1e-3, None)] + [(0.0, None)] * k)
    out = tuple(float(v) for v in res.x)
    return out if all(np.isfinite(out)) else None


def _rescored(p, score, X) -> np.ndarray:
    z = p[0] + p[1] * logit(score) + np.nan_to_num(X, nan=0.0, posinf=30.0, neginf=-30.0) @ np.asarray(p[2:])
    return 1.0 / (1.0 + np.exp(-z))


def raw_score_model(score, correct, beta: float, l2: float = 1.0, k: int = 3) -> tuple[float, ...] | None:
    """(a, b, 0, ..., 0): the class's score model without its k context terms (its raw ranking), or None."""
    p = fit_score_model(score, np.zeros((len(score), k)), correct, beta, l2)
    return None if p is None else (p[0], p[1]) + (0.0,) * k


def _class_rows(frames, ground_truth, features, c: str, part, iou: float) -> np.ndarray:
    """(n, 5) calibration rows (raw score, 3 log context factors, correct) of class ``c`` on frames ``part``."""
    rows = [(frames[k][i].score, *features[k][c][1][j], float(y[i]))
            for k in part if c in features[k]
            for y in [match_detections(list(frames[k]), list(ground_truth[k]), iou)]
            for j, i in enumerate(features[k][c][0]) if y[i] >= 0]
    return np.asarray(rows, np.float64).reshape(-1, 5)


def _held_back(p, frames, features, c: str, part) -> list[list[Detection]]:
    """Class ``c``'s detections of frames ``part`` rescored by the score model ``p``."""
    out = []
    for k in part:
        idx, X = features[k].get(c, ([], np.zeros((0, 3))))
        s = _rescored(p, np.array([frames[k][i].score for i in idx], np.float64), np.asarray(X).reshape(-1, 3))
        out.append([Detection(c, float(v), frames[k][i].box) for v, i in zip(s, idx)])
    return out


def context_guard(frames: Sequence[Sequence[Detection]], ground_truth: Sequence[Sequence[GroundTruthBox]],
                  features: Sequence[dict[str, tuple[list[int], np.ndarray]]], classes: Sequence[str],
                  beta: float, l2: float = 1.0, iou: float = 0.5) -> dict[str, list[float]]:
    """Per class the held-back AP gain (points) of its score model's context terms on each half of the frames
    (module doc): fitted on one half, ranked on the other, against the raw score's ranking. ``features[k]``:
    frame k's per class (detection indices, (n, 3) log context factors). Classes a half cannot fit get no entry."""
    from ..detect.evaluate import evaluate_detections

    n = len(frames)
    half = n // 2
    gains: dict[str, list[float]] = {}
    if half < 1:
        return gains
    parts = (range(0, half), range(half, n))
    for fit_part, test_part in ((parts[0], parts[1]), (parts[1], parts[0])):
        for c in classes:
            arr = _class_rows(frames, ground_truth, features, c, fit_part, iou)
            p = fit_score_model(arr[:, 0], arr[:, 1:4], arr[:, 4], beta, l2) if len(arr) else None
            if p is None:
                continue
            gts = [list(ground_truth[k]) for k in test_part]
            ranked = _held_back(p, frames, features, c, test_part)
            raw = [[frames[k][i] for i in features[k].get(c, ([], None))[0]] for k in test_part]
            gain = evaluate_detections(ranked, gts, c, iou).ap - evaluate_detections(raw, gts, c, iou).ap
            gains.setdefault(c, []).append(round(100.0 * gain, 3))
    return {c: g for c, g in gains.items() if len(g) == 2}


def context_evidence(frames: Sequence[Sequence[Detection]], ground_truth: Sequence[Sequence[GroundTruthBox]],
                     features: Sequence[dict[str, tuple[list[int], np.ndarray]]], classes: Sequence[str],
                     beta: float, l2: float = 1.0, iou: float = 0.5, folds: int = FOLDS) -> dict:
    """Per class the :class:`~holoscene.context.evidence.Evidence` of its score model's context terms: each of
    ``folds`` contiguous blocks of frames rescored by the model fitted on the others, the pooled held-back
    ranking against the raw score's, with the paired-frame jackknife bound. A class that some block's
    complement cannot fit (too few correct or wrong detections) gets no entry: its evidence is too thin."""
    from .evidence import ap_gain_evidence

    n = len(frames)
    if n < folds:
        return {}
    bounds = np.linspace(0, n, folds + 1).round().astype(int)
    blocks = [range(bounds[j], bounds[j + 1]) for j in range(folds)]
    out = {}
    for c in classes:
        ranked: list[list[Detection]] = []
        for j, test_part in enumerate(blocks):
            fit_part = [k for b in blocks[:j] + blocks[j + 1:] for k in b]
            arr = _class_rows(frames, ground_truth, features, c, fit_part, iou)
            p = fit_score_model(arr[:, 0], arr[:, 1:4], arr[:, 4], beta, l2) if len(arr) else None
            if p is None:
                break
            ranked += _held_back(p, frames, features, c, test_part)
        else:
            raw = [[frames[k][i] for i in features[k].get(c, ([], None))[0]] for k in range(n)]
            out[c] = ap_gain_evidence(ranked, raw, ground_truth, c, iou)
    return out
