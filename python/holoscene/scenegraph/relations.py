"""Geometric relations between upright 3D boxes (system B; docs/equations.md, "Scene graph relations").

* **support** (eq. 8-9): P_S(o1 on o2) = P_xy * P_h. P_xy is the fraction of points sampled on o1's footprint
  that fall inside o2's footprint; P_h = cos(pi h_e / (2 H_T)) for h_e < H_T (else 0), h_e = |bottom(o1) -
  top(o2)| the gap between o1's lower surface and o2's top, H_T the supported object's height by default but at
  least ``contact_tolerance``: boxes fitted to depth are a few centimetres off at a contact (the points of what
  rests on a desk join the desk's cluster and raise its top), and a 1 cm phone's own height would leave no room
  for that. A candidate's bottom lies less than max(its height, ``contact_tolerance``) below o2's top. An
  object inside a container rests on one of its boards, not on its top: there the support probability is the
  containment fraction (the board is part of the container; docs/scene_graph_schema.md). Inside means mostly within the container's box,
  its top ``inside_margin`` below the container's and its bottom more than ``contact_tolerance`` below it (a
  keyboard on a desk whose fitted top is too high is on it, not in it). The floor (z = 0 in the world frame,
  P_xy = 1) is a candidate supporter as well: an object for which it is at least as probable as every object
  gets no supporter. An object above the floor under which no candidate's footprint lies rests on a candidate
  whose footprint grown by ``support_reach`` reaches it, with ``reach_weight`` times eq. 8-9 against the grown
  footprint: a counter's box fitted to what the camera saw from the front covers only its front half.
  With the priors and ``reach_over_unlikely`` (off) such a supporter within reach also replaces the one found
  under the object when its probability x prior is larger: a bottle beside a desk fitted to part of its top
  stands on the desk, not on the phone its box touches.
  With the S-AOG priors (``relation_prior``, :func:`category_prior`) the candidate supporters are ranked by
  probability x the prior that the object's category rests on theirs (a bottle is on the counter, not in the
  fridge whose fitted box reaches over it), and a box mostly within another with its bottom more than
  ``contact_tolerance`` below that one's top is read by the priors' share of containment among the pair's
  supports: contents when it is at least 1/2 (a book in a shelf whose fitted top is a little low), else resting
  on a top fitted too high (a cup on a counter whose box took in what stands on it), with the containment
  fraction as probability either way; pairs the priors never related keep the geometric rule.
  A second support pass (``tops_from_carried``) lowers each supporter's top to the median bottom of what the
  first pass put on it, when that is below the fitted top (what stands on a desk joins the desk's cluster and
  raises its fitted top; the bottoms of the things on it are where the top is); ``tops_skip_contents`` (off)
  leaves out what the priors call contents of it (those stand on its boards).
* **parent** (containment): the fraction of points sampled in o1's volume that lie inside o2's box (at least
  ``containment_threshold``, with o1's top below o2's top, so a thin object lying on a desk is not "in" it).
* **adjacency**: each object to its nearest object of the same level (both standing on the floor, or both
  carried by something: a supporter was found or the bottom is above ``floor_height``), support/parent pairs
  excepted, within ``adjacency_max_gap``; the seed's "closest" rule. Gaps within ``adjacency_tie`` of the
  smallest are a tie, broken by the nearest centre (touching objects all have gap 0; the simulator's ground
  truth uses the same rule). Word: "next to" below ``next_to_gap``, else "near". With the objects' categories
  and ``adjacency_overlap`` (off) an object of the same category whose box holds more than that fraction of the
  smaller box is not a candidate: solid objects do not interpenetrate, so that is one object fitted twice (a
  chair under a table may overlap it: other categories are not tested). :func:`adjacency_relations` is the
  adjacency step alone, given the supporters; with ``adjacency_after_map`` (on) the MAP parse
  (:func:`.assemble.parse_objects`) runs it again among the objects MAP kept, so a fake MAP drops is nobody's
  nearest (before, its neighbour's only pair went with it).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from ..config import Config, option
from .model import Box3D

__all__ = ["RelationConfig", "GeometricRelation", "support_probability", "floor_support_probability",
           "containment", "box_gap", "nearest_by_gap", "category_prior", "RelationPrior",
           "compute_relations", "adjacency_relations", "footprint_samples", "volume_samples"]

_GRID = 9  # samples per axis on a footprint / in a volume (deterministic, no seed needed)


@dataclass
class RelationConfig(Config):
    """Settings of :func:`compute_relations`."""

    support_threshold: float = option(0.05, ge=0, le=1, doc="support candidates below this are dropped")
    containment_threshold: float = option(0.5, gt=0, le=1, doc="volume fraction inside a container for parent")
    inside_margin: float = option(0.03, ge=0, doc="a contained object's top is this far below the container's top")
    h_t: float | None = option(None, gt=0, doc="H_T of eq. 9 in metres (default: the supported object's height)")
    contact_tolerance: float = option(0.1, ge=0, doc="H_T is at least this; a supported bottom may lie this far "
                                      "below the supporter's fitted top (m)")
    adjacency_max_gap: float = option(1.5, gt=0, doc="no adjacency beyond this gap between boxes (m)")
    next_to_gap: float = option(0.5, gt=0, doc="adjacency word 'next to' below this gap, 'near' above")
    adjacency_tie: float = option(0.02, ge=0, doc="gaps this close to the smallest are a tie: nearest centre wins")
    adjacency_after_map: bool = option(True, doc="with MAP: adjacency recomputed among the objects MAP kept "
                                       "(a dropped fake is nobody's nearest), then filtered by MAP again")
    adjacency_overlap: float = option(0.0, ge=0, le=1, doc="with categories: an object of the same category "
                                      "whose box holds more than this fraction of the smaller box is that object "
                                      "seen twice, not its neighbour (0: off)")
    floor_height: float = option(0.1, ge=0, doc="objects whose bottom is below this z stand on the floor")
    support_reach: float = option(0.3, ge=0, doc="an object with no supporter under it rests on one whose "
                                  "footprint grown by this (m) reaches it: large furniture's boxes are often "
                                  "partial (0: off)")
    tops_from_carried: bool = option(True, doc="a second support pass with each supporter's top at the median "
                                     "bottom of what the first pass put on it, when that is lower")
    reach_weight: float = option(0.5, gt=0, le=1, doc="factor on the probability of such a reached support")
    tops_skip_contents: bool = option(False, doc="with the priors: the second support pass leaves out what the "
                                      "priors call contents of a supporter (they stand on its boards)")
    reach_over_unlikely: bool = option(False, doc="with the priors: a supporter within reach replaces the one "
                                       "under an object when probability x prior is larger (a bottle beside a "
                                       "partly fitted desk is on the desk, not on the phone under it)")


@dataclass
class GeometricRelation:
    """``subject <type> object`` (model.py directions) with its geometric probability."""

    subject: int
    object: int
    type: str
    probability: float
    specific: str


def _local(box: Box3D, pts_xy: np.ndarray) -> np.ndarray:
    c, s = math.cos(box.yaw), math.sin(box.yaw)
    d = pts_xy - np.asarray(box.center[:2])
    return np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=1)


def footprint_samples(box: Box3D, n: int = _GRID) -> np.ndarray:
    """(n*n, 2) world xy points on a regular grid over the box footprint (cell centres)."""
    g = (np.arange(n) + 0.5) / n - 0.5
    u, v = np.meshgrid(g * box.size[0], g * box.size[1])
    c, s = math.cos(box.yaw), math.sin(box.yaw)
    x, y = u.ravel(), v.ravel()
    return np.stack([box.center[0] + c * x - s * y, box.center[1] + s * x + c * y], axis=1)


def volume_samples(box: Box3D, n: int = _GRID) -> np.ndarray:
    """(n^3, 3) world points on a regular grid inside the box."""
    xy = footprint_samples(box, n)
    g = (np.arange(n) + 0.5) / n - 0.5
    z = box.center[2] + g * box.size[2]
    return np.concatenate([np.repeat(xy, n, axis=0), np.tile(z, len(xy))[:, None]], axis=1)


def _inside_xy(box: Box3D, pts_xy: np.ndarray) -> np.ndarray:
    loc = _local(box, pts_xy)
    return (np.abs(loc[:, 0]) <= 0.5 * box.size[0]) & (np.abs(loc[:, 1]) <= 0.5 * box.size[1])


def containment(inner: Box3D, outer: Box3D) -> float:
    """Fraction of ``inner``'s volume samples inside ``outer``."""
    p = volume_samples(inner)
    inz = np.abs(p[:, 2] - outer.center[2]) <= 0.5 * outer.size[2]
    return float(np.mean(_inside_xy(outer, p[:, :2]) & inz))


