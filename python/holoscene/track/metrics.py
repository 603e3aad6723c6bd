"""Tracking metrics on image boxes: CLEAR-MOT (MOTA, MOTP, ID switches), IDF1 and HOTA.

Input per frame: GT ids and boxes, hypothesis (track) ids and boxes, and optional *ignored* GT boxes (too small,
too occluded, cut by the image edge): tracks matched to an ignored box (IoU >= ``iou``, Hungarian) are removed
before scoring and the ignored boxes count as nothing (the usual MOT preprocessing). Then, following the
reference implementations (checked against motmetrics and TrackEval in ``tests/python/test_track_metrics.py``):

* CLEAR-MOT (motmetrics' ``MOTAccumulator``): a GT keeps its previous hypothesis while their IoU >= ``iou``; the
  rest are matched by Hungarian on ``1 - IoU``; a GT matched to another hypothesis than last time is an ID switch.
  ``MOTA = 1 - (FN + FP + IDSW) / GT``, ``MOTP`` = mean IoU of the matches (motmetrics reports ``1 - MOTP``).
* IDF1: one global assignment of GT trajectories to hypothesis trajectories maximising the frames where the two
  overlap (IoU >= ``iou``); ``IDF1 = 2 IDTP / (GT + hypotheses)``.
* HOTA (TrackEval): for alpha = 0.05 .. 0.95, per frame a Hungarian matching on the global alignment score times
  IoU, matches with IoU >= alpha; ``HOTA_alpha = sqrt(DetA AssA)``; HOTA = their mean.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from .._validation import check_memory

__all__ = ["FrameBoxes", "iou_matrix", "remove_ignored", "clear_mot", "identity", "hota", "tracking_metrics"]

_EPS = np.finfo(float).eps


@dataclass
class FrameBoxes:
    """Ids (n,) and boxes (n, 4) [x0, y0, x1, y1] of one frame."""

    ids: np.ndarray
    boxes: np.ndarray

    def __post_init__(self) -> None:
        self.ids = np.asarray(self.ids).reshape(-1)
        self.boxes = np.asarray(self.boxes, np.float64).reshape(-1, 4)
        if len(self.ids) != len(self.boxes):
            raise ValueError(f"ids and boxes must have the same length, got {len(self.ids)} and {len(self.boxes)}")
        if not np.isfinite(self.boxes).all():
            raise ValueError("boxes must be finite")


def iou_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(n, m) IoU of boxes [x0, y0, x1, y1]."""
    a = np.asarray(a, np.float64).reshape(-1, 4)
    b = np.asarray(b, np.float64).reshape(-1, 4)
    iw = np.clip(np.minimum(a[:, None, 2], b[None, :, 2]) - np.maximum(a[:, None, 0], b[None, :, 0]), 0, None)
    ih = np.clip(np.minimum(a[:, None, 3], b[None, :, 3]) - np.maximum(a[:, None, 1], b[None, :, 1]), 0, None)
    inter = iw * ih
    area_a = (a[:, 2] - a[:, 0]) * (a[:, 3] - a[:, 1])
    area_b = (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])
    union = area_a[:, None] + area_b[None, :] - inter
    return np.where(union > 0, inter / np.where(union > 0, union, 1.0), 0.0)


def remove_ignored(hyp: FrameBoxes, ignored: np.ndarray, iou: float = 0.5, gt: FrameBoxes | None = None) -> FrameBoxes:
    """``hyp`` without the boxes matched to an ignored GT box: one Hungarian matching of the hypotheses to the
    regular and the ignored GT boxes together (IoU >= ``iou``), so a track on a counted object is never removed
    for overlapping an ignored neighbour."""
    ign = np.asarray(ignored, np.float64).reshape(-1, 4)
    if not len(ign) or not len(hyp.ids):
        return hyp
    allgt = ign if gt is None or not len(gt.ids) else np.vstack([gt.boxes, ign])
    n_reg = len(allgt) - len(ign)
    sim = iou_matrix(allgt, hyp.boxes)
    rows, cols = linear_sum_assignment(-np.where(sim >= iou - _EPS, sim, 0.0))
    drop = [c for r, c in zip(rows, cols) if r >= n_reg and sim[r, c] >= iou - _EPS]
    keep = np.setdiff1d(np.arange(len(hyp.ids)), drop)
    return FrameBoxes(hyp.ids[keep], hyp.boxes[keep])


