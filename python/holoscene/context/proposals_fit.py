"""Learning of the context proposals' model (:mod:`holoscene.context.proposals`, module doc there): the
templates and relations by greedy set cover of the training frames' labelled boxes, the logistic score model
cross-fitted over contiguous blocks of frames, and the cross-fitted guard per class."""
from __future__ import annotations

import dataclasses
import math
from typing import Sequence

import numpy as np

from ..detect.detection import Detection
from ..detect.evaluate import GroundTruthBox, evaluate_detections, iou_matrix
from .boxes import _image_size
from .calibration import match_detections
from .proposals import (BLOCKS, FEATURES, L2, MAX_RELATIONS, MAX_TEMPLATES, MIN_EACH, MIN_PRECISION, MIN_PROBABILITY,
                        PLACES, PLACEMENTS, ContextFn, ProposalModel, _apply, _candidates, _mirror, propose)

__all__ = ["fit_proposal_model"]

#: labelled pairs a relation is chosen from (a deterministic subsample)
_RELATION_POOL = 300


def _templates(gts, horizons, W, H, c, most: int = MAX_TEMPLATES) -> tuple[np.ndarray, np.ndarray]:
    """Greedy set cover of the class's labelled boxes (module doc): up to ``most`` templates (k, 4) and priors
    (k,); the first ones do not depend on ``most``."""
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
    while len(chosen) < most and left.any():
        gain = (hit & left[None, :]).sum(axis=1)
        j = int(np.argmax(gain))
        if gain[j] < 2:  # a box seen once is no recurring place
            break
        chosen.append(j)
        prior.append(len(set(frame[hit[j]].tolist())) / max(len(gts), 1))
        left &= ~hit[j]
    return N[chosen], np.array(prior)


def _relations(gts, W, c, most: int = MAX_RELATIONS) -> tuple[np.ndarray, np.ndarray]:
    """Greedy cover of the class's labelled neighbour pairs (module doc): up to ``most`` relations (r, 4) and
    priors (r,)."""
    frames, pool = [], []
    for g in gts:
        B = np.array([x.box for x in g if x.category == c and not x.ignore], np.float64).reshape(-1, 4)
        if len(B) < 2:
            continue
        frames.append(B)
        flip = (B[:, 0] + B[:, 2]) < W
        for i in range(len(B)):
            a = _mirror(B[i], W, flip[i])
            w, h = a[2] - a[0], a[3] - a[1]
            for j in range(len(B)):
                gap = max(B[j, 0] - B[i, 2], B[i, 0] - B[j, 2])
                if j != i and gap <= max(w, B[j, 2] - B[j, 0]) and w > 0 and h > 0:  # side by side
                    pool.append((_mirror(B[j], W, flip[i]) - a) / np.array([w, h, w, h]))
    if len(pool) < 2:
        return np.zeros((0, 4)), np.zeros(0)
    pool = np.array(pool)
    if len(pool) > _RELATION_POOL:
        pool = pool[np.random.default_rng(0).choice(len(pool), _RELATION_POOL, replace=False)]
    hit_t, hit_a = [], []  # per pool relation: which labelled boxes it reaches / which anchors reach one
    for B in frames:
        M = iou_matrix(_apply(pool, B, W).reshape(-1, 4), B).reshape(len(pool), len(B), len(B)) >= 0.5
        M &= ~np.eye(len(B), dtype=bool)[None]
        hit_t.append(M.any(axis=1))
        hit_a.append(M.any(axis=2))
    T, A = np.concatenate(hit_t, axis=1), np.concatenate(hit_a, axis=1)
    left = np.ones(T.shape[1], bool)
    chosen = []
    while len(chosen) < most:
        gain = (T & left[None, :]).sum(axis=1)
        j = int(np.argmax(gain))
        if gain[j] < 3:
            break
        chosen.append(j)
        left &= ~T[j]
    return pool[chosen], A[chosen].mean(axis=1) if chosen else np.zeros(0)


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


