"""Context proposals: objects the detector missed, put where the learned scene layout expects one of a class
and no detection of that class explains it (``context: {propose: true}``, the default, when the model has a
proposal model; docs/equations.md, "Context proposals"). Re-ranking cannot recover a miss: on the street sequences most of the AP the detectors lose is
ground-truth boxes that no detection covers.

Model, learned per class (:func:`holoscene.context.proposals_fit.fit_proposal_model`) from labelled training
frames (one detector's detections, already rescored by the context model, and their ground truth):

* **Templates**: up to :data:`MAX_TEMPLATES` boxes that the class's labelled boxes keep recurring at, in image
  coordinates normalised by (W, H) with the rows taken relative to the frame's horizon (the geometry model's
  posterior from the frame's own detections; absolute rows for a model without geometry). Chosen greedily
  (set cover): each one the labelled box of the class that matches (IoU >= 0.5) the most still uncovered
  labelled boxes. Its **prior** is the fraction of training frames with a labelled box that it matches.
* **Relations**: up to :data:`MAX_RELATIONS` offsets from one labelled box of the class to a neighbouring one
  (the next building of a row, the next parked vehicle), in units of the first box's width / height and
  mirrored so that the inner edge faces the image centre, chosen by the same greedy cover; a relation's prior
  is the fraction of labelled boxes it maps onto another labelled box of the class.
* **Candidates** of a frame: the templates at the frame's horizon, and every relation applied to each of the
  :data:`MAX_ANCHORS` best-scored detections of the class, that no detection of the class overlaps by
  IoU >= :data:`EXPLAINED_IOU` (a proposal there would be a duplicate).
* **Score**: P(the candidate matches a labelled box that no detection found | features), a logistic model
  fitted by penalised maximum likelihood (like :mod:`.calibration`) on the training frames' candidates, with
  features (1, logit prior, the largest IoU with a detection of the class, the largest fraction of the
  candidate inside such a detection, the largest fraction covered by a detection of another class times its
  score, the candidate's log geometry factor (horizon / height consistency, :mod:`.geometry`), whether the
  class was detected at all in the frame, the learned spatial relations of the other classes' detections to
  it (relation potential, vertical offset interval, co-occurrence: :func:`context_features`), whether the
  candidate comes from a relation, and its anchor detection's score). The score model is fitted on each of
  :data:`BLOCKS` contiguous blocks of training frames under the templates / relations learned from the
  other blocks.
* **Guard** (cross-fitting): a model fitted on one half of the training frames proposes on the other half
  (and the other way round); a class gets proposals only if its AP summed over the two halves rises and at
  least :data:`MIN_PRECISION` of those proposals were missed objects (a proposal appended below every score
  cannot lower the AP, so the AP alone would pass near-random boxes). The AP is measured with the proposals
  placed ``within`` and ``below`` (:data:`PLACEMENTS`), and the class keeps the placement with the larger
  gain: where the proposals are less reliable than their probability says (the real region detector's
  buildings), ``within`` lowers the AP and ``below`` still adds their recall. A class without
  :data:`MIN_EACH` correct and wrong training candidates gets none. With ``context.propose_more_places`` (off
  by default) the guard also measures a second place set (:data:`PLACES`: twice the templates and relations)
  and takes it for a class only if its choice gains more on each half.

At most ``per_class`` proposals per class and frame (the most probable ones, each at least
``min_probability``), marked ``source: "context"``; each has its reason in ``InferenceResult.proposals``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from ..detect.detection import Detection
from ..detect.evaluate import iou_matrix
from .boxes import _image_size
from .calibration import logit
from .relations import box_states, relations

__all__ = ["ProposalModel", "propose", "context_features", "PROPOSAL_SOURCE",
           "PROPOSALS_VERSION", "MAX_TEMPLATES", "MAX_RELATIONS", "PLACES", "MAX_ANCHORS", "EXPLAINED_IOU", "MIN_EACH",
           "MIN_PRECISION", "FEATURES", "PLACEMENTS"]

PROPOSAL_SOURCE = "context"
#: version of the model file's ``proposals`` field
PROPOSALS_VERSION = 2
#: where a class's proposals are ranked among its detections (as the split hypotheses', :mod:`.splits`):
#: ``within`` (score = the probability) or ``below`` (the probability times the class's floor, half the lowest
#: score its training detections got: after them, so that they cannot lower its AP)
PLACEMENTS = ("within", "below")
#: templates and relations learned per class
MAX_TEMPLATES = 12
MAX_RELATIONS = 8
#: the (most templates, most relations) per class the guard chooses from with ``context.propose_more_places``:
#: the first set, or one with more places (more of the missed objects have a candidate, e.g. the vehicles of a
#: parked row, but more candidates compete for the class's few proposals of a frame)
PLACES = ((MAX_TEMPLATES, MAX_RELATIONS), (2 * MAX_TEMPLATES, 2 * MAX_RELATIONS))
#: detections of a class (the best-scored) that relations are applied to
MAX_ANCHORS = 6
#: a template a detection of its class overlaps by this IoU is explained by it (no proposal)
EXPLAINED_IOU = 0.5
#: a class needs this many correct and this many wrong training candidates to get a score model
MIN_EACH = 5
#: contiguous blocks of training frames the score model is cross-fitted over (module doc)
BLOCKS = 4
#: a proposal needs at least this probability (the score model's) of being a missed object
MIN_PROBABILITY = 0.05
#: a class gets proposals only if at least this fraction of its cross-fitted proposals were missed objects
MIN_PRECISION = 0.1
#: ridge penalty of the logistic score model (not on the intercept)
L2 = 1.0
FEATURES = ("1", "logit_prior", "iou_same", "inside_same", "covered_other", "log_geometry", "class_detected",
            "relational", "anchor_score", "relation_support", "offset_support", "cooccurrence_support")
_CTX_COLS = [FEATURES.index(f) for f in ("log_geometry", "relation_support", "offset_support",
                                         "cooccurrence_support")]

#: context features of candidate boxes: (candidate boxes (m, 4), their classes, the frame's detections) ->
#: (m, 4) = (log geometry factor, relation, offset and co-occurrence support) (:func:`context_features`)
ContextFn = Callable[[np.ndarray, Sequence[str], Sequence[Detection]], np.ndarray]


def context_features(potentials, boxes: np.ndarray, cats: Sequence[str], dets: Sequence[Detection],
                     image_size) -> np.ndarray:
    """(m, 3) what the learned pairwise potentials say of candidate boxes given the frame's detections a of the
    other classes, each a sum over those detections weighted by their scores s_a (evidence adds up, as in a
    naive-Bayes log odds): the relation support s_a log(5 relation[a, c, r(a, candidate)]) (the learned
    probability of that spatial relation against uniform); the offset support s_a (+1 if the vertical
    offsets (cv, log h) from a to the candidate lie in the learned interval [offset_lo, offset_hi], else -1);
    the co-occurrence support s_a log(P(c | a) / P(c)) from the scene counts (add-one smoothed). 0 without
    other detections of classes the potentials know."""
    P = potentials
    out = np.zeros((len(boxes), 3))
    known = {c: k for k, c in enumerate(P.classes)}
    a_idx = [i for i, d in enumerate(dets) if d.category in known]
    rows = [k for k, c in enumerate(cats) if c in known]
    if not a_idx or not rows:
        return out
    A = np.array([dets[i].box for i in a_idx], np.float64)
    ca = np.array([known[dets[i].category] for i in a_idx])
    sa = np.array([dets[i].score for i in a_idx])
    B = np.asarray(boxes, np.float64)[rows]
    cb = np.array([known[cats[k]] for k in rows])
    w = sa[None, :] * (ca[None, :] != cb[:, None])                     # (m, n): other classes only
    rel = relations(A, B)                                              # (n, m) relation of a to the candidate
    d = box_states(B, image_size)[:, None, 1:3] - box_states(A, image_size)[None, :, 1:3]   # (m, n, 2)
    relation, lo, hi, lift = _tables(P)
    lr = np.log(5.0 * relation[ca[:, None], cb[None, :], rel]).T      # (m, n)
    pair = ca[None, :] * len(P.classes) + cb[:, None]                  # (m, n) index of the pair (a, c)
    inside = ((d >= lo[pair]) & (d <= hi[pair])).all(axis=2)
    r = np.array(rows)
    out[r, 0] = (w * lr).sum(axis=1)
    out[r, 1] = (w * (2.0 * inside - 1.0)).sum(axis=1)
    out[r, 2] = (w * lift[ca[None, :], cb[:, None]]).sum(axis=1)
    return out


def _tables(P):
    """(relation potentials, vertical offset intervals lo / hi (C * C, 2) per pair a * C + c, co-occurrence
    lift log P(c | a) / P(c)) of potentials ``P``, computed once and kept on the object."""
    t = getattr(P, "_proposal_tables", None)
    if t is None:
        C = len(P.classes)
        M = np.asarray(P.cooccurrence, np.float64)
        n = max(float(P.num_scenes), 1.0)
        lift = np.log((M + 1.0) / (np.diag(M)[:, None] + 2.0)) - np.log((np.diag(M)[None, :] + 1.0) / (n + 2.0))
        t = (np.asarray(P.relation), np.asarray(P.offset_lo)[:, :, 1:3].reshape(C * C, 2),
             np.asarray(P.offset_hi)[:, :, 1:3].reshape(C * C, 2), lift)
        P._proposal_tables = t
    return t


@dataclass
class ProposalModel:
    """Per class: templates (k, 4) [x0/W, y0/H - horizon, x1/W, y1/H - horizon] (rows relative to the
    horizon when ``relative_to_horizon``) and their priors (k,), relations (r, 4) (inner, top, outer, bottom
    edge offsets over the anchor's width / height) and their priors (r,), the score model's coefficients (len
    FEATURES), the guard's AP change in points (the class proposes only when it is > 0 and it has
    coefficients), and per class the placement (:data:`PLACEMENTS`; default ``within``), the floor of
    ``below`` and the limit (most proposals per frame the guard kept)."""

    templates: dict[str, np.ndarray] = field(default_factory=dict)
    prior: dict[str, np.ndarray] = field(default_factory=dict)
    relations: dict[str, np.ndarray] = field(default_factory=dict)   # class -> (k, 4) mirrored edge offsets
    relation_prior: dict[str, np.ndarray] = field(default_factory=dict)
    coef: dict[str, np.ndarray] = field(default_factory=dict)
    guard: dict[str, float] = field(default_factory=dict)
    relative_to_horizon: bool = True
    per_class: int = 1
    min_probability: float = MIN_PROBABILITY
    placement: dict[str, str] = field(default_factory=dict)
    floor: dict[str, float] = field(default_factory=dict)
    #: per class the most proposals per frame the guard kept (at most ``per_class``; absent: ``per_class``)
    limit: dict[str, int] = field(default_factory=dict)

    def score_scale(self, c: str) -> float:
        """What class ``c``'s proposal probabilities are multiplied by to give their scores (its placement)."""
        return self.floor.get(c, 0.0) if self.placement.get(c, "within") == "below" else 1.0

    @property
    def classes(self) -> list[str]:
        """The classes that get proposals, sorted."""
        return sorted(c for c in self.coef if self.guard.get(c, 0.0) > 0.0)

    def parts(self, c: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(templates, priors, relations, relation priors) of class ``c`` (empty arrays where it has none)."""
        z4, z = np.zeros((0, 4)), np.zeros(0)
        return (self.templates.get(c, z4), self.prior.get(c, z), self.relations.get(c, z4),
                self.relation_prior.get(c, z))

    def to_dict(self) -> dict:
        """The model file's ``proposals`` field (versioned; docs/context_files.md)."""
        return {"version": PROPOSALS_VERSION, "features": list(FEATURES),
                "relative_to_horizon": self.relative_to_horizon, "per_class": self.per_class,
                "min_probability": self.min_probability,
                "templates": {c: v.tolist() for c, v in sorted(self.templates.items())},
                "prior": {c: v.tolist() for c, v in sorted(self.prior.items())},
                "relations": {c: v.tolist() for c, v in sorted(self.relations.items())},
                "relation_prior": {c: v.tolist() for c, v in sorted(self.relation_prior.items())},
                "coef": {c: v.tolist() for c, v in sorted(self.coef.items())},
                "guard": {c: float(v) for c, v in sorted(self.guard.items())},
                "placement": dict(sorted(self.placement.items())),
                "floor": {c: float(v) for c, v in sorted(self.floor.items())},
                "limit": {c: int(v) for c, v in sorted(self.limit.items())}}

    @classmethod
    def from_dict(cls, d: dict) -> "ProposalModel":
        """Inverse of :meth:`to_dict`; ValueError naming the field for another version or malformed arrays."""
        if not isinstance(d, dict):
            raise ValueError(f"proposals: expected an object, got {type(d).__name__}")
        if d.get("version") not in (1, PROPOSALS_VERSION):  # version 1: no placement (every class within)
            raise ValueError(f"proposals: unsupported version {d.get('version')!r} (reads 1 and {PROPOSALS_VERSION})")
        if list(d.get("features", FEATURES)) != list(FEATURES):
            raise ValueError(f"proposals: features must be {list(FEATURES)}")
        missing = [f for f in ("templates", "prior", "coef") if f not in d]
        if missing:
            raise ValueError(f"proposals: missing field(s) {missing}")
        try:
            t = {str(c): np.asarray(v, np.float64).reshape(-1, 4) for c, v in dict(d["templates"]).items()}
            p = {str(c): np.asarray(v, np.float64).reshape(-1) for c, v in dict(d["prior"]).items()}
            k = {str(c): np.asarray(v, np.float64).reshape(-1) for c, v in dict(d["coef"]).items()}
            r = {str(c): np.asarray(v, np.float64).reshape(-1, 4) for c, v in dict(d.get("relations", {})).items()}
            rp = {str(c): np.asarray(v, np.float64).reshape(-1) for c, v in dict(d.get("relation_prior", {})).items()}
            g = {str(c): float(v) for c, v in dict(d.get("guard", {})).items()}
            pl = {str(c): str(v) for c, v in dict(d.get("placement", {})).items()}
            fl = {str(c): float(v) for c, v in dict(d.get("floor", {})).items()}
            lim = {str(c): int(v) for c, v in dict(d.get("limit", {})).items()}
        except (TypeError, ValueError) as exc:
            raise ValueError(f"proposals: malformed arrays ({exc})") from None
        for name, a, b in (("templates", t, p), ("relations", r, rp)):
            for c in a:
                if c not in b or len(b[c]) != len(a[c]) or not (np.isfinite(a[c]).all() and np.isfinite(b[c]).all()):
                    raise ValueError(f"proposals: class {c!r} needs finite {name} (k, 4) and k priors")
        for c, v in k.items():
            if len(v) != len(FEATURES) or not np.isfinite(v).all():
                raise ValueError(f"proposals: class {c!r} needs {len(FEATURES)} finite coefficients")
        per, mp = int(d.get("per_class", 1)), float(d.get("min_probability", MIN_PROBABILITY))
        if per < 1 or not 0.0 <= mp <= 1.0:
            raise ValueError("proposals: per_class must be >= 1 and min_probability in [0, 1]")
        if (not set(pl.values()) <= set(PLACEMENTS) or not all(0.0 <= v <= 1.0 for v in fl.values())
                or not all(v >= 1 for v in lim.values())):
            raise ValueError(f"proposals: placement must be one of {PLACEMENTS}, floor in [0, 1] and limit >= 1")
        return cls(t, p, r, rp, k, g, bool(d.get("relative_to_horizon", True)), per, mp, pl, fl, lim)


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


def _mirror(b: np.ndarray, W: float, flip: np.ndarray) -> np.ndarray:
    """Boxes (..., 4) with x mirrored (x -> W - x, edges swapped) where ``flip`` (broadcast over the leading
    axes); its own inverse."""
    m = b.copy()
    m[..., 0] = np.where(flip, W - b[..., 2], b[..., 0])
    m[..., 2] = np.where(flip, W - b[..., 0], b[..., 2])
    return m


def _apply(rel: np.ndarray, anchors: np.ndarray, W: float) -> np.ndarray:
    """(r, n, 4) boxes that relations (r, 4) put beside anchor boxes (n, 4)."""
    flip = (anchors[:, 0] + anchors[:, 2]) < W
    a = _mirror(anchors, W, flip)
    wh = np.stack([a[:, 2] - a[:, 0], a[:, 3] - a[:, 1]] * 2, axis=1)
    return _mirror(a[None] + rel[:, None, :] * wh[None], W, flip[None, :])


def _generate(c, parts, dets, W, H, horizon):
    """All candidate boxes of class ``c`` in a frame: (boxes (m, 4), prior, relational 0/1, anchor score,
    origin (m, 3): (0 template / 1 relation, its index, the anchor detection's index or -1))."""
    t, p, r, rp = parts
    rows = [i for i, d in enumerate(dets) if d.category == c]
    rows = sorted(sorted(rows, key=lambda i: -dets[i].score)[:MAX_ANCHORS])  # the best-scored ones anchor
    boxes, prior = [_to_pixels(t, W, H, horizon)], [p]
    rel, ascore = [np.zeros(len(t))], [np.zeros(len(t))]
    origin = [np.stack([np.zeros(len(t), np.int64), np.arange(len(t)), np.full(len(t), -1)], axis=1)]
    if len(r) and rows:
        anchors = np.array([dets[i].box for i in rows], np.float64)
        b = _apply(r, anchors, W).reshape(-1, 4)
        b[:, [0, 2]] = np.clip(b[:, [0, 2]], 0.0, W)
        b[:, [1, 3]] = np.clip(b[:, [1, 3]], 0.0, H)
        boxes.append(b)
        prior.append(np.repeat(rp, len(rows)))
        rel.append(np.ones(len(b)))
        ascore.append(np.tile([dets[i].score for i in rows], len(r)))
        k, i = np.repeat(np.arange(len(r)), len(rows)), np.tile(np.asarray(rows, np.int64), len(r))
        origin.append(np.stack([np.ones(len(k), np.int64), k, i], axis=1))
    return (np.concatenate(boxes), np.concatenate(prior), np.concatenate(rel), np.concatenate(ascore),
            np.concatenate(origin))


def _candidates(c: str, parts, dets: Sequence[Detection], W: float, H: float, horizon: float,
                geo: ContextFn | None) -> tuple[np.ndarray, np.ndarray, np.ndarray, list]:
    """(kept candidate indices, pixel boxes, features, origins) of the frame's unexplained candidates of ``c``
    (``geo`` None: the context features are left 0, for the caller to fill)."""
    boxes, prior, rel, ascore, origin = _generate(c, parts, dets, W, H, horizon)
    ok = ((boxes[:, 2] - boxes[:, 0]) >= 1.0) & ((boxes[:, 3] - boxes[:, 1]) >= 1.0)
    same = np.array([d.box for d in dets if d.category == c], np.float64).reshape(-1, 4)
    other = [d for d in dets if d.category != c]
    iou = iou_matrix(boxes, same).max(axis=1) if len(same) else np.zeros(len(boxes))
    ok &= iou < EXPLAINED_IOU
    idx = np.flatnonzero(ok)
    boxes, iou = boxes[idx], iou[idx]
    if not len(idx):
        return idx, boxes, np.zeros((0, len(FEATURES))), origin[idx]
    inside = _inside(boxes, same).max(axis=1) if len(same) else np.zeros(len(idx))
    if other:
        ob = np.array([d.box for d in other], np.float64)
        covered = (_inside(boxes, ob) * np.array([d.score for d in other])[None, :]).max(axis=1)
    else:
        covered = np.zeros(len(idx))
    X = np.stack([np.ones(len(idx)), logit(np.clip(prior[idx], 0.01, 0.99)), iou, inside, covered,
                  np.zeros(len(idx)), np.full(len(idx), float(len(same) > 0)), rel[idx], ascore[idx],
                  np.zeros(len(idx)), np.zeros(len(idx)), np.zeros(len(idx))], axis=1)
    if geo is not None:
        X[:, _CTX_COLS] = _context(geo, boxes, [c] * len(idx), dets)
    return idx, boxes, X, origin[idx]


def _context(geo: ContextFn, boxes, cats, dets) -> np.ndarray:
    f = np.asarray(geo(boxes, cats, dets), np.float64).reshape(len(boxes), len(_CTX_COLS))
    return np.nan_to_num(f, nan=0.0, posinf=10.0, neginf=-10.0)


def _prob(coef: np.ndarray, X: np.ndarray) -> np.ndarray:
    return 1.0 / (1.0 + np.exp(-np.clip(X @ coef, -30.0, 30.0)))


def propose(model: ProposalModel, dets: Sequence[Detection], image_size, horizon: float | None,
            geo: ContextFn | None = None) -> tuple[list[Detection], list[dict]]:
    """One frame's proposals (``source`` :data:`PROPOSAL_SOURCE`, score = the model's probability that it is
    a missed object, times the class's floor when it is placed ``below``) and their reasons, for the frame's (rescored) detections ``dets``."""
    W, H = _image_size(image_size)
    hz = float(horizon) if (model.relative_to_horizon and horizon is not None and math.isfinite(horizon)) else 0.0
    out, why = [], []
    cand = [(c, *_candidates(c, model.parts(c), dets, W, H, hz, None)) for c in model.classes]
    cand = [x for x in cand if len(x[1])]
    if geo is not None and cand:  # one call for every class's candidates
        f = _context(geo, np.concatenate([x[2] for x in cand]), [x[0] for x in cand for _ in x[1]], dets)
        at = np.cumsum([0] + [len(x[1]) for x in cand])
        for k, x in enumerate(cand):
            x[3][:, _CTX_COLS] = f[at[k]:at[k + 1]]
    for c, idx, boxes, X, origin in cand:
        p = _prob(model.coef[c], X)
        most = min(model.per_class, model.limit.get(c, model.per_class))
        order = np.argsort(-p, kind="stable")
        order = order[p[order] >= model.min_probability]
        dup = iou_matrix(boxes[order], boxes[order]) >= EXPLAINED_IOU if len(order) > 1 else np.zeros((1, 1), bool)
        taken: list[int] = []  # positions in ``order``: the most probable, none a duplicate of one taken before
        for a in range(len(order)):
            if len(taken) >= most:
                break
            if not dup[a, taken].any():
                taken.append(a)
        for j in order[taken]:
            out.append(Detection(c, float(p[j]) * model.score_scale(c), tuple(float(v) for v in boxes[j]),
                                 source=PROPOSAL_SOURCE))
            kind, k, anchor = ("template", "relation")[int(origin[j, 0])], int(origin[j, 1]), int(origin[j, 2])
            prior = 1.0 / (1.0 + math.exp(-X[j, 1]))
            where = (f"{c} template {k} (in {100 * prior:.0f} % of the training frames)" if kind == "template" else
                     f"{c} relation {k} beside {c} detection {anchor} (holds for {100 * prior:.0f} % of the "
                     f"training {c} boxes)")
            why.append({"category": c, "kind": kind, "index": int(k), "anchor": int(anchor),
                        "prior": round(prior, 4), "explained_iou": round(float(X[j, 2]), 4),
                        "horizon": round(hz, 4), "probability": round(float(p[j]), 4),
                        "reason": f"{where}; no {c} detection explains it (best IoU {X[j, 2]:.2f})"})
    return out, why