def clear_mot(gt: list[FrameBoxes], hyp: list[FrameBoxes], iou: float = 0.5) -> dict:
    """CLEAR-MOT as motmetrics' MOTAccumulator computes it (module docstring)."""
    last: dict = {}
    n_gt = fn = fp = sw = tp = 0
    iou_sum = 0.0
    for g, h in zip(gt, hyp):
        n_gt += len(g.ids)
        sim = iou_matrix(g.boxes, h.boxes)
        ok = sim >= iou - _EPS
        used_g = np.zeros(len(g.ids), bool)
        used_h = np.zeros(len(h.ids), bool)
        hid_index = {hid: j for j, hid in enumerate(h.ids.tolist())}
        for i, o in enumerate(g.ids.tolist()):
            j = hid_index.get(last.get(o, None), None) if o in last else None
            if j is not None and ok[i, j] and not used_h[j]:
                used_g[i] = used_h[j] = True
                tp += 1
                iou_sum += sim[i, j]
        gi, hj = np.flatnonzero(~used_g), np.flatnonzero(~used_h)
        if len(gi) and len(hj):
            sub = 1.0 - sim[np.ix_(gi, hj)]
            valid = ok[np.ix_(gi, hj)]
            rows, cols = linear_sum_assignment(np.where(valid, sub, 1e6))
            for r, c in zip(rows, cols):
                if not valid[r, c]:
                    continue
                i, j = gi[r], hj[c]
                o, hid = g.ids[i].item(), h.ids[j].item()
                if o in last and last[o] != hid:
                    sw += 1
                last[o] = hid
                used_g[i] = used_h[j] = True
                tp += 1
                iou_sum += sim[i, j]
        fn += int((~used_g).sum())
        fp += int((~used_h).sum())
    return {"mota": 1.0 - (fn + fp + sw) / n_gt if n_gt else float("nan"),
            "motp": iou_sum / tp if tp else float("nan"), "id_switches": sw, "num_matches": tp,
            "num_false_positives": fp, "num_misses": fn, "num_objects": n_gt}


def _dense_ids(frames: list[FrameBoxes]) -> tuple[list[np.ndarray], int]:
    index: dict = {}
    out = []
    for f in frames:
        out.append(np.array([index.setdefault(v, len(index)) for v in f.ids.tolist()], np.int64))
    return out, len(index)


def _check_id_budget(what: str, ng: int, nh: int, matrices: int) -> None:
    """The (ground-truth ids x hypothesis ids) float64 matrices a metric allocates, against the memory budget
    (a track file with 10^5 distinct ids on both sides would ask for terabytes)."""
    check_memory(f"{what}: {matrices} matrices of gt ids x hyp ids = {ng} x {nh} (float64)", 8.0 * matrices * ng * nh)


def identity(gt: list[FrameBoxes], hyp: list[FrameBoxes], iou: float = 0.5) -> dict:
    """IDF1, IDP, IDR (module docstring)."""
    g_ids, ng = _dense_ids(gt)
    h_ids, nh = _dense_ids(hyp)
    _check_id_budget("identity", ng, nh, 3)  # counts, its negation and the assignment's working copy
    counts = np.zeros((ng, nh))
    n_g = sum(len(f.ids) for f in gt)
    n_h = sum(len(f.ids) for f in hyp)
    for g, h, gi, hi in zip(gt, hyp, g_ids, h_ids):
        if len(gi) and len(hi):
            ok = iou_matrix(g.boxes, h.boxes) >= iou - _EPS
            r, c = np.nonzero(ok)
            np.add.at(counts, (gi[r], hi[c]), 1)
    idtp = 0.0
    if ng and nh:
        rows, cols = linear_sum_assignment(-counts)
        idtp = float(counts[rows, cols].sum())
    return {"idf1": 2 * idtp / (n_g + n_h) if n_g + n_h else float("nan"),
            "idp": idtp / n_h if n_h else float("nan"), "idr": idtp / n_g if n_g else float("nan")}


