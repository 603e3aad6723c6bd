"""Objects of one category side by side (books in a row, plates, cups): told apart by their per-frame 3D boxes.

Touching objects of one kind are often detected in one frame with image boxes that overlap (books seen at an
angle), so the extraction's per-frame rule (image boxes apart) lets both into one object, whose averaged centre
then lies between them. Their 3D boxes tell more: two detections of one frame whose boxes are each of a whole
object's size (not a part: a chair's back beside its seat) and whose centres lie apart horizontally (not the
duplicate box the NMS kept, which lifts to the same depth cluster) are two objects (:func:`side_by_side`).
:func:`split_rows` splits a merged object's observations at that evidence: a 1-D k-means of the observations'
centres along the row (the direction the side-by-side pairs' offsets run) into k = 2, 3, ... parts, taking the
smallest k whose parts are at least half the pairs' spacing apart and keep the pairs' two detections apart (a
row of three seen two at a time needs k = 3). A part seen in fewer than ``min_frames`` frames is not split off,
and no split is made when many boxes cover two parts' centres (``span_share``: a long table detected in halves in
some frames is seen whole by one detection in others). :func:`held_apart` is the same test between two objects
(the global merge's ``rows_apart``).
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..config import Config, option
from .extraction import Observation, _yaw_mean

__all__ = ["RowConfig", "side_by_side", "split_rows", "row_evidence_frames", "held_apart"]


@dataclass
class RowConfig(Config):
    """Settings of :func:`split_rows` / :func:`side_by_side`."""

    min_gap: float = option(0.02, ge=0, doc="two boxes of one frame whose centres are less than this (m) apart "
                            "horizontally ... (a duplicate box of one object lifts to the same depth cluster)")
    thin_share: float = option(0.5, ge=0, doc="... or less than this share of the thinner footprint side of the "
                               "two are one object")
    volume_share: float = option(0.25, gt=0, le=1, doc="each box at least this share of the merged object's "
                                 "volume (median box), else one may be a part of it (a chair's back, 0.05 of the "
                                 "chair's volume; two books of a row 0.4-1)")
    min_frames: int = option(2, ge=1, doc="frames with two such boxes needed, and frames each part is seen in")
    span_share: float = option(0.3, ge=0, le=1, doc="a split, or two objects held apart, needs at most this share "
                               "of the boxes to cover the centres of two parts along the row (a long table seen in halves by two detections is seen "
                               "whole by one in other frames; books' boxes fitted more than twice their spacing "
                               "thick are then not split either)")
    max_objects: int = option(4, ge=2, doc="at most this many objects split from one")
    spacing_share: float = option(0.5, gt=0, doc="the parts' centres along the row at least this share of the "
                                  "median distance of the side-by-side pairs apart (an object split in two by "
                                  "its centre noise is not a row) ...")
    together_share: float = option(0.2, ge=0, lt=1, doc="... and at most this share of the side-by-side pairs put "
                                   "in one part (the largest number of parts that passes both is taken)")


def _volume(o: Observation) -> float:
    return float(np.prod(o.box.size))


def side_by_side(a: Observation, b: Observation, whole_volume: float, cfg: RowConfig) -> bool:
    """Are two observations (of one frame, distinct detections) two objects side by side: each box at least
    ``volume_share`` of ``whole_volume`` and their centres apart horizontally by at least the larger of
    ``min_gap`` and ``thin_share`` of the thinner footprint side?"""
    if min(_volume(a), _volume(b)) < cfg.volume_share * whole_volume:
        return False
    d = float(np.hypot(a.box.center[0] - b.box.center[0], a.box.center[1] - b.box.center[1]))
    thin = min(min(a.box.size[:2]), min(b.box.size[:2]))
    return d >= max(cfg.min_gap, cfg.thin_share * thin)


def _detection(o: Observation) -> tuple:
    """The detection an observation comes from: its frame and image box (its 3D centre when none is known)."""
    return o.frame, o.box2d if o.box2d is not None else tuple(o.box.center)


def _distinct(obs: Sequence[Observation]) -> list[Observation]:
    """One observation per detection (frame, image box): overlapping groups give a frame's detection twice."""
    seen, out = set(), []
    for o in obs:
        key = _detection(o)
        if key not in seen:
            seen.add(key)
            out.append(o)
    return out


def _median_volume(obs: Sequence[Observation]) -> float:
    return float(np.prod(np.median(np.array([sorted(o.box.size[:2]) + [o.box.size[2]] for o in obs]), axis=0)))


def _pairs(obs: Sequence[Observation], whole: float, cfg: RowConfig) -> dict[int, list[tuple[int, int]]]:
    """Frame -> index pairs (into ``obs``) of its observations that are side by side."""
    by_frame: dict[int, list[int]] = {}
    for k, o in enumerate(obs):
        by_frame.setdefault(o.frame, []).append(k)
    out = {}
    for f, idx in by_frame.items():
        if len(idx) >= 2:
            pp = [(i, j) for i, j in itertools.combinations(idx, 2) if side_by_side(obs[i], obs[j], whole, cfg)]
            if pp:
                out[f] = pp
    return out


def row_evidence_frames(a: Sequence[Observation], b: Sequence[Observation], cfg: RowConfig) -> int:
    """In how many frames an observation of ``a`` and a distinct one of ``b`` are side by side (the merged volume:
    the median box of both)."""
    a, b = _distinct(a), _distinct(b)
    fb: dict[int, list[Observation]] = {}
    for o in b:
        fb.setdefault(o.frame, []).append(o)
    both = [o for o in a if o.frame in fb]
    if not both:
        return 0
    whole = _median_volume(list(a) + list(b))
    # a detection of ``b`` that is also one of ``a`` is no evidence; without image boxes, none of a frame is
    # known to be another detection (hand-made observations: a node's parts then join as before)
    keys = {(o.frame, o.box2d) for o in a}
    return len({o.frame for o in both for q in fb[o.frame]
                if (q.frame, q.box2d) not in keys and side_by_side(o, q, whole, cfg)})


