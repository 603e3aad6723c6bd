"""Box refinement: a per-class correction of where a detector puts its boxes, learned like the score
calibration from the training sequence's own detections matched to their labelled boxes
(docs/equations.md, "Box refinement"; on by default; ``context: {refine_boxes: false}`` turns it off).

Why: re-weighting cannot turn a badly placed box into a correct one. The real region detector's boxes are
connected components: where two buildings or trees touch, one box covers both (too wide for its height,
reaching past the object towards the image centre, where the street recedes to its vanishing point); a
vehicle box cut at the half misses its inner part. The simulated detector's jitter never moves a box below
IoU 0.5, so there is nothing to refine and the guard below keeps its boxes as they are.

Model. Each box is mirrored so that its *inner* edge is the one towards the image centre column (boxes
left of the centre are flipped): the perspective of a forward-looking street camera makes the two sides
symmetric. The four edge offsets (labelled minus detected, over the detected width / height: inner, outer,
top, bottom) are learned per class from the detections whose best labelled box of the class overlaps them
by IoU >= :data:`MIN_IOU` (correct ones included, so they learn to stay): the inner and outer offsets by
ridge regression (penalty :data:`L2` on the slopes) on the box shape, features (1, a, a^2) with
a = log(width / height); the top and bottom offsets as their means (one shift per class: on the development
sequences neither the shape nor the horizon-relative height r of :mod:`.geometry` predicted them). The
predicted offsets are clipped to +-:data:`MAX_SHIFT`.

Guard (cross-fitting): a class is refined only when a model fitted on one half of the training frames,
applied to the other half (and the other way round), makes more boxes reach IoU 0.5 with a labelled box of
their class than it makes lose it. Classes without :data:`MIN_SAMPLES` matched detections are not refined.
With ``ContextConfig.evidence_boxes`` (off by default) a class must also show, on the same held-back halves,
a positive AP gain whose paired-frame jackknife lower bound is above -1 point (:func:`box_evidence`,
:mod:`holoscene.context.evidence`); off because those gains did not predict the test street's.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from ..detect.evaluate import GroundTruthBox, iou_matrix

__all__ = ["BoxModel", "fit_box_model", "box_evidence", "refine_boxes", "MIN_IOU", "MIN_SAMPLES", "MAX_SHIFT", "L2"]

#: a training detection teaches the correction when its best labelled box overlaps it by at least this
MIN_IOU = 0.3
#: matched training detections a class needs to get a correction
MIN_SAMPLES = 20
#: largest edge shift, in units of the detected box's width / height
MAX_SHIFT = 0.5
#: ridge penalty on the slopes (the features are O(1))
L2 = 1.0
_N_FEATURES = 3


def _features(boxes: np.ndarray) -> np.ndarray:
    w = np.maximum(boxes[:, 2] - boxes[:, 0], 1e-3)
    h = np.maximum(boxes[:, 3] - boxes[:, 1], 1e-3)
    a = np.log(w / h)
    return np.stack([np.ones(len(boxes)), a, a * a], axis=1)


def _mirror(boxes: np.ndarray, width: float, flip: np.ndarray) -> np.ndarray:
    """Boxes with x mirrored (x -> W - x, edges swapped) where ``flip``; its own inverse."""
    m = boxes.copy()
    m[flip, 0], m[flip, 2] = width - boxes[flip, 2], width - boxes[flip, 0]
    return m


def _left(boxes: np.ndarray, width: float) -> np.ndarray:
    return (boxes[:, 0] + boxes[:, 2]) < width


@dataclass
class BoxModel:
    """Per class the (3, 4) ridge coefficients: features (1, a, a^2) -> offsets (inner, outer, top, bottom)."""

    coef: dict[str, np.ndarray] = field(default_factory=dict)  # class -> (3, 4) coefficients

    @property
    def classes(self) -> list[str]:
        """The corrected classes, sorted."""
        return sorted(self.coef)

    def to_dict(self) -> dict:
        """The model file's ``boxes`` field (docs/context_files.md)."""
        return {"features": ["1", "log_aspect", "log_aspect^2"], "offsets": ["inner", "outer", "top", "bottom"],
                "coef": {c: v.tolist() for c, v in sorted(self.coef.items())}}

    @classmethod
    def from_dict(cls, d: dict) -> "BoxModel":
        """Inverse of :meth:`to_dict`; ValueError naming the class for a malformed coefficient matrix."""
        coef = {}
        for c, v in dict(d["coef"]).items():
            a = np.asarray(v, np.float64)
            if a.shape != (_N_FEATURES, 4) or not np.isfinite(a).all():
                raise ValueError(f"boxes: class {c!r} needs a finite {_N_FEATURES}x4 coefficient matrix")
            coef[str(c)] = a
        return cls(coef)


