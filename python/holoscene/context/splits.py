"""Box splits: extra hypotheses for detections that cover several objects, learned like the box refinement
from the training sequence's own detections matched to their labelled boxes (docs/equations.md, "Box
splits"; on by default, ``context: {split_boxes: false}`` turns it off).

Why: the real region detector's boxes are connected components, and touching buildings merge into one box
that holds two to five of them (the outer one, away from the image centre, at its outer edge; farther,
lower ones towards the centre). Re-weighting cannot turn that box into several correct ones, and the box
refinement (:mod:`.boxes`) only moves it onto one of them. The other objects are misses unless someone
proposes them.

Model. Boxes are mirrored as in :mod:`.boxes`, so that u = 0 is a box's inner edge (towards the image centre
column) and u = 1 its outer edge; v runs from its top (0) to its bottom (1). A *template* is a sub-box
(u0, v0, u1, v1) in these coordinates, from a fixed generic pool: u0 < u1 on a grid of step 1/:data:`GRID`,
v0 in :data:`TOPS`, v1 = 1 (the objects inside a merged box stand on its foot row; their tops differ). Per
class, from the training frames:

* *eligible* labelled boxes are those of the class (not "don't care") that no detection of the model's output
  (boxes after the refinement) overlaps at IoU 0.5;
* templates are chosen greedily: each step takes the pool template whose sub-boxes of all the class's
  detections reach IoU 0.5 with the most eligible boxes not yet reached by an earlier choice, while that
  count is at least :data:`MIN_NEW` and at most :data:`MAX_TEMPLATES` are chosen;
* each chosen template's score is P(its sub-box reaches an eligible box | a), a logistic model in the
  detector box's log aspect a = log(w / h) (wide boxes hold several objects), penalised by :data:`L2`.

At inference each detection of a split class adds one hypothesis per template whose P is at least
:data:`MIN_P`, scored by its placement: ``within`` (score = P, a probability as the calibrated scores of the
class are) or ``below`` (P times the class's *floor*, half the lowest score its training detections got:
below the class's other detections, so that they cannot lower its AP). The original detection is kept.

Guard (cross-fitting): a model fitted on one half of the training frames is applied to the other half (and
the other way round); a class gets splits only when its AP there (IoU 0.5, its detections as the model
outputs them plus the hypotheses) rises on the sum of both halves and falls on neither, **and** at least
:data:`MIN_PRECISION` of its held-back hypotheses (placed ``below``, so each is matched on its own) were
correct; of the two placements ``below`` is kept unless ``within`` beat it by at least
:data:`WITHIN_MARGIN` AP points on each held-back half. ``below`` cannot lower the class's AP, ``within``
can: on held-out streets a ``within`` that had won by 0.6-0.7 points a half lost tree up to 9 points, so
the risky placement must win by more than the loss the issue tolerates (1 point), on both halves.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from ..detect.detection import Detection
from ..detect.evaluate import GroundTruthBox, evaluate_detections, iou_matrix
from .boxes import _frame_boxes, _image_size
from .calibration import match_detections

__all__ = ["SplitClass", "SplitModel", "split_hypotheses", "with_splits", "fit_split_model", "template_pool",
           "GRID", "TOPS", "MAX_TEMPLATES", "MIN_NEW", "MIN_P", "MIN_PRECISION", "WITHIN_MARGIN", "L2", "PLACEMENTS",
           "SOURCE"]

#: template edges u0 < u1 on multiples of 1 / GRID of the box width
GRID = 8
#: template tops v0, in units of the box height (bottoms on the box's foot row)
TOPS = (0.0, 0.25, 0.5)
#: at most this many templates per class
MAX_TEMPLATES = 8
#: a template is chosen only when it reaches at least this many eligible labelled boxes not yet reached
MIN_NEW = 3
#: a hypothesis whose P(correct) is below this is not added
MIN_P = 0.02
#: a class keeps its hypotheses only if at least this fraction of its held-back ones were correct: every
#: hypothesis claims P(correct) >= MIN_P, so held-back hypotheses right less often than that are not the
#: predictions they claim to be (a box ranked below every detection cannot lower the AP, so the AP alone would
#: pass near-random boxes)
MIN_PRECISION = MIN_P
#: ``within`` is chosen only when its held-back AP beats ``below``'s by at least this (points) on each half
WITHIN_MARGIN = 1.0
#: ridge penalty on the logistic slope
L2 = 1.0
#: where the hypotheses are ranked among the class's detections
PLACEMENTS = ("within", "below")
#: the ``source`` of an added hypothesis
SOURCE = "split"


def template_pool() -> np.ndarray:
    """(m, 4) the generic templates (u0, v0, u1, v1), in a fixed order (the greedy choice's tie-break)."""
    u = np.arange(GRID + 1) / GRID
    return np.array([(a, t, b, 1.0) for a in u for b in u if b > a for t in TOPS], np.float64)


@dataclass
class SplitClass:
    """One class's split hypotheses: templates (k, 4) in (u0, v0, u1, v1), the logistic P = sigmoid(w0 + w1 a)
    per template (k, 2), the placement and the floor of ``below``."""

    templates: np.ndarray
    coef: np.ndarray
    placement: str = "within"
    floor: float = 0.0

    def to_dict(self) -> dict:
        """The class's entry of the model file's ``splits.classes``."""
        return {"templates": self.templates.tolist(), "coef": self.coef.tolist(), "placement": self.placement,
                "floor": self.floor}

    @classmethod
    def from_dict(cls, d: dict, name: str) -> "SplitClass":
        """Inverse of :meth:`to_dict`; ValueError naming the class for a malformed field."""
        try:
            t = np.asarray(d["templates"], np.float64)
            c = np.asarray(d["coef"], np.float64)
            floor = float(d.get("floor", 0.0))
            ok = (t.ndim == 2 and t.shape[1] == 4 and c.shape == (len(t), 2) and np.isfinite(t).all()
                  and np.isfinite(c).all() and math.isfinite(floor) and 0.0 <= floor <= 1.0
                  and ((t[:, 0] < t[:, 2]) & (t[:, 1] < t[:, 3])).all() and (t >= 0).all() and (t <= 1).all())
        except (KeyError, TypeError, ValueError):
            ok = False
        if not ok or d.get("placement") not in PLACEMENTS:
            raise ValueError(f"splits: class {name!r} needs finite templates (k, 4) inside [0, 1] with u0 < u1, "
                             f"v0 < v1, coefficients (k, 2), a placement in {PLACEMENTS} and a floor in [0, 1]")
        return cls(t, c, str(d["placement"]), floor)


@dataclass
class SplitModel:
    """Per class its :class:`SplitClass`; the model file's ``splits`` field (docs/context_files.md)."""

    classes: dict[str, SplitClass] = field(default_factory=dict)

    def to_dict(self) -> dict:
        """The model file's ``splits`` field."""
        return {"version": 1, "template": ["u0", "v0", "u1", "v1"], "features": ["1", "log_aspect"],
                "classes": {c: v.to_dict() for c, v in sorted(self.classes.items())}}

    @classmethod
    def from_dict(cls, d: dict) -> "SplitModel":
        """Inverse of :meth:`to_dict`; ValueError naming the version or class that is malformed."""
        if not isinstance(d, dict) or d.get("version") != 1:
            raise ValueError(f"splits: unsupported version {d.get('version') if isinstance(d, dict) else d!r} "
                             "(reads 1)")
        try:
            classes = dict(d["classes"])
        except (KeyError, TypeError, ValueError):
            raise ValueError("splits: needs 'classes': {class: {...}}") from None
        return cls({str(c): SplitClass.from_dict(v if isinstance(v, dict) else {}, str(c)) for c, v in classes.items()})


def _sigmoid(z):
    return 1.0 / (1.0 + np.exp(-np.clip(z, -30.0, 30.0)))


def _sub_boxes(boxes: np.ndarray, templates: np.ndarray, width: float) -> np.ndarray:
    """(n, k, 4) the templates' sub-boxes of (n, 4) boxes (u = 0 at each box's inner edge)."""
    w, h = (boxes[:, 2] - boxes[:, 0])[:, None], (boxes[:, 3] - boxes[:, 1])[:, None]
    left = ((boxes[:, 0] + boxes[:, 2]) < width)[:, None]  # inner edge = x1
    u0, v0, u1, v1 = (templates[None, :, j] for j in range(4))
    x0 = np.where(left, boxes[:, 2:3] - u1 * w, boxes[:, 0:1] + u0 * w)
    x1 = np.where(left, boxes[:, 2:3] - u0 * w, boxes[:, 0:1] + u1 * w)
    return np.stack([x0, boxes[:, 1:2] + v0 * h, x1, boxes[:, 1:2] + v1 * h], axis=2)


def _log_aspect(boxes: np.ndarray) -> np.ndarray:
    return np.log(np.maximum(boxes[:, 2] - boxes[:, 0], 1e-3) / np.maximum(boxes[:, 3] - boxes[:, 1], 1e-3))


def split_hypotheses(model: SplitModel, boxes, categories: Sequence[str], image_size
                     ) -> tuple[np.ndarray, list[str], np.ndarray, np.ndarray]:
    """The hypotheses of one frame's detector boxes (n, 4): their boxes (m, 4), categories, scores (m,) and
    the index of the detection each came from (m,). Boxes that are not finite with positive size add none."""
    W, _ = _image_size(image_size)
    b = _frame_boxes(boxes, categories)
    ok = np.isfinite(b).all(axis=1) & (b[:, 2] > b[:, 0]) & (b[:, 3] > b[:, 1])
    out_b, out_c, out_s, out_i = [], [], [], []
    for c, sc in model.classes.items():
        idx = np.flatnonzero(ok & np.array([k == c for k in categories], bool))
        if not len(idx) or not len(sc.templates):
            continue
        p = _sigmoid(sc.coef[None, :, 0] + sc.coef[None, :, 1] * _log_aspect(b[idx])[:, None])  # (n, k)
        keep = p >= MIN_P
        if not keep.any():
            continue
        sub = _sub_boxes(b[idx], sc.templates, W)[keep]
        s = p[keep] * (sc.floor if sc.placement == "below" else 1.0)
        out_b.append(sub)
        out_s.append(s)
        out_i.append(np.broadcast_to(idx[:, None], keep.shape)[keep])
        out_c += [c] * len(s)
    if not out_b:
        return np.zeros((0, 4)), [], np.zeros(0), np.zeros(0, np.int64)
    return np.concatenate(out_b), out_c, np.concatenate(out_s), np.concatenate(out_i).astype(np.int64)


def with_splits(model: SplitModel, detections: Sequence[Detection], detector_boxes, image_size) -> list[Detection]:
    """``detections`` (the model's output for one frame, the detector's boxes ``detector_boxes`` in the same
    order) followed by the split hypotheses of those boxes."""
    dets = list(detections)
    if not dets:
        return dets
    boxes, cats, scores, _ = split_hypotheses(model, detector_boxes, [d.category for d in dets], image_size)
    return dets + [Detection(c, float(s), tuple(bx.tolist()), source=SOURCE) for bx, c, s in zip(boxes, cats, scores)]


# ---- learning ----------------------------------------------------------------------------------------------
def _fit_logistic(a: np.ndarray, y: np.ndarray) -> np.ndarray:
    """(w0, w1) of P(y | a) = sigmoid(w0 + w1 a), ridge L2 on w1 (Newton's method: two parameters)."""
    X = np.stack([np.ones_like(a), a], axis=1)
    w = np.array([math.log((y.sum() + 0.5) / (len(y) - y.sum() + 0.5)), 0.0])
    R = np.diag([1e-6, L2])
    for _ in range(50):
        p = _sigmoid(X @ w)
        g = X.T @ (p - y) + R @ w
        Hs = (X * (p * (1 - p))[:, None]).T @ X + R
        step = np.linalg.solve(Hs, g)
        w = w - step
        if np.abs(step).max() < 1e-8:
            break
    return w


def _frame_data(c: str, det_boxes, outputs, gt: Sequence[GroundTruthBox], pool: np.ndarray, W: float):
    """One frame, class c: the detector boxes' log aspects (n,), and per (detection, pool template) the index
    of the eligible labelled box its sub-box reaches at IoU 0.5 (the best; -1 none), (n, m)."""
    idx = [i for i, d in enumerate(outputs) if d.category == c]
    if not idx:
        return np.zeros(0), np.zeros((0, len(pool)), np.int64)
    B = np.asarray([det_boxes[i] for i in idx], np.float64).reshape(-1, 4)
    okb = np.isfinite(B).all(axis=1) & (B[:, 2] > B[:, 0]) & (B[:, 3] > B[:, 1])
    B = B[okb]
    G = np.array([g.box for g in gt], np.float64).reshape(-1, 4)
    O = np.array([d.box for d in outputs if d.category == c], np.float64).reshape(-1, 4)
    free = (iou_matrix(O, G).max(axis=0) < 0.5) if len(O) and len(G) else np.ones(len(G), bool)
    elig = np.flatnonzero(np.array([g.category == c and not g.ignore for g in gt], bool) & free)
    hit = np.full((len(B), len(pool)), -1, np.int64)
    if len(B) and len(elig):
        sub = _sub_boxes(B, pool, W).reshape(-1, 4)
        M = iou_matrix(sub, G[elig]).reshape(len(B), len(pool), len(elig))
        best = M.argmax(axis=2)
        hit = np.where(M.max(axis=2) >= 0.5, elig[best], -1)
    return _log_aspect(B), hit


def _fit_class(c: str, det_frames, out_frames, gts, W: float) -> SplitClass | None:
    pool = template_pool()
    data = [_frame_data(c, b, o, g, pool, W) for b, o, g in zip(det_frames, out_frames, gts)]
    A = np.concatenate([d[0] for d in data]) if data else np.zeros(0)
    if not len(A):
        return None
    hits = np.concatenate([d[1] + np.where(d[1] >= 0, 1_000_000 * k, 0) for k, d in enumerate(data)])  # frame-unique
    reached: set[int] = set()
    chosen: list[int] = []
    for _ in range(MAX_TEMPLATES):
        gains = [len(set(hits[:, t][hits[:, t] >= 0].tolist()) - reached) for t in range(len(pool))]
        t = int(np.argmax(gains))
        if gains[t] < MIN_NEW:
            break
        chosen.append(t)
        reached |= set(hits[:, t][hits[:, t] >= 0].tolist())
    if not chosen:
        return None
    coef = np.array([_fit_logistic(A, (hits[:, t] >= 0).astype(np.float64)) for t in chosen])
    scores = [d.score for o in out_frames for d in o if d.category == c]
    return SplitClass(pool[chosen], coef, "within", 0.5 * min(scores) if scores else 0.0)


def _ap(c, out_frames, gts) -> float:
    return evaluate_detections(out_frames, gts, c, 0.5).ap


def fit_split_model(detector_boxes: Sequence[Sequence], outputs: Sequence[Sequence[Detection]],
                    ground_truth: Sequence[Sequence[GroundTruthBox]], image_size, classes: Sequence[str],
                    within_margin: float = WITHIN_MARGIN) -> tuple[SplitModel, dict[str, dict]]:
    """The split hypotheses of ``classes`` learned from labelled training frames: per frame the detector's
    boxes (n, 4), the model's output for them (same order: scores and boxes as inference gives them) and the
    ground truth; kept for the classes that pass the cross-fitted guard (module doc). Also per class the
    guard's figures: AP gain in points on the held-back halves per placement, and the placement chosen.
    ``within_margin``: :data:`WITHIN_MARGIN` (0: the placement with the larger summed gain, as before)."""
    if not (isinstance(within_margin, (int, float)) and np.isfinite(within_margin) and within_margin >= 0):
        raise ValueError(f"within_margin must be a finite number >= 0 (AP points), got {within_margin!r}")
    W, _ = _image_size(image_size)
    det_frames = [np.asarray(b, np.float64).reshape(-1, 4) for b in detector_boxes]
    out_frames, gts = [list(o) for o in outputs], [list(g) for g in ground_truth]
    if not len(det_frames) == len(out_frames) == len(gts):
        raise ValueError(f"detector_boxes, outputs, ground_truth: {len(det_frames)}, {len(out_frames)} and "
                         f"{len(gts)} frames")
    for k, (b, o) in enumerate(zip(det_frames, out_frames)):
        if len(b) != len(o):
            raise ValueError(f"detector_boxes: frame {k} has {len(b)} boxes for {len(o)} outputs")
    half = len(out_frames) // 2
    gain = {c: {p: [] for p in PLACEMENTS} for c in classes}
    count, correct = {c: 0 for c in classes}, {c: 0 for c in classes}
    if half >= 1:
        for fit, test in ((slice(0, half), slice(half, None)), (slice(half, None), slice(0, half))):
            for c in classes:
                sc = _fit_class(c, det_frames[fit], out_frames[fit], gts[fit], W)
                base = _ap(c, out_frames[test], gts[test])
                for p in PLACEMENTS:
                    if sc is None:
                        gain[c][p].append(0.0)
                        continue
                    m = SplitModel({c: SplitClass(sc.templates, sc.coef, p, sc.floor)})
                    ext = [with_splits(m, o, b, image_size) for o, b in zip(out_frames[test], det_frames[test])]
                    gain[c][p].append(100.0 * (_ap(c, ext, gts[test]) - base))
                    if p == "below":  # ranked after the class's detections: each one's own correctness
                        for e, o, g in zip(ext, out_frames[test], gts[test]):
                            y = match_detections(e, g)[len(o):]
                            count[c] += len(y)
                            correct[c] += int((y == 1).sum())
    model, guard = SplitModel(), {}
    for c in classes:
        ok = {p: g for p, g in gain[c].items() if g and min(g) >= 0.0 and sum(g) > 0.0}
        precision = correct[c] / count[c] if count[c] else 0.0
        if "within" in ok and "below" in ok and \
                min(w - b for w, b in zip(ok["within"], ok["below"])) < within_margin:
            del ok["within"]  # the safe placement unless the risky one clearly won on both halves
        best = max(ok, key=lambda p: sum(ok[p])) if ok and precision >= MIN_PRECISION else None
        guard[c] = {"gain_within": round(sum(gain[c]["within"]), 3), "gain_below": round(sum(gain[c]["below"]), 3),
                    "halves_within": [round(g, 3) for g in gain[c]["within"]],
                    "halves_below": [round(g, 3) for g in gain[c]["below"]],
                    "hypotheses": count[c], "correct": correct[c], "precision": round(precision, 4),
                    "placement": best}
        if best is not None:
            sc = _fit_class(c, det_frames, out_frames, gts, W)
            if sc is not None:
                sc.placement = best
                model.classes[c] = sc
    return model, guard