def _half_extent(o: Observation, angle: float) -> float:
    """Half the footprint's extent of ``o``'s box along the horizontal direction ``angle``."""
    r = o.box.yaw - angle
    return 0.5 * (abs(o.box.size[0] * math.cos(r)) + abs(o.box.size[1] * math.sin(r)))


def held_apart(a: Sequence[Observation], b: Sequence[Observation], cfg: RowConfig) -> bool:
    """Are two objects' observations two objects side by side: side by side (:func:`row_evidence_frames`) in
    ``min_frames`` frames, and at most ``span_share`` of the boxes of both covering both objects' centres along
    the line between them (halves of a long table detected apart in some frames are seen whole in others)?"""
    if row_evidence_frames(a, b, cfg) < cfg.min_frames:
        return False
    both = _distinct(list(a) + list(b))
    ca, cb = (np.mean([o.box.center[:2] for o in s], axis=0) for s in (a, b))
    d = cb - ca
    if float(np.hypot(*d)) < 1e-9:
        return False
    ang = math.atan2(d[1], d[0])
    u = d / np.hypot(*d)
    lo, hi = sorted((float(ca @ u), float(cb @ u)))
    spans = sum(1 for o in both if float(np.asarray(o.box.center[:2]) @ u) - _half_extent(o, ang) <= lo
                and hi <= float(np.asarray(o.box.center[:2]) @ u) + _half_extent(o, ang))
    return spans <= cfg.span_share * len(both)


def _kmeans_1d(x: np.ndarray, w: np.ndarray, k: int) -> np.ndarray:
    """Labels 0..k-1 (in order along x) of a weighted 1-D k-means started at the k weighted quantiles."""
    order = np.argsort(x, kind="stable")
    cum = np.cumsum(w[order]) / w.sum()
    c = np.array([x[order][min(int(np.searchsorted(cum, (i + 0.5) / k)), len(x) - 1)] for i in range(k)], float)
    lab = np.zeros(len(x), dtype=int)
    for it in range(50):
        new = np.abs(x[:, None] - c[None]).argmin(1)
        if it and (new == lab).all():
            break
        lab = new
        for s in range(k):
            if (lab == s).any():
                c[s] = float((w[lab == s] * x[lab == s]).sum() / w[lab == s].sum())
    rank = np.argsort(np.argsort(c, kind="stable"), kind="stable")
    return rank[lab]


def _row_axis(offsets: np.ndarray, yaws: Sequence[float]) -> np.ndarray:
    """Of the two footprint axes of the observations' mean yaw (objects of a row stand parallel, side by side
    along one of them), the one the offsets of the side-by-side pairs mostly run along (a centre's noise along a
    book's long side - partial views - would tilt a direction fitted to the offsets themselves)."""
    y = _yaw_mean(yaws, np.ones(len(yaws)))
    axes = np.array([[math.cos(y), math.sin(y)], [-math.sin(y), math.cos(y)]])
    return axes[int(np.argmax(((offsets @ axes.T) ** 2).sum(0)))]


def split_rows(obs: Sequence[Observation], cfg: RowConfig | None = None) -> list[list[Observation]]:
    """The observations of one merged object split into the objects side by side they hold (module docstring);
    ``[obs]`` when there is no such evidence."""
    cfg = cfg or RowConfig()
    obs = list(obs)
    uniq = _distinct(obs)
    if len(uniq) < 2 * cfg.min_frames:
        return [obs]
    pairs = _pairs(uniq, _median_volume(uniq), cfg)
    if len(pairs) < cfg.min_frames:
        return [obs]
    links = [p for pp in pairs.values() for p in pp]
    xy = np.array([o.box.center[:2] for o in uniq], dtype=float)
    w = np.array([max(o.score, 1e-3) for o in uniq])
    axis = _row_axis(np.array([xy[j] - xy[i] for i, j in links]), [o.box.yaw for o in uniq])
    x = xy @ axis
    # each box's footprint extent along the row: a box that covers two parts' centres saw them as one object
    half = np.array([_half_extent(o, math.atan2(axis[1], axis[0])) for o in uniq])
    spacing = float(np.median([abs(x[j] - x[i]) for i, j in links]))
    best = None
    for k in range(2, cfg.max_objects + 1):  # the fewest parts that keep the pairs apart
        lab = _kmeans_1d(x, w, k)
        if len(set(lab.tolist())) < k or min(len({uniq[i].frame for i in np.flatnonzero(lab == s)})
                                             for s in range(k)) < cfg.min_frames:
            continue
        c = np.array([float((w[lab == s] * x[lab == s]).sum() / w[lab == s].sum()) for s in range(k)])
        together = sum(lab[i] == lab[j] for i, j in links)
        spans = sum(bool(np.any((x[i] - half[i] <= c[:-1]) & (c[1:] <= x[i] + half[i]))) for i in range(len(x)))
        if float(np.diff(c).min()) >= max(cfg.min_gap, cfg.spacing_share * spacing) \
                and together <= cfg.together_share * len(links) and spans <= cfg.span_share * len(x):
            best = lab
            break
    if best is None:
        return [obs]
    side = {_detection(o): int(s) for o, s in zip(uniq, best)}
    # the copies of a detection that overlapping groups gave go with the detection's part
    return [p for p in ([o for o in obs if side[_detection(o)] == s] for s in range(int(best.max()) + 1)) if p]