def support_probability(upper: Box3D, lower: Box3D, h_t: float | None = None, min_h_t: float = 0.0) -> float:
    """Eq. 8-9: P_S(upper on lower) = P_xy * P_h with H_T = max(``h_t`` or upper's height, ``min_h_t``)."""
    p_xy = float(np.mean(_inside_xy(lower, footprint_samples(upper))))
    if p_xy == 0.0:
        return 0.0
    H = max(float(h_t) if h_t is not None else upper.size[2], min_h_t)
    return p_xy * _p_h(abs(upper.bottom - lower.top), H)


def _p_h(h_e: float, H: float) -> float:
    """Eq. 9's height term."""
    return math.cos(math.pi * h_e / (2.0 * H)) if h_e < H else 0.0


def floor_support_probability(box: Box3D, h_t: float | None = None, min_h_t: float = 0.0) -> float:
    """Eq. 8-9 with the floor (z = 0, unbounded: P_xy = 1) as the supporter."""
    return _p_h(abs(box.bottom), max(float(h_t) if h_t is not None else box.size[2], min_h_t))


def box_gap(a: Box3D, b: Box3D) -> float:
    """Gap between two boxes' axis-aligned bounds (0 when they touch or overlap)."""
    ca, cb = a.corners(), b.corners()
    gap = np.clip(np.maximum(ca.min(0), cb.min(0)) - np.minimum(ca.max(0), cb.max(0)), 0, None)
    return float(np.linalg.norm(gap))