def _image_size(image_size) -> tuple[float, float]:
    """(W, H) as floats; ValueError naming ``image_size`` unless two finite numbers > 0."""
    try:
        W, H = (float(v) for v in image_size)
    except (TypeError, ValueError):
        raise ValueError(f"image_size must be (width, height), got {image_size!r}") from None
    if not (math.isfinite(W) and math.isfinite(H) and W > 0 and H > 0):
        raise ValueError(f"image_size must be (width, height) > 0, got {(W, H)}")
    return W, H


def _frame_boxes(boxes, categories: Sequence[str]) -> np.ndarray:
    """One frame's boxes as (n, 4) float64; ValueError naming ``boxes`` / ``categories`` if they do not fit."""
    b = np.asarray(boxes, np.float64)
    if b.size and (b.ndim != 2 or b.shape[1] != 4):
        raise ValueError(f"boxes must be (n, 4) [x0, y0, x1, y1], got shape {b.shape}")
    b = b.reshape(-1, 4)
    if len(categories) != len(b):
        raise ValueError(f"categories: {len(categories)} for {len(b)} boxes")
    return b


def refine_boxes(model: BoxModel, boxes, categories: Sequence[str], image_size: tuple[int, int]) -> np.ndarray:
    """(n, 4) boxes of one frame with each class's correction applied (classes without one unchanged),
    clipped to the image and at least 1 px wide and high."""
    W, H = _image_size(image_size)
    b = _frame_boxes(boxes, categories)
    out = b.copy()
    names = model.classes
    lookup = {c: k for k, c in enumerate(names)}
    which = np.array([lookup.get(c, -1) for c in categories], np.int64)
    idx = np.flatnonzero(which >= 0)
    if not len(idx):
        return out
    d = b[idx]
    flip = _left(d, W)
    m = _mirror(d, W, flip)
    coef = np.stack([model.coef[c] for c in names])[which[idx]]            # (m, 3, 4): each box its class's
    t = np.clip(np.einsum("mf,mfo->mo", _features(d), coef), -MAX_SHIFT, MAX_SHIFT)
    w, h = d[:, 2] - d[:, 0], d[:, 3] - d[:, 1]
    m = m + np.stack([t[:, 0] * w, t[:, 2] * h, t[:, 1] * w, t[:, 3] * h], axis=1)
    r = _mirror(m, W, flip)
    r[:, [0, 2]] = np.clip(r[:, [0, 2]], 0.0, W)
    r[:, [1, 3]] = np.clip(r[:, [1, 3]], 0.0, H)
    r[:, 2] = np.maximum(r[:, 2], np.minimum(r[:, 0] + 1.0, W))
    r[:, 0] = np.minimum(r[:, 0], r[:, 2] - 1.0)
    r[:, 3] = np.maximum(r[:, 3], np.minimum(r[:, 1] + 1.0, H))
    r[:, 1] = np.minimum(r[:, 1], r[:, 3] - 1.0)
    out[idx] = np.where(np.isfinite(r), r, d)  # a NaN box stays as it was
    return out


def _samples(frames, gts, image_size, classes) -> dict[str, tuple[list, list]]:
    """Per class (features, offsets) of the training detections with a labelled box at IoU >= MIN_IOU."""
    W = float(image_size[0])
    out: dict[str, tuple[list, list]] = {}
    for dets, g in zip(frames, gts):
        for c in classes:
            D = np.array([d.box for d in dets if d.category == c], np.float64).reshape(-1, 4)
            G = np.array([x.box for x in g if x.category == c and not x.ignore], np.float64).reshape(-1, 4)
            if not len(D) or not len(G):
                continue
            M = iou_matrix(D, G)
            ok = M.max(axis=1) >= MIN_IOU
            if not ok.any():
                continue
            D, G = D[ok], G[M.argmax(axis=1)[ok]]
            flip = _left(D, W)
            Dm, Gm = _mirror(D, W, flip), _mirror(G, W, flip)
            w, h = D[:, 2] - D[:, 0], D[:, 3] - D[:, 1]
            t = np.stack([(Gm[:, 0] - Dm[:, 0]) / w, (Gm[:, 2] - Dm[:, 2]) / w,
                          (Gm[:, 1] - Dm[:, 1]) / h, (Gm[:, 3] - Dm[:, 3]) / h], axis=1)
            X, T = out.setdefault(c, ([], []))
            X.append(_features(D))
            T.append(np.clip(t, -1.0, 1.0))
    return out


