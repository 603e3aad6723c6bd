"""Local scene graphs -> the global scene graph (system B, eq. 10-12; docs/equations.md).

A node of a new local graph is merged into the global node with the highest

    Score = beta * S_c + (1 - beta) * S_p                                 (eq. 10)
    S_c   = 1 if the categories are equal, else 0                          (eq. 11)
    S_p   = exp(-alpha * |c_1 - c_2|),  alpha = alpha_0 / mean diagonal    (eq. 12)

(centres c, box diagonals of the two nodes: alpha grows as objects get smaller, so two cups must be much closer
than two beds to be one), when that Score reaches the threshold (0.5); otherwise it becomes a new global node.
beta = 0.2 by default, so a node of another category merges only when it is very close (a relabelled detection
of one object), one of the same category within about half its diagonal. Afterwards nodes of one category whose
boxes mostly overlap are joined (:meth:`GlobalGraphBuilder.join_overlapping`): two solid objects cannot share
space, and a large object seen in parts gives local nodes too far apart for eq. 12. Then a node that touches one
of its category but was almost never detected beside it in the frames that saw both is a duplicate of it
(:meth:`GlobalGraphBuilder.drop_duplicates`, co-visibility).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Iterable

import numpy as np

from ..config import Config, option
from .extraction import ExtractedObject, merge_observations
from .extraction import _apart as apart_in_image  # the extraction's own per-frame rule
from .model import Box3D
from .rows import RowConfig, held_apart
from .summary import MemberSummary, expand_ranges
from .tag_objects import is_tag_object

__all__ = ["MergeConfig", "GlobalNode", "merge_score", "GlobalGraphBuilder", "box_iou"]


@dataclass
class MergeConfig(Config):
    """Settings of eq. 10-12."""

    beta: float = option(0.2, ge=0, le=1, doc="weight of the category similarity")
    alpha0: float = option(2.0, gt=0, doc="alpha = alpha0 / mean box diagonal")
    threshold: float = option(0.5, gt=0, le=1, doc="merge when the score reaches this")
    overlap: float = option(0.5, gt=0, le=1, doc="after merging, nodes of one category whose boxes share more "
                            "than this part of the smaller one's volume are one object")
    relabel_iou: float = option(0.3, gt=0, le=1, doc="after merging, nodes of different categories whose boxes "
                                "overlap this much (3D IoU) are one object under its most voted category (a "
                                "detector's confusion; 1: off)")
    apart: bool = option(False, doc="two nodes detected with image boxes apart in one frame are two objects: no "
                         "merge or join between them (the extraction's rule across groups; books in a row) ... "
                         "(off: held-out figures fell, BENCHMARKS.md, sgobj8)")
    apart_frames: int = option(2, ge=1, doc="... in this many frames (one stray box, e.g. a sliver at the "
                               "image edge beside the object's own, is not enough; the duplicate and fragment "
                               "joins need the nodes never seen apart)")
    side_by_side_joins: float = option(0.0, ge=0, le=1, doc="the joins leave two nodes of one category apart that "
                                       "were detected side by side in ``apart_frames`` frames: image boxes "
                                       "overlapping by less than this share of the smaller (the extraction's "
                                       "``side_by_side``: touching books; 0: off, the tried 0.5 with "
                                       "``side_by_side`` 0.5; BENCHMARKS.md sgroom9)")
    duplicate_overlap: float = option(1.0, gt=0, le=1, doc="with ``apart``: nodes of one category never detected "
                                      "apart whose boxes share more than this part of the smaller one's volume are "
                                      "one object (a duplicate; 1: off, the tried value 0.15)")
    fragment_ratio: float = option(0.0, ge=0, lt=1, doc="a node of one category never detected apart from a "
                                   "larger one, touching it (``fragment_gap``) and at most this fraction of its "
                                   "long side, is a fragment of it and removed (0: off, the tried value 0.5)")
    fragment_gap: float = option(0.15, ge=0, doc="m between the footprints of a fragment and its host")
    covisible: bool = option(False, doc="co-visibility duplicates: of two nodes of one category whose boxes touch "
                             "(``covisible_gap``), the one seen in fewer frames is a duplicate of the other, and "
                             "removed, when in the frames that had both in view and either detected the two were "
                             "almost never detected together (:meth:`GlobalGraphBuilder.drop_duplicates`; off: "
                             "held-out figures unchanged on the mean, BENCHMARKS.md sgdup10)")
    covisible_gap: float = option(0.5, ge=0, doc="boxes (footprints, heights) within this fraction of the larger "
                                  "one's diagonal ... (a chair's duplicate fitted 0.3-0.4 m off its twin)")
    covisible_gap_min: float = option(0.25, ge=0, doc="... or within this many m touch (the error of a small "
                                      "object's box from partial views: a plate's duplicate 0.2 m off)")
    covisible_view_share: float = option(0.5, gt=0, le=1, doc="a node is in view of a frame when this share of "
                                         "nine points of its box are in the image and not hidden "
                                         "(:meth:`.keyframes.KeyframeGroupFilter.frames_in_view`)")
    covisible_together: float = option(0.15, ge=0, lt=1, doc="... detected as two separate detections in at most "
                                       "this share of those frames (a stray second box of one object) ...")
    covisible_min_views: int = option(5, ge=1, doc="... and at least this many such frames (fewer are no evidence: "
                                      "a real neighbour detected with probability r is missed in all of n views "
                                      "with probability (1 - r)^n)")
    covisible_overlap: float = option(0.25, gt=0, le=1, doc="with fewer views than that, boxes sharing more than "
                                      "this part of the smaller one's volume (two solid objects cannot) and never "
                                      "detected as two in one frame are duplicates too (1: off)")
    rows_apart: bool = option(True, doc="two nodes of one category with detections of one frame side by side in "
                              "3D (:func:`.rows.held_apart`: each a whole object's size, centres apart, in "
                              "``rows.min_frames`` frames; few boxes covering both) are two objects: eq. 10-12 and "
                              "the joins keep them apart (books in a row; BENCHMARKS.md sgbook11)")
    rows: RowConfig = field(default_factory=RowConfig)
    max_members: int = option(16, ge=2, doc="K: past this many local nodes merged into one global node, the "
                              "oldest of each category are folded into a summary (bounded memory)")
    reservoir: int = option(64, ge=1, doc="observations and box diagonals a folded summary keeps (evenly thinned)")


def merge_score(cat_a: str, center_a, diag_a: float, cat_b: str, center_b, diag_b: float,
                config: MergeConfig | None = None) -> float:
    """Eq. 10-12 for two nodes."""
    cfg = config or MergeConfig()
    s_c = 1.0 if cat_a == cat_b else 0.0
    alpha = cfg.alpha0 / max(0.5 * (diag_a + diag_b), 1e-3)
    d = float(np.linalg.norm(np.asarray(center_a, dtype=float) - np.asarray(center_b, dtype=float)))
    s_p = math.exp(-alpha * d)
    return cfg.beta * s_c + (1.0 - cfg.beta) * s_p


@dataclass
class GlobalNode:
    """A global object: the local nodes merged into it, their category votes and, past ``max_members``
    members, the oldest ones of each category folded into one :class:`.summary.MemberSummary`."""

    members: list[ExtractedObject] = field(default_factory=list)
    votes: dict[str, float] = field(default_factory=dict)
    posterior: float | None = None  # MAP posterior of the last local node merged in (None without MAP)
    summaries: dict[str, MemberSummary] = field(default_factory=dict)
    fragment_frames: set[int] = field(default_factory=set)  # frames of fragments removed into this node

    @property
    def category(self) -> str:
        """The most voted category (ties: the larger name)."""
        return max(self.votes.items(), key=lambda kv: (kv[1], kv[0]))[0]

    def merged(self) -> ExtractedObject:
        """All observations of the members of the winning category merged (position/size averaged)."""
        cat = self.category
        s = self.summaries.get(cat)
        obs = [o for m in self.members if m.category == cat for o in m.observations]
        if s is None:
            ob = merge_observations(obs)
        else:  # each reservoir observation stands for n_obs / len(reservoir) observations
            ob = merge_observations(s.observations + obs, [s.n_obs / len(s.observations)] * len(s.observations)
                                    + [1.0] * len(obs))
        ob.score = max([m.score for m in self.members if m.category == cat] + ([s.score] if s else []))
        if s is not None:  # the reservoir is a thinning: frames and tags come from the exact sets
            mine = [m for m in self.members if m.category == cat]
            ob.frames = sorted(set(expand_ranges(s.frame_ranges)).union(*(m.frames for m in mine)))
            ob.tag_ids = sorted(s.tag_ids.union(*(m.tag_ids for m in mine)))
        return ob

    def center(self) -> np.ndarray:
        """Box centre of the members, weighted by their frame counts."""
        w = [max(m.n_frames, 1) for m in self.members] + [s.weight for s in self.summaries.values()]
        c = [m.box.center for m in self.members] + [s.center() for s in self.summaries.values()]
        w = np.array(w, dtype=float)
        return (w[:, None] * np.array(c, dtype=float)).sum(0) / w.sum()

    def diag(self) -> float:
        """Median box diagonal of the members."""
        return float(np.median([np.linalg.norm(m.box.size) for m in self.members]
                               + [d for s in self.summaries.values() for d in s.diags]))

    def frames_seen(self) -> set[int]:
        """Frames any member was seen in."""
        return set().union(self.fragment_frames, *(m.frames for m in self.members),
                           *(expand_ranges(s.frame_ranges) for s in self.summaries.values()))

    def observations(self) -> list:
        """The observations of the members and of the summaries' reservoirs."""
        return [o for m in self.members for o in m.observations] + \
            [o for s in self.summaries.values() for o in s.observations]

    def image_boxes(self) -> dict[int, list]:
        """Frame -> the image boxes of the node's observations in it (members and summaries' reservoirs)."""
        out: dict[int, list] = {}
        obs = [o for m in self.members for o in m.observations] + \
            [o for s in self.summaries.values() for o in s.observations]
        for o in obs:
            if o.box2d is not None:
                out.setdefault(o.frame, []).append(o.box2d)
        return out

    def compact(self, max_members: int, cap: int) -> None:
        """Past ``max_members`` members, fold each category's oldest members into its summary, keeping its
        newest ``max_members // 2`` as they are (docs/equations.md, "Global merge beyond K members")."""
        if len(self.members) <= max_members:
            return
        keep = max_members // 2
        by_cat: dict[str, list[int]] = {}
        for k, m in enumerate(self.members):
            by_cat.setdefault(m.category, []).append(k)
        fold: set[int] = set()
        for cat, idx in by_cat.items():
            if len(idx) > keep:
                old = idx[: len(idx) - keep]
                self.summaries.setdefault(cat, MemberSummary(cat, cap)).add([self.members[k] for k in old])
                fold.update(old)
        self.members = [m for k, m in enumerate(self.members) if k not in fold]