def nearest_by_gap(box: Box3D, others: Sequence[Box3D], tie: float) -> tuple[int, float]:
    """(index into ``others``, gap) of the box nearest ``box`` by :func:`box_gap`; gaps within ``tie`` of the
    smallest count as equal and the nearest centre wins among them (a row of touching books has gap 0 on both
    sides of each). (-1, inf) without others."""
    if not others:
        return -1, math.inf
    gaps = np.array([box_gap(box, o) for o in others])
    close = np.flatnonzero(gaps <= gaps.min() + tie)
    c = np.asarray(box.center)
    k = int(close[np.argmin([np.linalg.norm(np.asarray(others[j].center) - c) for j in close])])
    return k, float(gaps[k])


def _one_object(i: int, j: int, boxes: Sequence[Box3D], categories: Sequence[str], overlap: float) -> bool:
    """Objects i and j are of one category and more than ``overlap`` of the smaller box lies in the other: two
    solid objects cannot interpenetrate, so they are one seen twice (a chair under a table may: other
    categories are not tested)."""
    if categories[i] != categories[j]:
        return False
    a, b = (boxes[i], boxes[j]) if np.prod(boxes[i].size) <= np.prod(boxes[j].size) else (boxes[j], boxes[i])
    return containment(a, b) > overlap


#: relation_prior(i, type, j): prior that object i has a ``type`` relation to object j (``inside_share`` too)
RelationPrior = Callable[[int, str, int], float]