def _ridge(frames, gts, image_size, classes) -> BoxModel:
    coef = {}
    for c, (X, T) in _samples(frames, gts, image_size, classes).items():
        x, t = np.concatenate(X), np.concatenate(T)
        ok = np.isfinite(x).all(axis=1) & np.isfinite(t).all(axis=1)
        x, t = x[ok], t[ok]
        if len(x) < MIN_SAMPLES:
            continue
        A = x.T @ x + L2 * np.diag([0.0] + [1.0] * (_N_FEATURES - 1))
        B = np.linalg.solve(A + 1e-9 * np.eye(_N_FEATURES), x.T @ t)
        B[:, 2:] = 0.0
        B[0, 2:] = t[:, 2:].mean(axis=0)  # top / bottom: one shift per class (the shape does not predict them)
        coef[c] = B
    return BoxModel(coef)


def _net_hits(model: BoxModel, frames, gts, image_size) -> dict[str, int]:
    """Per class: boxes that reach IoU 0.5 with a labelled box of their class after refinement, minus those
    that lose it."""
    net: dict[str, int] = {}
    for dets, g in zip(frames, gts):
        if not dets:
            continue
        b = np.array([d.box for d in dets], np.float64)
        cats = [d.category for d in dets]
        r = refine_boxes(model, b, cats, image_size)
        for c in model.coef:
            idx = [i for i, k in enumerate(cats) if k == c]
            G = np.array([x.box for x in g if x.category == c and not x.ignore], np.float64).reshape(-1, 4)
            if not idx or not len(G):
                continue
            before = iou_matrix(b[idx], G).max(axis=1) >= 0.5
            after = iou_matrix(r[idx], G).max(axis=1) >= 0.5
            net[c] = net.get(c, 0) + int(after.sum()) - int(before.sum())
    return net


def _halves(frames, gts, image_size, classes):
    """The two cross-fits of the guard: (held-back slice, model fitted on the other half)."""
    half = len(frames) // 2
    if half < 1:
        return []
    return [(test, _ridge(frames[fit], gts[fit], image_size, classes))
            for fit, test in ((slice(0, half), slice(half, None)), (slice(half, None), slice(0, half)))]


def _checked(frames, ground_truth, image_size, classes):
    frames, gts = [list(f) for f in frames], [list(g) for g in ground_truth]
    if len(frames) != len(gts):
        raise ValueError(f"ground_truth: {len(gts)} frames for {len(frames)} detection frames")
    _image_size(image_size)
    return frames, gts, list(classes)


def fit_box_model(frames: Sequence[Sequence], ground_truth: Sequence[Sequence[GroundTruthBox]],
                  image_size: tuple[int, int], classes: Sequence[str]) -> tuple[BoxModel, dict[str, int]]:
    """The correction of ``classes`` learned from labelled frames (their detections and ground truth), kept
    for the classes that pass the cross-fitted guard (module doc); also the guard's net hit count per class."""
    frames, gts, classes = _checked(frames, ground_truth, image_size, classes)
    net: dict[str, int] = {c: 0 for c in classes}
    for test, m in _halves(frames, gts, image_size, classes):
        for c, v in _net_hits(m, frames[test], gts[test], image_size).items():
            net[c] += v
    full = _ridge(frames, gts, image_size, classes)
    return BoxModel({c: v for c, v in full.coef.items() if net.get(c, 0) > 0}), net


def box_evidence(frames: Sequence[Sequence], ground_truth: Sequence[Sequence[GroundTruthBox]],
                 image_size: tuple[int, int], classes: Sequence[str], iou: float = 0.5) -> dict:
    """Per class the :class:`~holoscene.context.evidence.Evidence` of the refinement: every frame's boxes
    refined by the model fitted on the other half (the guard's cross-fits), ranked by the detector's scores,
    against its boxes as detected, with the paired-frame jackknife bound (:mod:`holoscene.context.evidence`)."""
    from ..detect.detection import Detection
    from .evidence import ap_gain_evidence

    frames, gts, classes = _checked(frames, ground_truth, image_size, classes)
    refined: list = [None] * len(frames)
    for test, m in _halves(frames, gts, image_size, classes):
        for k in range(len(frames))[test]:
            dets = frames[k]  # classes without a correction stay as they are
            r = refine_boxes(m, [d.box for d in dets], [d.category for d in dets], image_size)
            refined[k] = [Detection(d.category, d.score, tuple(b)) for d, b in zip(dets, r.tolist())]
    if not frames or refined[0] is None:
        return {}
    return {c: ap_gain_evidence(refined, frames, gts, c, iou) for c in classes}