def _overlap_of_smaller(a: Box3D, b: Box3D) -> float:
    from .relations import containment

    return max(containment(a, b), containment(b, a))


def _corners_xy(b: Box3D) -> np.ndarray:
    return b.footprint().astype(np.float32)  # float32: what cv2's polygon functions take


def seen_apart(a: dict[int, list], b: dict[int, list], min_frames: int = 1, share: float = 0.0) -> bool:
    """Did two objects (frame -> image boxes, :meth:`GlobalNode.image_boxes`) have detections whose image boxes
    do not overlap (or by less than ``share`` of the smaller) in at least ``min_frames`` frames? Then they are two
    objects, however close their 3D boxes."""
    n = 0
    for f in a.keys() & b.keys():
        if any(apart_in_image(p, q, share) for p in a[f] for q in b[f]):
            n += 1
            if n >= min_frames:
                return True
    return False


def footprint_gap(a: Box3D, b: Box3D) -> float:
    """Distance (m) between two upright boxes' footprint polygons (0 when they touch or overlap)."""
    import cv2

    pa, pb = _corners_xy(a), _corners_xy(b)
    area, _ = cv2.intersectConvexConvex(pa, pb)
    if area > 0:
        return 0.0
    d = [abs(cv2.pointPolygonTest(pb.reshape(-1, 1, 2), (float(x), float(y)), True)) for x, y in pa] + \
        [abs(cv2.pointPolygonTest(pa.reshape(-1, 1, 2), (float(x), float(y)), True)) for x, y in pb]
    return float(min(d))