def category_prior(categories: Sequence[str], priors) -> RelationPrior | None:
    """A :data:`RelationPrior` from the S-AOG priors (:class:`.priors.ScenePriors`, all scene types) of the
    objects' categories: ``prior(i, "support", j)`` the prior that an i-category object rests on a j-category
    one, ``prior(i, "inside_share", j)`` the share of those supports that are containment (a book in a shelf
    1, a cup on a counter 0), or -1 when either category is unknown to the priors or they never saw the pair in a
    support relation. None without priors."""
    if priors is None:
        return None
    cache: dict[tuple[str, str, str], float] = {}

    def prior(i: int, kind: str, j: int) -> float:
        a, b = categories[i], categories[j]
        key = (a, kind, b)
        if key not in cache:
            if kind == "inside_share":
                known = priors.knows(a) and priors.knows(b)
                x_in, _ = priors.relation_counts_of(a, "parent", b) if known else (0, 0)
                x_on, _ = priors.relation_counts_of(a, "support", b) if known else (0, 0)
                cache[key] = x_in / x_on if known and x_on > 0 else -1.0
            else:
                cache[key] = priors.relation_probability(None, a, kind, b)
        return cache[key]
    return prior


def _support_candidate(i: int, j: int, boxes: Sequence[Box3D], cfg: RelationConfig,
                       relation_prior: RelationPrior | None) -> tuple[float, str | None]:
    """(probability, "inside" | "on") of box i resting on / in box j, (0, None) when it cannot."""
    bi, bj, tol = boxes[i], boxes[j], cfg.contact_tolerance
    inside = containment(bi, bj)
    # Deep in j: mostly within its box, its bottom clearly below j's top (a keyboard on a desk pokes out).
    deep = inside >= cfg.containment_threshold and bj.size[2] > bi.size[2] and bi.bottom < bj.top - tol
    share = relation_prior(i, "inside_share", j) if deep and relation_prior is not None else -1.0
    if share >= 0:
        # The priors tell contents (a book whose shelf's fitted top is a little low) from an object on a top
        # fitted too high (what rests on a counter joins its cluster); either way it rests on j.
        return inside, "inside" if share >= 0.5 else "on"
    if deep and bi.top < bj.top - cfg.inside_margin:
        return inside, "inside"
    if bi.bottom > bj.top - max(bi.size[2], tol) and bi.bottom >= bj.center[2]:
        # o1 rests on o2's top: its bottom near or above that top (less than o1's height or the tolerance below
        # it), in o2's upper half.
        return support_probability(bi, bj, cfg.h_t, tol), "on"
    return 0.0, None


def _reached_supporter(i: int, boxes: Sequence[Box3D], cfg: RelationConfig, floor_p: float,
                       relation_prior: RelationPrior | None, apart: np.ndarray) -> tuple[int, float, str, float]:
    """(supporter, probability, kind) for a floating object ``i`` that overlaps no supporter's footprint: the
    support tests against each candidate's footprint grown by ``support_reach`` (a counter's box seen from the
    front covers only its front half, so the cups along the wall hang in the air; a shelf's box fitted to one
    side of it leaves its books outside), times ``reach_weight``; (-1, floor_p, "on") when none beats the
    floor (the last item: the ranking key, probability x prior). ``apart[j]``: j's grown footprint cannot reach
    i's."""
    r, tol, up = cfg.support_reach, cfg.contact_tolerance, boxes[i]
    best, best_p, best_kind, best_key = -1, floor_p, "on", 0.0
    grown = list(boxes)
    for j, b in enumerate(boxes):
        on_top = up.bottom > b.top - max(up.size[2], tol) and up.bottom >= b.center[2]
        # Contents within reach only when the priors say the pair is one of contents: geometry alone cannot tell
        # a box beside a cabinet from one in it.
        contents = relation_prior is not None and relation_prior(i, "inside_share", j) >= 0.5
        if j == i or apart[j] or up.bottom < b.bottom or not (on_top or contents):
            continue
        grown[j] = Box3D(b.center, (b.size[0] + 2 * r, b.size[1] + 2 * r, b.size[2]), b.yaw)
        p, kind = _support_candidate(i, j, grown, cfg, relation_prior)
        grown[j] = b
        if kind != ("on" if on_top else "inside"):
            continue
        p *= cfg.reach_weight
        key = p * (relation_prior(i, "support", j) if relation_prior is not None else 1.0)
        if kind is not None and p > floor_p and key > best_key:
            best, best_p, best_kind, best_key = j, p, kind, key
    return best, best_p, best_kind, best_key


