"""Context proposals: objects the detector missed, put where the learned scene layout expects one of a class
and no detection of that class explains it (``context: {propose: true}``; docs/equations.md, "Context
proposals"). Re-ranking cannot recover a miss: on the street sequences most of the AP the detectors lose is
ground-truth boxes that no detection covers.

Model, learned per class from labelled training frames (one detector's detections, already rescored by the
context model, and their ground truth):

* **Templates**: up to :data:`MAX_TEMPLATES` boxes that the class's labelled boxes keep recurring at, in image
  coordinates normalised by (W, H) with the rows taken relative to the frame's horizon (the geometry model's
  posterior from the frame's own detections; absolute rows for a model without geometry). Chosen greedily
  (set cover): each one the labelled box of the class that matches (IoU >= 0.5) the most still uncovered
  labelled boxes. Its **prior** is the fraction of training frames with a labelled box that it matches.
* **Candidates** of a frame: the templates at the frame's horizon that no detection of the class overlaps by
  IoU >= :data:`EXPLAINED_IOU` (a proposal there would be a duplicate).
* **Score**: P(the candidate matches a labelled box that no detection found | features), a logistic model
  fitted by penalised maximum likelihood (like :mod:`.calibration`) on the training frames' candidates, with
  features (1, logit prior, the largest IoU with a detection of the class, the largest fraction of the
  candidate inside such a detection, the largest fraction covered by a detection of another class times its
  score, the candidate's log geometry factor (horizon / height consistency, :mod:`.geometry`), and whether
  the class was detected at all in the frame).
* **Guard** (cross-fitting): a model fitted on one half of the training frames proposes on the other half
  (and the other way round); a class gets proposals only if its AP summed over the two halves rises. A class
  without :data:`MIN_EACH` correct and wrong training candidates gets none.

At most ``per_class`` proposals per class and frame (the most probable ones, each at least
``min_probability``), marked ``source: "context"``; each has its reason in ``InferenceResult.proposals``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from ..detect.detection import Detection
from ..detect.evaluate import GroundTruthBox, evaluate_detections, iou_matrix
from .calibration import logit

__all__ = ["ProposalModel", "fit_proposal_model", "propose", "PROPOSAL_SOURCE", "PROPOSALS_VERSION",
           "MAX_TEMPLATES", "EXPLAINED_IOU", "MIN_EACH", "FEATURES"]

PROPOSAL_SOURCE = "context"
#: version of the model file's ``proposals`` field
PROPOSALS_VERSION = 1
#: templates learned per class
MAX_TEMPLATES = 12
#: a template a detection of its class overlaps by this IoU is explained by it (no proposal)
EXPLAINED_IOU = 0.5
#: a class needs this many correct and this many wrong training candidates to get a score model
MIN_EACH = 5
#: contiguous blocks of training frames the score model is cross-fitted over (module doc)
BLOCKS = 4
#: ridge penalty of the logistic score model (not on the intercept)
L2 = 1.0
FEATURES = ("1", "logit_prior", "iou_same", "inside_same", "covered_other", "log_geometry", "class_detected")

#: geometry factors of candidate boxes: (candidate boxes (m, 4), their class, the frame's detections) -> (m,)
GeometryFn = Callable[[np.ndarray, str, Sequence[Detection]], np.ndarray]


@dataclass
class ProposalModel:
    """Per class: templates (k, 4) [x0/W, y0/H - horizon, x1/W, y1/H - horizon] (rows relative to the
    horizon when ``relative_to_horizon``), their priors (k,), the score model's coefficients (len FEATURES), and
    the guard's AP change in points (the class proposes only when it is > 0 and it has coefficients)."""

    templates: dict[str, np.ndarray] = field(default_factory=dict)
    prior: dict[str, np.ndarray] = field(default_factory=dict)
    coef: dict[str, np.ndarray] = field(default_factory=dict)
    guard: dict[str, float] = field(default_factory=dict)
    relative_to_horizon: bool = True
    per_class: int = 1
    min_probability: float = 0.05

    @property
    def classes(self) -> list[str]:
        """The classes that get proposals, sorted."""
        return sorted(c for c in self.coef if self.guard.get(c, 0.0) > 0.0 and c in self.templates)

    def to_dict(self) -> dict:
        """The model file's ``proposals`` field (versioned; docs/context_files.md)."""
        return {"version": PROPOSALS_VERSION, "features": list(FEATURES),
                "relative_to_horizon": self.relative_to_horizon, "per_class": self.per_class,
                "min_probability": self.min_probability,
                "templates": {c: v.tolist() for c, v in sorted(self.templates.items())},
                "prior": {c: v.tolist() for c, v in sorted(self.prior.items())},
                "coef": {c: v.tolist() for c, v in sorted(self.coef.items())},
                "guard": {c: float(v) for c, v in sorted(self.guard.items())}}

    @classmethod
    def from_dict(cls, d: dict) -> "ProposalModel":
        """Inverse of :meth:`to_dict`; ValueError naming the field for another version or malformed arrays."""
        if d.get("version") != PROPOSALS_VERSION:
            raise ValueError(f"proposals: unsupported version {d.get('version')!r} (reads {PROPOSALS_VERSION})")
        if list(d.get("features", FEATURES)) != list(FEATURES):
            raise ValueError(f"proposals: features must be {list(FEATURES)}")
        t = {str(c): np.asarray(v, np.float64).reshape(-1, 4) for c, v in dict(d["templates"]).items()}
        p = {str(c): np.asarray(v, np.float64).reshape(-1) for c, v in dict(d["prior"]).items()}
        k = {str(c): np.asarray(v, np.float64).reshape(-1) for c, v in dict(d["coef"]).items()}
        g = {str(c): float(v) for c, v in dict(d.get("guard", {})).items()}
        for c in t:
            if c not in p or len(p[c]) != len(t[c]) or not (np.isfinite(t[c]).all() and np.isfinite(p[c]).all()):
                raise ValueError(f"proposals: class {c!r} needs finite templates (k, 4) and k priors")
        for c, v in k.items():
            if len(v) != len(FEATURES) or not np.isfinite(v).all():
                raise ValueError(f"proposals: class {c!r} needs {len(FEATURES)} finite coefficients")
        per, mp = int(d.get("per_class", 1)), float(d.get("min_probability", 0.05))
        if per < 1 or not 0.0 <= mp <= 1.0:
            raise ValueError("proposals: per_class must be >= 1 and min_probability in [0, 1]")
        return cls(t, p, k, g, bool(d.get("relative_to_horizon", True)), per, mp)