def box_iou(a: Box3D, b: Box3D) -> float:
    """3D intersection over union of two upright boxes (footprint polygons intersected exactly, times the
    overlap in z)."""
    import cv2

    va, vb = float(np.prod(a.size)), float(np.prod(b.size))
    dz = min(a.top, b.top) - max(a.bottom, b.bottom)
    if va <= 0 or vb <= 0 or dz <= 0:
        return 0.0
    area, _ = cv2.intersectConvexConvex(_corners_xy(a), _corners_xy(b))
    inter = max(float(area), 0.0) * dz
    return inter / (va + vb - inter)


class GlobalGraphBuilder:
    """Accumulates local graphs' objects into global nodes by eq. 10-12."""

    def __init__(self, config: MergeConfig | None = None) -> None:
        self.cfg = config or MergeConfig()
        self.nodes: list[GlobalNode] = []

    def add_local(self, objects: list[ExtractedObject], posteriors: list[float] | None = None) -> list[int]:
        """Merge one local graph's objects; returns the global node index of each."""
        out = []
        # Snapshot the global centres: nodes of one local graph are distinct objects, never merged together.
        snapshot = [(n.category, n.center(), n.diag()) for n in self.nodes]
        images = [n.image_boxes() for n in self.nodes] if self.cfg.apart else None
        taken: set[int] = set()
        for k, ob in enumerate(objects):
            diag = float(np.linalg.norm(ob.box.size))
            mine = GlobalNode([ob]).image_boxes() if images is not None else None
            scored = []
            for g, (cat, c, dg) in enumerate(snapshot):
                if g in taken or (images is not None and seen_apart(images[g], mine, self.cfg.apart_frames)):
                    continue
                scored.append((merge_score(ob.category, ob.box.center, diag, cat, c, dg, self.cfg), g))
            best, best_s = -1, -1.0
            # the best scoring node (the first on a tie) not held apart by ``rows_apart``
            for s, g in sorted(scored, key=lambda t: (-t[0], t[1])):
                if s >= self.cfg.threshold and snapshot[g][0] == ob.category and self._in_row(ob.observations, g):
                    continue
                best, best_s = g, s
                break
            if best >= 0 and best_s >= self.cfg.threshold:
                node = self.nodes[best]
                taken.add(best)
            else:
                node = GlobalNode()
                self.nodes.append(node)
                best = len(self.nodes) - 1
            node.members.append(ob)
            node.compact(self.cfg.max_members, self.cfg.reservoir)
            node.votes[ob.category] = node.votes.get(ob.category, 0.0) + ob.score * max(ob.n_frames, 1)
            if posteriors is not None:
                node.posterior = float(posteriors[k])
            out.append(best)
        return out

    def join_overlapping(self, box_of: Callable[[ExtractedObject], Box3D] | None = None,
                         visible: Callable[..., set[int]] | None = None) -> int:
        """Join nodes of one category whose merged boxes overlap by more than ``overlap`` of the smaller one's
        volume (two solid objects cannot share space; a large object seen in parts from far-off places gives
        local nodes too far apart for eq. 10-12) - by more than ``duplicate_overlap`` when the two were never
        detected apart in one frame -, and nodes of two categories whose boxes nearly coincide (3D IoU
        at least ``relabel_iou``: one object the detector labelled two ways; the votes pick its category - a
        cup in a shelf or a laptop on a desk overlaps its host's box by a small part of their union); then remove
        the fragments (:meth:`drop_fragments`). With ``apart``, two nodes detected apart in one frame are never
        joined. Returns how many joins. ``box_of`` maps a merged node to the box compared (e.g. furniture down to
        the floor, as the graph will have it); default its merged box. ``visible(frames, box, share)``
        (e.g. :meth:`.keyframes.KeyframeGroupFilter.frames_in_view`): which frames had a box in view, for
        ``covisible`` (:meth:`drop_duplicates`; without it that rule is off)."""
        joins = 0
        same = True  # first the parts of one category, then the boxes labelled two ways
        while True:
            boxes = [box_of(n.merged()) if box_of is not None else n.merged().box for n in self.nodes]
            images = [n.image_boxes() for n in self.nodes] if self.cfg.apart else None
            low = min(self.cfg.overlap, self.cfg.duplicate_overlap) if images is not None else self.cfg.overlap
            best, pair = -1.0, None
            for a in range(len(self.nodes)):
                for b in range(a + 1, len(self.nodes)):
                    if (self.nodes[a].category == self.nodes[b].category) != same:
                        continue
                    ov = _overlap_of_smaller(boxes[a], boxes[b]) if same else box_iou(boxes[a], boxes[b])
                    if ov <= (low if same else self.cfg.relabel_iou) or ov <= best:
                        continue
                    # detected side by side: two objects of one category, however their boxes overlap; below
                    # ``overlap`` (a duplicate) only when never seen apart at all. Not across categories: a
                    # confusion (a "laptop" among books) stands beside the objects it overlaps in the image.
                    if same and images is not None and seen_apart(images[a], images[b], self.cfg.apart_frames
                                                                  if ov > self.cfg.overlap else 1):
                        continue
                    if same and (self._side_by_side(a, b) or self._in_row(self.nodes[a].observations(), b)):
                        continue
                    best, pair = ov, (a, b)
            if pair is None:
                if same:
                    same = False
                    continue
                dup = self.drop_duplicates(boxes, visible) if visible is not None and self.cfg.covisible else 0
                if dup:
                    boxes = [box_of(n.merged()) if box_of is not None else n.merged().box for n in self.nodes]
                return joins + dup + self.drop_fragments(boxes)
            self._join(*pair)
            joins += 1

    def _side_by_side(self, ia: int, ib: int) -> bool:
        """``side_by_side_joins``: nodes ia and ib were detected side by side in ``apart_frames`` frames (eq. 10-12
        may have merged a local node of the one into the other's global node; only the joins are held back)."""
        share = self.cfg.side_by_side_joins
        return share > 0 and seen_apart(self.nodes[ia].image_boxes(), self.nodes[ib].image_boxes(),
                                        self.cfg.apart_frames, share)

    def _in_row(self, obs, ib: int) -> bool:
        """``rows_apart``: are ``obs`` and node ib's observations two objects side by side (:func:`.rows.held_apart`)?"""
        return self.cfg.rows_apart and held_apart(obs, self.nodes[ib].observations(), self.cfg.rows)

    def _join(self, ia: int, ib: int) -> None:
        a, b = self.nodes[ia], self.nodes.pop(ib)
        a.members += b.members
        for cat, summ in b.summaries.items():
            if cat in a.summaries:
                a.summaries[cat].absorb(summ)
            else:
                a.summaries[cat] = summ
        a.compact(self.cfg.max_members, self.cfg.reservoir)
        for k, v in b.votes.items():
            a.votes[k] = a.votes.get(k, 0.0) + v
        if b.posterior is not None:
            a.posterior = max(b.posterior, a.posterior if a.posterior is not None else 0.0)

    def drop_duplicates(self, boxes: list[Box3D], visible: Callable[..., set[int]]) -> int:
        """Remove each node that duplicates a touching one of its category, by co-visibility: two real objects of
        one kind that close are detected together in the frames that see both (two chairs at a table, books in a
        row), whereas one object whose detections the merge split between two nodes gives, frame by frame, one
        detection to either node. So among the frames in which one was detected and the other was in view
        (``visible``: in the image, not hidden by depth; one behind the other is not in view), if at least
        ``covisible_min_views`` and the two were separately detected in at most ``covisible_together`` of them,
        the node seen in fewer frames is removed and its frames count as the other's (for :meth:`drop_fakes`).
        With fewer such frames (a sofa seen in halves from two sides), boxes that share more than
        ``covisible_overlap`` of the smaller one's volume and were never detected as two in one frame are
        duplicates too (two solid objects cannot share that much space).
        Only nodes whose boxes (``boxes``, as :meth:`join_overlapping` compares them) are within ``covisible_gap``
        of the larger one's diagonal or ``covisible_gap_min``; a tagged object stays. Returns how many."""
        detected = [set().union(*(m.frames for m in n.members),
                                *(expand_ranges(s.frame_ranges) for s in n.summaries.values())) for n in self.nodes]
        images = [{t: set(map(tuple, bs)) for t, bs in n.image_boxes().items()} for n in self.nodes]
        # the views count only frames whose image boxes are kept (a summary's reservoir thins them); a shared
        # frame without them counts as one with two detections (no evidence of a duplicate)
        known = [d & im.keys() for d, im in zip(detected, images)]
        tagged = [any(is_tag_object(m.observations) for m in n.members) for n in self.nodes]
        in_view: dict[tuple[int, int], set[int]] = {}

        def seen_by(k: int, frames: set[int]) -> set[int]:  # which of ``frames`` had node k in view
            key = (k, id(frames))
            if key not in in_view:
                in_view[key] = visible(frames, boxes[k], self.cfg.covisible_view_share)
            return in_view[key]

        diag = [float(np.linalg.norm(b.size)) for b in boxes]
        drop: set[int] = set()
        for f in sorted(range(len(self.nodes)), key=lambda k: (len(detected[k]), k)):
            if tagged[f]:
                continue
            for h in range(len(self.nodes)):
                if h == f or h in drop or tagged[h] or self.nodes[h].category != self.nodes[f].category \
                        or len(detected[h]) < len(detected[f]):
                    continue
                bf, bh = boxes[f], boxes[h]
                gap = max(self.cfg.covisible_gap * max(diag[f], diag[h]), self.cfg.covisible_gap_min)
                if min(bf.top, bh.top) - max(bf.bottom, bh.bottom) < -gap or footprint_gap(bf, bh) > gap:
                    continue
                views = seen_by(h, known[f]) | seen_by(f, known[h])
                together = {t for t in detected[f] & detected[h]
                            if t not in images[f] or t not in images[h] or images[f][t] - images[h][t]}
                if len(views) < self.cfg.covisible_min_views:  # no evidence from the views: space decides
                    if together or _overlap_of_smaller(bf, bh) <= self.cfg.covisible_overlap:
                        continue
                elif len(together & views) > self.cfg.covisible_together * len(views):
                    continue
                drop.add(f)
                self.nodes[h].fragment_frames |= self.nodes[f].frames_seen()
                break
        self.nodes = [n for k, n in enumerate(self.nodes) if k not in drop]
        return len(drop)

    def drop_fragments(self, boxes: list[Box3D]) -> int:
        """Remove each node that is a fragment of a larger one of its category (``boxes``: the nodes' boxes as
        compared by :meth:`join_overlapping`): never detected apart from it, footprints within ``fragment_gap``,
        heights overlapping by half the smaller one's, and a long side at most ``fragment_ratio`` of the larger
        one's (a desk end seen alone, a counter's corner past what stands in front of it: a partial view whose
        box stays a piece; two real neighbours of one kind are of similar size). The host keeps its box, which
        the views of the whole object made, and counts the fragment's frames as frames it was seen in (for
        :meth:`drop_fakes`). Returns how many."""
        if self.cfg.fragment_ratio <= 0:
            return 0
        images = [n.image_boxes() for n in self.nodes] if self.cfg.apart else None
        long_side = [max(b.size[0], b.size[1]) for b in boxes]
        drop: set[int] = set()
        for f in sorted(range(len(self.nodes)), key=lambda k: long_side[k]):
            if any(is_tag_object(m.observations) for m in self.nodes[f].members):
                continue  # a fiducial's object is where its tag is
            for h in range(len(self.nodes)):
                if h == f or h in drop or self.nodes[h].category != self.nodes[f].category:
                    continue
                if long_side[f] > self.cfg.fragment_ratio * long_side[h]:
                    continue
                bf, bh = boxes[f], boxes[h]
                dz = min(bf.top, bh.top) - max(bf.bottom, bh.bottom)
                if dz < 0.5 * min(bf.size[2], bh.size[2]) or footprint_gap(bf, bh) > self.cfg.fragment_gap:
                    continue
                if images is not None and seen_apart(images[f], images[h], 1):  # never apart
                    continue
                drop.add(f)
                self.nodes[h].fragment_frames |= self.nodes[f].frames_seen()  # seen: the host was, in part
                break
        self.nodes = [n for k, n in enumerate(self.nodes) if k not in drop]
        return len(drop)

    def drop_fakes(self, min_frames: int, min_rate: float, views: Callable[..., int], by_box: bool = False,
                   rescue: Callable[[list[ExtractedObject], list[ExtractedObject]], Iterable[int]] | None = None
                   ) -> int:
        """Remove the nodes detected in fewer than ``min_frames`` frames and in less than ``min_rate`` of the
        frames that had them in view (the keyframe filter's rule over the whole sequence; ``views(centre, near)``
        counts those frames, e.g. :meth:`.keyframes.KeyframeGroupFilter.views_of`; ``by_box``: called as
        ``views(centre, near, box)`` with the node's box about that centre); returns how many. ``rescue(kept,
        removed)`` (merged objects of both sets) names the indices into ``removed`` that stay after all (e.g.
        :func:`.assemble.carriers_of_floating`)."""
        keep = []
        for n in self.nodes:
            seen = len(n.frames_seen())
            if any(is_tag_object(m.observations) for m in n.members) or \
                    any(is_tag_object(s.observations) for s in n.summaries.values()):
                keep.append(n)  # tagged: a fiducial, not a fake (scenegraph.tag_objects)
                continue
            if seen >= min_frames:
                keep.append(n)
                continue
            c, near = n.center(), 0.5 * n.diag()
            if by_box:
                b = n.merged().box
                n_views = views(c, near, Box3D(tuple(c), b.size, b.yaw))
            else:
                n_views = views(c, near)
            if seen >= min_rate * max(n_views, seen, 1):
                keep.append(n)
        if rescue is not None and len(keep) < len(self.nodes):
            kept_ids = {id(n) for n in keep}
            fakes = [n for n in self.nodes if id(n) not in kept_ids]
            kept_ids |= {id(fakes[i]) for i in rescue([n.merged() for n in keep], [n.merged() for n in fakes])}
            keep = [n for n in self.nodes if id(n) in kept_ids]  # the nodes' order unchanged
        removed = len(self.nodes) - len(keep)
        self.nodes = keep
        return removed

    def objects(self) -> list[ExtractedObject]:
        """The merged objects, one per global node."""
        return [n.merged() for n in self.nodes]