def _footprints_apart(boxes: Sequence[Box3D], margin: float) -> np.ndarray:
    """(n, n) bool: the footprints' circumscribed circles, grown by ``margin``, do not meet (no footprint or
    volume overlap is possible: the pair needs no sampling)."""
    if not boxes:
        return np.zeros((0, 0), dtype=bool)
    c = np.array([b.center[:2] for b in boxes], dtype=float)
    r = 0.5 * np.hypot([b.size[0] for b in boxes], [b.size[1] for b in boxes])
    return np.linalg.norm(c[:, None] - c[None], axis=2) > r[:, None] + r[None] + margin


def _best_supporters(boxes: Sequence[Box3D], cfg: RelationConfig, relation_prior: RelationPrior | None
                     ) -> list[tuple[float, int, int, str]]:
    """(probability, object, supporter, "on" | "inside") of every object's most probable supporter."""
    n = len(boxes)
    best_of: list[tuple[float, int, int, str]] = []
    apart = _footprints_apart(boxes, 0.0)
    reach_apart = _footprints_apart(boxes, math.sqrt(2.0) * cfg.support_reach)
    for i in range(n):
        # The floor competes too: what stands on it is carried by nothing (a counter is not in the fridge whose
        # fitted box swallowed it).
        floor_p = floor_support_probability(boxes[i], cfg.h_t, cfg.contact_tolerance)
        best, best_p, best_kind, best_key = -1, 0.0, "on", 0.0
        for j in range(n):
            if i == j or apart[i, j]:
                continue
            p, kind = _support_candidate(i, j, boxes, cfg, relation_prior)
            if kind is None:
                continue
            # Among candidate supporters the priors weigh in (a bottle is on the counter, not in the fridge
            # whose fitted box reaches over it); the geometric probability stays the relation's.
            key = p * (relation_prior(i, "support", j) if relation_prior is not None else 1.0)
            if key > best_key:
                best, best_p, best_kind, best_key = j, p, kind, key
        if best >= 0 and best_p <= floor_p:
            best = -1
        if best < 0:
            best_p = floor_p
        if best < 0 and cfg.support_reach > 0 and boxes[i].bottom >= cfg.floor_height:
            best, best_p, best_kind = _reached_supporter(i, boxes, cfg, best_p, relation_prior, reach_apart[i])[:3]
        elif best >= 0 and cfg.reach_over_unlikely and relation_prior is not None and cfg.support_reach > 0:
            # The only supporter under it is one the priors hardly ever see carry its category (a bottle "on" a
            # phone beside it, a cup on a chair's seat box, while the desk fitted to part of its top ends a few
            # cm away): a supporter within reach that the priors favour by more than the reach weight costs.
            r = _reached_supporter(i, boxes, cfg, floor_p, relation_prior, reach_apart[i])
            if r[0] >= 0 and r[0] != best and r[3] > best_key:
                best, best_p, best_kind = r[:3]
        if best >= 0 and best_p >= cfg.support_threshold:
            best_of.append((best_p, i, best, best_kind))
    return best_of


def _tops_from_carried(boxes: Sequence[Box3D], best_of: list[tuple[float, int, int, str]],
                       cfg: RelationConfig, relation_prior: RelationPrior | None = None) -> list[Box3D]:
    """``boxes`` with each supporter's top lowered to the median bottom of what rests on it, when that lies below
    its fitted top: the points of what stands on a desk join the desk's cluster and raise its fitted top, but
    their bottoms are where the top really is. With ``tops_skip_contents``, a pair the priors call one of
    contents (a book and a shelf, ``inside_share`` >= 1/2) does not count even where the first pass read it as
    "on": such an object stands on a board, whose height says nothing of the container's top (a book poking out
    of a shelf fitted too low would otherwise lower the shelf's top to the upper board, and the books there came
    out on it, not in it)."""
    bottoms: dict[int, list[float]] = {}
    for _, i, j, kind in best_of:
        if kind == "on" and not (cfg.tops_skip_contents and relation_prior is not None
                                 and relation_prior(i, "inside_share", j) >= 0.5):
            bottoms.setdefault(j, []).append(boxes[i].bottom)
    out = list(boxes)
    for j, zs in bottoms.items():
        b, top = boxes[j], float(np.median(zs))
        if b.center[2] < top < b.top:
            out[j] = Box3D((b.center[0], b.center[1], 0.5 * (b.bottom + top)), (b.size[0], b.size[1], top - b.bottom),
                           b.yaw)
    return out


