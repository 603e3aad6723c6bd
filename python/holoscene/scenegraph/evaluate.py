"""Scene graph against a ground-truth graph (the seed's Table II): object and relation precision/recall/F1.

Matching: predicted and GT objects of the same category are paired one to one by the Hungarian assignment on
their 3D centre distance, and a pair counts only when the distance is at most ``max(min_gate, gate_fraction x
the GT box diagonal)`` (0.3 m or half the diagonal by default). A predicted object is a true positive when it is
paired; precision = TP / predicted objects, recall = TP / GT objects. A predicted object-object relation is a true
positive when both its ends are paired and the GT graph holds a relation of the same type between the paired GT
objects (in the same direction for support and parent; either direction for adjacency). Relations that touch
rooms (doorways) are left out on both sides. Room membership is scored apart (:func:`evaluate_rooms`): predicted
rooms are paired one to one with GT rooms (Hungarian on the number of matched objects they share), and a matched
object is in the right room when its predicted room is paired with its GT object's room (an object in a predicted
room left without a GT partner, e.g. one half of an over-split room, is in a wrong room).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .model import SceneGraph

__all__ = ["MatchConfig", "match_objects", "evaluate_graph", "evaluate_rooms", "prf"]


@dataclass
class MatchConfig:
    """Gating of a predicted object to a GT one: centre distance at most max(min_gate, gate_fraction x the GT
    box diagonal), in metres."""
    min_gate: float = 0.3
    gate_fraction: float = 0.5


def prf(tp: int, n_pred: int, n_gt: int) -> dict:
    """Precision, recall and F1 (rounded to 1e-4) of ``tp`` hits among ``n_pred`` predictions and ``n_gt`` GT
    items."""
    p = tp / n_pred if n_pred else 0.0
    r = tp / n_gt if n_gt else 0.0
    f = 2 * p * r / (p + r) if p + r else 0.0
    return {"precision": round(p, 4), "recall": round(r, 4), "f1": round(f, 4), "tp": tp, "predicted": n_pred,
            "gt": n_gt}


def match_objects(pred: SceneGraph, gt: SceneGraph, config: MatchConfig | None = None) -> dict[str, str]:
    """Predicted object id -> GT object id (module docstring)."""
    from scipy.optimize import linear_sum_assignment

    cfg = config or MatchConfig()
    out: dict[str, str] = {}
    cats = {o.category for o in pred.objects.values()} & {o.category for o in gt.objects.values()}
    for c in sorted(cats):
        P = [o for o in pred.objects.values() if o.category == c]
        G = [o for o in gt.objects.values() if o.category == c]
        D = np.linalg.norm(np.array([o.box.center for o in P])[:, None, :] - np.array([o.box.center for o in G])[None],
                           axis=2)
        gate = np.array([max(cfg.min_gate, cfg.gate_fraction * float(np.linalg.norm(g.box.size))) for g in G])
        cost = np.where(D <= gate[None, :], D, 1e6)
        rows, cols = linear_sum_assignment(cost)
        for r, k in zip(rows, cols):
            if cost[r, k] < 1e6:
                out[P[r].id] = G[k].id
    return out


def _relation_keys(g: SceneGraph, mapping: dict[str, str] | None = None) -> set:
    keys = set()
    for r in g.relations:
        if r.source not in g.objects or r.target not in g.objects:
            continue
        s, t = r.source, r.target
        if mapping is not None:
            if s not in mapping or t not in mapping:
                keys.add(("unmatched", r.type, s, t))
                continue
            s, t = mapping[s], mapping[t]
        keys.add((r.type, frozenset((s, t))) if r.type == "adjacency" else (r.type, s, t))
    return keys


def evaluate_graph(pred: SceneGraph, gt: SceneGraph, config: MatchConfig | None = None) -> dict:
    """``{"object": {precision, recall, f1, tp, predicted, gt}, "relation": {...}}``."""
    m = match_objects(pred, gt, config)
    obj = prf(len(m), len(pred.objects), len(gt.objects))
    gt_keys = _relation_keys(gt)
    pred_list = [r for r in pred.relations if r.source in pred.objects and r.target in pred.objects]
    pred_keys = _relation_keys(pred, m)
    tp = len(pred_keys & gt_keys)
    rel = prf(tp, len(pred_list), len(gt_keys))
    per_type = {}
    for t in ("support", "parent", "adjacency"):
        pk = {k for k in pred_keys if k[0] == t or (k[0] == "unmatched" and k[1] == t)}
        gk = {k for k in gt_keys if k[0] == t}
        per_type[t] = prf(len(pk & gk), len(pk), len(gk))
    rel["by_type"] = per_type
    return {"object": obj, "relation": rel}


def evaluate_rooms(pred: SceneGraph, gt: SceneGraph, config: MatchConfig | None = None,
                   mapping: dict[str, str] | None = None) -> dict:
    """``{"predicted", "gt", "matched", "wrong_room", "membership"}``: room counts, matched objects (module
    docstring), those in a wrong room, and the share in the right one (1.0 without matched objects)."""
    from scipy.optimize import linear_sum_assignment

    m = match_objects(pred, gt, config) if mapping is None else mapping
    pairs = [(pred.objects[p].room, gt.objects[g].room) for p, g in m.items()
             if p in pred.objects and g in gt.objects]
    prooms = sorted({a for a, _ in pairs}, key=str)
    grooms = sorted({b for _, b in pairs}, key=str)
    shared = np.zeros((len(prooms), len(grooms)))
    for a, b in pairs:
        shared[prooms.index(a), grooms.index(b)] += 1
    partner = {}
    if len(pairs):
        rows, cols = linear_sum_assignment(-shared)
        partner = {prooms[r]: grooms[k] for r, k in zip(rows, cols) if shared[r, k] > 0}
    right = sum(1 for a, b in pairs if partner.get(a) == b)
    return {"predicted": len(pred.rooms), "gt": len(gt.rooms), "matched": len(pairs),
            "wrong_room": len(pairs) - right, "membership": round(right / len(pairs), 4) if pairs else 1.0}