def _size(image_size) -> tuple[float, float]:
    try:
        W, H = (float(v) for v in image_size)
    except (TypeError, ValueError):
        raise ValueError(f"image_size must be (width, height), got {image_size!r}") from None
    if not (math.isfinite(W) and math.isfinite(H) and W > 0 and H > 0):
        raise ValueError(f"image_size must be (width, height) > 0, got {(W, H)}")
    return W, H


def _to_pixels(t: np.ndarray, W: float, H: float, horizon: float) -> np.ndarray:
    b = t * np.array([W, H, W, H]) + np.array([0.0, horizon * H, 0.0, horizon * H])
    b[:, [0, 2]] = np.clip(b[:, [0, 2]], 0.0, W)
    b[:, [1, 3]] = np.clip(b[:, [1, 3]], 0.0, H)
    return b


def _inside(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(len(a), len(b)) fraction of each box of ``a`` inside each box of ``b``."""
    ix = np.clip(np.minimum(a[:, None, 2], b[None, :, 2]) - np.maximum(a[:, None, 0], b[None, :, 0]), 0, None)
    iy = np.clip(np.minimum(a[:, None, 3], b[None, :, 3]) - np.maximum(a[:, None, 1], b[None, :, 1]), 0, None)
    area = np.maximum((a[:, 2] - a[:, 0]) * (a[:, 3] - a[:, 1]), 1e-9)
    return ix * iy / area[:, None]


def _candidates(c: str, tmpl: np.ndarray, prior: np.ndarray, dets: Sequence[Detection], W: float, H: float,
                horizon: float, geo: GeometryFn | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(template indices, pixel boxes, features) of the frame's unexplained templates of class ``c``."""
    boxes = _to_pixels(tmpl, W, H, horizon)
    ok = ((boxes[:, 2] - boxes[:, 0]) >= 1.0) & ((boxes[:, 3] - boxes[:, 1]) >= 1.0)
    same = np.array([d.box for d in dets if d.category == c], np.float64).reshape(-1, 4)
    other = [d for d in dets if d.category != c]
    iou = iou_matrix(boxes, same).max(axis=1) if len(same) else np.zeros(len(boxes))
    ok &= iou < EXPLAINED_IOU
    idx = np.flatnonzero(ok)
    boxes, iou = boxes[idx], iou[idx]
    if not len(idx):
        return idx, boxes, np.zeros((0, len(FEATURES)))
    inside = _inside(boxes, same).max(axis=1) if len(same) else np.zeros(len(idx))
    if other:
        ob = np.array([d.box for d in other], np.float64)
        covered = (_inside(boxes, ob) * np.array([d.score for d in other])[None, :]).max(axis=1)
    else:
        covered = np.zeros(len(idx))
    lg = np.log(np.clip(geo(boxes, c, dets), 1e-6, 1e6)) if geo is not None else np.zeros(len(idx))
    X = np.stack([np.ones(len(idx)), logit(np.clip(prior[idx], 0.01, 0.99)), iou, inside, covered, lg,
                  np.full(len(idx), float(len(same) > 0))], axis=1)
    return idx, boxes, X


def _prob(coef: np.ndarray, X: np.ndarray) -> np.ndarray:
    return 1.0 / (1.0 + np.exp(-np.clip(X @ coef, -30.0, 30.0)))


def propose(model: ProposalModel, dets: Sequence[Detection], image_size, horizon: float | None,
            geo: GeometryFn | None = None) -> tuple[list[Detection], list[dict]]:
    """One frame's proposals (``source`` :data:`PROPOSAL_SOURCE`, score = the model's probability that it is
    a missed object) and their reasons, for the frame's (rescored) detections ``dets``."""
    W, H = _size(image_size)
    hz = float(horizon) if (model.relative_to_horizon and horizon is not None and math.isfinite(horizon)) else 0.0
    out, why = [], []
    for c in model.classes:
        idx, boxes, X = _candidates(c, model.templates[c], model.prior[c], dets, W, H, hz, geo)
        if not len(idx):
            continue
        p = _prob(model.coef[c], X)
        taken: list[np.ndarray] = []
        for j in np.argsort(-p, kind="stable"):
            if len(taken) >= model.per_class or p[j] < model.min_probability:
                break
            if taken and iou_matrix(boxes[j:j + 1], np.array(taken)).max() >= EXPLAINED_IOU:
                continue
            taken.append(boxes[j])
            out.append(Detection(c, float(p[j]), tuple(float(v) for v in boxes[j]), source=PROPOSAL_SOURCE))
            why.append({"category": c, "template": int(idx[j]), "prior": round(float(model.prior[c][idx[j]]), 4),
                        "explained_iou": round(float(X[j, 2]), 4), "horizon": round(hz, 4),
                        "probability": round(float(p[j]), 4),
                        "reason": f"{c} template {int(idx[j])} (in {100 * model.prior[c][idx[j]]:.0f} % of the "
                                  f"training frames) unexplained: best {c} detection IoU {X[j, 2]:.2f}"})
    return out, why


# ---- learning ------------------------------------------------------------------------------------------------
def _templates(gts, horizons, W, H, c) -> tuple[np.ndarray, np.ndarray]:
    """Greedy set cover of the class's labelled boxes (module doc): templates (k, 4) and priors (k,)."""
    norm, frame = [], []
    for k, (g, hz) in enumerate(zip(gts, horizons)):
        for x in g:
            if x.category == c and not x.ignore:
                b = np.array(x.box, np.float64)
                norm.append([b[0] / W, b[1] / H - hz, b[2] / W, b[3] / H - hz])
                frame.append(k)
    if not norm:
        return np.zeros((0, 4)), np.zeros(0)
    N, frame = np.array(norm), np.array(frame)
    hit = iou_matrix(N, N) >= 0.5  # in normalised coordinates: the same IoU up to the W / H scaling
    left = np.ones(len(N), bool)
    chosen, prior = [], []
    while len(chosen) < MAX_TEMPLATES and left.any():
        gain = (hit & left[None, :]).sum(axis=1)
        j = int(np.argmax(gain))
        if gain[j] < 2:  # a box seen once is no recurring place
            break
        chosen.append(j)
        prior.append(len(set(frame[hit[j]].tolist())) / max(len(gts), 1))
        left &= ~hit[j]
    return N[chosen], np.array(prior)


def _fit_logistic(X: np.ndarray, y: np.ndarray) -> np.ndarray | None:
    from scipy.optimize import minimize

    if int(y.sum()) < MIN_EACH or int((1 - y).sum()) < MIN_EACH:
        return None
    pen = np.r_[0.0, np.ones(X.shape[1] - 1)] * L2

    def loss(w):
        z = X @ w
        r = 1.0 / (1.0 + np.exp(-np.clip(z, -30, 30))) - y
        return float(np.sum(np.logaddexp(0.0, z) - y * z) + np.sum(pen * w * w)), X.T @ r + 2 * pen * w

    res = minimize(loss, np.zeros(X.shape[1]), jac=True, method="L-BFGS-B")
    return res.x if np.isfinite(res.x).all() else None


def _samples(c, t, p, frames, gts, hz, W, H, geo) -> tuple[np.ndarray, np.ndarray]:
    """Features and labels (1: matches a labelled box no detection of the frame found) of the candidates of
    templates ``t`` (priors ``p``) on labelled frames; candidates on a don't-care box are left out."""
    Xs, ys = [np.zeros((0, len(FEATURES)))], [np.zeros(0)]
    for dets, g, h in zip(frames, gts, hz):
        idx, boxes, X = _candidates(c, t, p, dets, W, H, h, geo)
        if not len(idx):
            continue
        same = np.array([d.box for d in dets if d.category == c], np.float64).reshape(-1, 4)
        gb = np.array([x.box for x in g if x.category == c], np.float64).reshape(-1, 4)
        ign = np.array([x.ignore for x in g if x.category == c], bool)
        missed = iou_matrix(gb, same).max(axis=1) < 0.5 if len(same) else np.ones(len(gb), bool)
        M = iou_matrix(boxes, gb) >= 0.5
        y = (M & (missed & ~ign)[None, :]).any(axis=1)
        care = y | ~(M & ign[None, :]).any(axis=1)
        Xs.append(X[care])
        ys.append(y[care].astype(float))
    return np.concatenate(Xs), np.concatenate(ys)


def _fit(frames, gts, hz, W, H, classes, geo, relative) -> ProposalModel:
    """Templates from all ``frames``; the score model from candidates of each of :data:`BLOCKS` contiguous
    blocks of frames under the templates of the other blocks (consecutive frames show the same street, so
    templates from a frame's own block would match it as if by knowledge of its labels)."""
    m = ProposalModel(relative_to_horizon=relative)
    n = len(frames)
    blocks = [list(range(n))[i * n // BLOCKS:(i + 1) * n // BLOCKS] for i in range(BLOCKS)]
    for c in classes:
        t, p = _templates(gts, hz, W, H, c)
        if not len(t):
            continue
        m.templates[c], m.prior[c] = t, p
        Xs, ys = [], []
        for b in blocks:
            if not b:
                continue
            rest = [k for k in range(n) if k not in set(b)]
            tb, pb = _templates([gts[k] for k in rest], [hz[k] for k in rest], W, H, c)
            if len(tb):
                X, y = _samples(c, tb, pb, [frames[k] for k in b], [gts[k] for k in b], [hz[k] for k in b], W, H,
                                geo)
                Xs.append(X)
                ys.append(y)
        if Xs:
            w = _fit_logistic(np.concatenate(Xs), np.concatenate(ys))
            if w is not None:
                m.coef[c] = w
    return m


def _ap(frames, gts, c) -> float:
    return evaluate_detections(frames, gts, c, 0.5).ap


def fit_proposal_model(frames: Sequence[Sequence[Detection]], ground_truth: Sequence[Sequence[GroundTruthBox]],
                       horizons: Sequence[float | None], image_size, classes: Sequence[str],
                       geo: GeometryFn | None = None, per_class: int = 1,
                       min_probability: float = 0.05) -> ProposalModel:
    """The proposal model of ``classes`` learned from labelled frames (their rescored detections, ground truth
    and horizon rows, None without a geometry model), with the cross-fitted guard's AP change per class
    (module doc)."""
    frames, gts = [list(f) for f in frames], [list(g) for g in ground_truth]
    horizons = list(horizons)
    if len(frames) != len(gts) or len(horizons) != len(frames):
        raise ValueError(f"ground_truth / horizons: {len(gts)} / {len(horizons)} for {len(frames)} frames")
    if per_class < 1:
        raise ValueError(f"per_class must be >= 1, got {per_class}")
    if not 0.0 <= min_probability <= 1.0:
        raise ValueError(f"min_probability must be in [0, 1], got {min_probability}")
    W, H = _size(image_size)
    relative = all(h is not None and math.isfinite(h) for h in horizons) and bool(horizons)
    hz = [float(h) if relative else 0.0 for h in horizons]
    classes = list(classes)
    guard = {c: 0.0 for c in classes}
    half = len(frames) // 2
    if half >= 1:
        for a, b in ((slice(0, half), slice(half, None)), (slice(half, None), slice(0, half))):
            m = _fit(frames[a], gts[a], hz[a], W, H, classes, geo, relative)
            m.per_class, m.min_probability, m.guard = per_class, min_probability, {c: 1.0 for c in classes}
            test = frames[b]
            plus = [list(d) + propose(m, d, (W, H), h, geo)[0] for d, h in zip(test, hz[b])]
            for c in m.classes:
                guard[c] += 100.0 * (_ap(plus, gts[b], c) - _ap(test, gts[b], c))
    full = _fit(frames, gts, hz, W, H, classes, geo, relative)
    full.per_class, full.min_probability = per_class, min_probability
    full.guard = {c: round(v, 4) for c, v in guard.items()}
    return full