def compute_relations(boxes: Sequence[Box3D], config: RelationConfig | None = None,
                      rooms: Sequence[object] | None = None,
                      relation_prior: RelationPrior | None = None,
                      categories: Sequence[str] | None = None) -> list[GeometricRelation]:
    """Support, parent and adjacency candidates among ``boxes`` (indices into it). Each object gets at most one
    supporter (its most probable one) and at most one container; ``rooms`` (optional, one label per box) keeps
    adjacency inside a room. ``relation_prior`` (e.g. :func:`category_prior`) ranks the candidate supporters and
    reads a box deep inside another as contents or as resting on a top fitted too high (module docstring)."""
    cfg = config or RelationConfig()
    n = len(boxes)
    out: list[GeometricRelation] = []
    best_of = _best_supporters(boxes, cfg, relation_prior)
    if cfg.tops_from_carried and best_of:
        best_of = _best_supporters(_tops_from_carried(boxes, best_of, cfg, relation_prior), cfg,
                                   relation_prior)
    # Most probable first; an edge that would close a support cycle is left out (support chains end on the floor).
    supporter: dict[int, int] = {}
    for p, i, j, kind in sorted(best_of, key=lambda t: -t[0]):
        k = j
        while k in supporter and k != i:
            k = supporter[k]
        if k == i:
            continue
        supporter[i] = j
        out.append(GeometricRelation(i, j, "support", p, "on"))
        if kind == "inside":
            out.append(GeometricRelation(i, j, "parent", p, "inside"))
    return out + adjacency_relations(boxes, supporter, cfg, rooms, categories)


def adjacency_relations(boxes: Sequence[Box3D], supporter: dict[int, int], config: RelationConfig | None = None,
                        rooms: Sequence[object] | None = None,
                        categories: Sequence[str] | None = None) -> list[GeometricRelation]:
    """The adjacency relations among ``boxes`` (module docstring) given each carried object's supporter
    (``supporter[i] = j``: i rests on j): each object to its nearest of the same level, a pair once.
    ``categories`` (one per box) enable ``adjacency_overlap``."""
    cfg = config or RelationConfig()
    n = len(boxes)
    out: list[GeometricRelation] = []
    carried = [i in supporter or boxes[i].bottom >= cfg.floor_height for i in range(n)]
    on_floor = [not c for c in carried]
    seen: set[frozenset] = set()
    for i in range(n):
        cands = [j for j in range(n) if j != i and supporter.get(i) != j and supporter.get(j) != i
                 and (rooms is None or rooms[i] == rooms[j])
                 and ((on_floor[i] and on_floor[j]) or (carried[i] and carried[j]))]
        if cfg.adjacency_overlap > 0 and categories is not None:
            cands = [j for j in cands if not _one_object(i, j, boxes, categories, cfg.adjacency_overlap)]
        best, best_d = nearest_by_gap(boxes[i], [boxes[j] for j in cands], cfg.adjacency_tie)
        if best < 0 or best_d > cfg.adjacency_max_gap:
            continue
        best = cands[best]
        key = frozenset((i, best))
        if key in seen:
            continue
        seen.add(key)
        p = math.exp(-best_d / cfg.adjacency_max_gap)
        out.append(GeometricRelation(i, best, "adjacency", p, "next to" if best_d < cfg.next_to_gap else "near"))
    return out