ALPHAS = np.arange(0.05, 0.99, 0.05)


def hota(gt: list[FrameBoxes], hyp: list[FrameBoxes]) -> dict:
    """HOTA, DetA, AssA, LocA averaged over alpha (TrackEval's algorithm, module docstring)."""
    g_ids, ng = _dense_ids(gt)
    h_ids, nh = _dense_ids(hyp)
    n_g = sum(len(f.ids) for f in gt)
    n_h = sum(len(f.ids) for f in hyp)
    if n_g == 0 or n_h == 0:
        return {"hota": 0.0, "deta": 0.0, "assa": 0.0, "loca": 1.0}
    _check_id_budget("hota", ng, nh, len(ALPHAS) + 4)  # a match count per alpha, pot, gas and temporaries
    sims = [iou_matrix(g.boxes, h.boxes) for g, h in zip(gt, hyp)]
    pot = np.zeros((ng, nh))
    gcount = np.zeros((ng, 1))
    hcount = np.zeros((1, nh))
    for s, gi, hi in zip(sims, g_ids, h_ids):
        den = s.sum(0)[None, :] + s.sum(1)[:, None] - s
        siou = np.zeros_like(s)
        mask = den > 0 + _EPS
        siou[mask] = s[mask] / den[mask]
        pot[gi[:, None], hi[None, :]] += siou
        gcount[gi] += 1
        hcount[0, hi] += 1
    gas = pot / (gcount + hcount - pot)
    A = len(ALPHAS)
    tp, fn, fp, loc = np.zeros(A), np.zeros(A), np.zeros(A), np.zeros(A)
    matches = [np.zeros_like(pot) for _ in range(A)]
    for s, gi, hi in zip(sims, g_ids, h_ids):
        if not len(gi):
            fp += len(hi)
            continue
        if not len(hi):
            fn += len(gi)
            continue
        rows, cols = linear_sum_assignment(-(gas[gi[:, None], hi[None, :]] * s))
        for a, alpha in enumerate(ALPHAS):
            m = s[rows, cols] >= alpha - _EPS
            r, c = rows[m], cols[m]
            tp[a] += len(r)
            fn[a] += len(gi) - len(r)
            fp[a] += len(hi) - len(r)
            if len(r):
                loc[a] += s[r, c].sum()
                matches[a][gi[r], hi[c]] += 1
    assa = np.array([np.sum(mc * (mc / np.maximum(1, gcount + hcount - mc))) / max(1.0, t)
                     for mc, t in zip(matches, tp)])
    deta = tp / np.maximum(1, tp + fn + fp)
    loca = np.maximum(1e-10, loc) / np.maximum(1e-10, tp)
    h = np.sqrt(deta * assa)
    return {"hota": float(h.mean()), "deta": float(deta.mean()), "assa": float(assa.mean()),
            "loca": float(loca.mean())}


def tracking_metrics(gt: list[FrameBoxes], hyp: list[FrameBoxes], ignored: list[np.ndarray] | None = None,
                     iou: float = 0.5) -> dict:
    """All of the above: ``{"mota", "motp", "idf1", "hota", "id_switches", ...}`` (rates in [0, 1] except MOTA,
    which is negative when the errors outnumber the objects)."""
    if len(gt) != len(hyp):
        raise ValueError(f"gt and hyp must have one entry per frame, got {len(gt)} and {len(hyp)}")
    if ignored is not None:
        if len(ignored) != len(gt):
            raise ValueError(f"ignored must have one entry per frame, got {len(ignored)} for {len(gt)} frames")
        hyp = [remove_ignored(h, ig, iou, g) for h, ig, g in zip(hyp, ignored, gt)]
    out = clear_mot(gt, hyp, iou)
    out.update(identity(gt, hyp, iou))
    out.update(hota(gt, hyp))
    return out