def _samples(c, parts, frames, gts, hz, W, H, geo) -> tuple[np.ndarray, np.ndarray]:
    """Features and labels (1: matches a labelled box no detection of the frame found) of the candidates of
    ``parts`` (ProposalModel.parts) on labelled frames; candidates on a don't-care box are left out."""
    Xs, ys = [np.zeros((0, len(FEATURES)))], [np.zeros(0)]
    for dets, g, h in zip(frames, gts, hz):
        idx, boxes, X, _ = _candidates(c, parts, dets, W, H, h, geo)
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


def _fit(frames, gts, hz, W, H, classes, geo, relative, places=(MAX_TEMPLATES, MAX_RELATIONS)) -> ProposalModel:
    """Up to ``places`` = (templates, relations) per class from all ``frames``; the score model from candidates of each of :data:`BLOCKS` contiguous
    blocks of frames under the templates of the other blocks (consecutive frames show the same street, so
    templates from a frame's own block would match it as if by knowledge of its labels)."""
    m = ProposalModel(relative_to_horizon=relative)
    n = len(frames)
    blocks = [list(range(n))[i * n // BLOCKS:(i + 1) * n // BLOCKS] for i in range(BLOCKS)]
    for c in classes:
        t, p = _templates(gts, hz, W, H, c, places[0])
        r, rp = _relations(gts, W, c, places[1])
        if len(t):
            m.templates[c], m.prior[c] = t, p
        if len(r):
            m.relations[c], m.relation_prior[c] = r, rp
        if not (len(t) or len(r)):
            continue
        Xs, ys = [], []
        for b in blocks:
            if not b:
                continue
            rest = [k for k in range(n) if k not in set(b)]
            g_rest = [gts[k] for k in rest]
            parts = (*_templates(g_rest, [hz[k] for k in rest], W, H, c, places[0]),
                     *_relations(g_rest, W, c, places[1]))
            if len(parts[0]) or len(parts[2]):
                X, y = _samples(c, parts, [frames[k] for k in b], [gts[k] for k in b], [hz[k] for k in b], W, H,
                                geo)
                Xs.append(X)
                ys.append(y)
        if Xs:
            w = _fit_logistic(np.concatenate(Xs), np.concatenate(ys))
            if w is not None:
                m.coef[c] = w
    return m


def _ranks(added: Sequence[Detection]) -> list[int]:
    """Each proposal's rank among its class's proposals of the frame (1 = the first, most probable)."""
    seen: dict[str, int] = {}
    out = []
    for x in added:
        seen[x.category] = seen.get(x.category, 0) + 1
        out.append(seen[x.category])
    return out


def _ap(frames, gts, c) -> float:
    return evaluate_detections(frames, gts, c, 0.5).ap


def fit_proposal_model(frames: Sequence[Sequence[Detection]], ground_truth: Sequence[Sequence[GroundTruthBox]],
                       horizons: Sequence[float | None], image_size, classes: Sequence[str],
                       geo: ContextFn | None = None, per_class: int = 1,
                       min_probability: float = MIN_PROBABILITY,
                       places: Sequence[tuple[int, int]] = (PLACES[0],)) -> ProposalModel:
    """The proposal model of ``classes`` learned from labelled frames (their rescored detections, ground truth
    and horizon rows, None without a geometry model), with the cross-fitted guard's AP change per class
    (module doc). ``places``: the (most templates, most relations) per class the guard chooses from, per class
    (the first on a tie; :data:`PLACES`)."""
    frames, gts = [list(f) for f in frames], [list(g) for g in ground_truth]
    horizons = list(horizons)
    if len(frames) != len(gts) or len(horizons) != len(frames):
        raise ValueError(f"ground_truth / horizons: {len(gts)} / {len(horizons)} for {len(frames)} frames")
    if per_class < 1:
        raise ValueError(f"per_class must be >= 1, got {per_class}")
    if not 0.0 <= min_probability <= 1.0:
        raise ValueError(f"min_probability must be in [0, 1], got {min_probability}")
    places = [tuple(int(v) for v in q) for q in places]
    if not places or any(len(q) != 2 or min(q) < 0 for q in places):
        raise ValueError(f"places must be (templates, relations) pairs >= 0, got {places}")
    W, H = _image_size(image_size)
    relative = all(h is not None and math.isfinite(h) for h in horizons) and bool(horizons)
    hz = [float(h) if relative else 0.0 for h in horizons]
    classes = list(classes)
    ranks = range(1, per_class + 1)
    # per class and (place set, rank k, placement) the held-back AP gain on each half
    gain = {c: {(q, k, p): np.zeros(2) for q in range(len(places)) for k in ranks for p in PLACEMENTS} for c in classes}
    count = {c: np.zeros((len(places), per_class), np.int64) for c in classes}
    hits = {c: np.zeros((len(places), per_class), np.int64) for c in classes}
    floor = {c: 0.5 * min((d.score for f in frames for d in f if d.category == c), default=0.0) for c in classes}
    half = len(frames) // 2
    if half >= 1:
        for side, (a, b) in enumerate(((slice(0, half), slice(half, None)), (slice(half, None), slice(0, half)))):
            for q, where in enumerate(places):
                _held_back(_fit(frames[a], gts[a], hz[a], W, H, classes, geo, relative, where), frames[b], gts[b],
                           hz[b], (W, H), geo, per_class, min_probability, floor, (q, side), gain, count, hits)
    full = [_fit(frames, gts, hz, W, H, classes, geo, relative, where) for where in places]
    out = full[0]
    out.per_class, out.min_probability = per_class, min_probability
    out.floor = {c: round(floor[c], 6) for c in classes}
    out.guard = {}
    for c in classes:
        # up to k proposals per frame are kept only if at least MIN_PRECISION of the held-back proposals of
        # ranks 1..k were missed objects (predictions, not a flood); of those k and the placements, the one
        # with the larger held-back AP gain; a later place set replaces the first only if its choice gains
        # more on each half (more candidates also compete for the few proposals: a summed gain within noise
        # is no evidence for them)
        n, h = np.cumsum(count[c], axis=1), np.cumsum(hits[c], axis=1)
        g = gain[c]
        best, ok = None, False
        for q in range(len(places)):
            allowed = [k for k in ranks if n[q, k - 1] and h[q, k - 1] >= MIN_PRECISION * n[q, k - 1]]
            if q and not allowed:
                continue
            x = max(((q, k, p) for k in (allowed or [1]) for p in PLACEMENTS),
                    key=lambda x: (round(float(g[x].sum()), 9), -x[1], x[2] == "within"))
            if best is None or (np.round(g[x], 9) > np.round(g[best], 9)).all():
                best, ok = x, bool(allowed)
        q, k, p = best
        out.limit[c], out.placement[c] = k, p
        total = round(float(g[best].sum()), 4)
        out.guard[c] = total if ok else min(total, 0.0)
        if q:  # this class's templates, relations and score model from the chosen place set
            for name in ("templates", "prior", "relations", "relation_prior", "coef"):
                src, dst = getattr(full[q], name), getattr(out, name)
                dst.pop(c, None)
                if c in src:
                    dst[c] = src[c]
    return out


def _held_back(m: ProposalModel, test, gts, hz, size, geo, per_class, min_probability, floor, at, gain, count, hits):
    """Add the held-back AP gains (per place set ``q``, rank k, placement) and the per-rank counts / correct
    counts of model ``m``'s proposals on the frames ``test`` (the guard, module doc); ``at`` = (place set,
    half)."""
    m.per_class, m.min_probability, m.guard = per_class, min_probability, {c: 1.0 for c in gain}
    q, side = at
    added = [propose(m, d, size, h, geo)[0] for d, h in zip(test, hz)]
    rank = [_ranks(x) for x in added]  # per frame, each proposal's rank in its class (1 = most probable)
    for c in m.classes:
        base = _ap(test, gts, c)
        for k in range(1, per_class + 1):
            for p in PLACEMENTS:
                f = floor[c] if p == "below" else 1.0
                ext = [list(d) + [dataclasses.replace(x, score=x.score * f) for x, r in zip(e, rk)
                                  if x.category == c and r <= k] for d, e, rk in zip(test, added, rank)]
                gain[c][(q, k, p)][side] += 100.0 * (_ap(ext, gts, c) - base)
    for d, e, rk, g in zip(test, added, rank, gts):
        for x, r, y in zip(e, rk, match_detections(list(d) + e, g)[len(d):]):
            count[x.category][q, r - 1] += 1
            hits[x.category][q, r - 1] += int(y == 1)
