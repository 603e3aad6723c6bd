"""Object extraction (system B): per-frame 3D observations of detections merged into objects.

An :class:`Observation` is one detection lifted to an upright world box (``holoscene.cloud.fit_object_boxes``).
:func:`extract_objects` merges the observations of one category whose 3D centres are close (the per-frame
duplicates of one physical object) into an :class:`ExtractedObject`: the score-weighted mean centre, the median
size and yaw, the mean colour, the best score and the frames it was seen in.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Iterable, Sequence

import numpy as np

from ..config import Config, option
from .model import Box3D

__all__ = ["Observation", "ExtractedObject", "ExtractionConfig", "extract_objects", "same_object_distance",
           "suppress_duplicates"]


@dataclass
class Observation:
    """One detection of one frame lifted to 3D."""

    frame: int
    category: str
    score: float
    box: Box3D
    color: tuple[float, float, float] | None = None
    tag_id: int | None = None
    box2d: tuple[float, float, float, float] | None = None  # the detection's image box, if known
    from_tag: bool = False  # found by a registered AprilTag (scenegraph.tag_objects): a fiducial, never a fake


@dataclass
class ExtractedObject:
    """Observations of one category at one 3D place, merged."""

    category: str
    box: Box3D
    score: float
    color: tuple[int, int, int] | None
    frames: list[int] = field(default_factory=list)
    observations: list[Observation] = field(default_factory=list, repr=False)
    tag_ids: list[int] = field(default_factory=list)

    @property
    def n_frames(self) -> int:
        """Number of distinct frames the object was seen in."""
        return len(set(self.frames))


@dataclass
class ExtractionConfig(Config):
    """Settings of :func:`extract_objects`."""

    merge_distance: float = option(0.1, gt=0, doc="merge centres closer than this (m) ...")
    merge_size_fraction: float = option(0.4, gt=0, doc="... or closer than this fraction of the object's diagonal")
    duplicate_iou: float = option(0.5, gt=0, le=1, doc="per frame, boxes of one class overlapping this much are one")
    side_by_side: float = option(0.0, ge=0, le=1, doc="two image boxes of one frame are two objects when they "
                                 "overlap by less than this share of the smaller one (touching books' boxes "
                                 "overlap; a duplicate the NMS kept mostly nests; 0: only boxes that do not "
                                 "overlap; the tried 0.5 is off: conference chairs, BENCHMARKS.md sgroom9)")
    elongation_yaw: bool = option(False, doc="the merged yaw weights each footprint by its elongation (a square "
                                  "partial view's rectangle takes any yaw); only in this extraction, the global merge "
                                  "keeps the score-weighted mean (off: mixed on dev, BENCHMARKS.md sgbox10)")


def same_object_distance(box: Box3D, cfg: ExtractionConfig) -> float:
    """Largest centre distance at which two observations of one category are the same object."""
    return max(cfg.merge_distance, cfg.merge_size_fraction * float(np.linalg.norm(box.size)))


def _yaw_mean(yaws: Sequence[float], weights: Sequence[float]) -> float:
    """Mean of footprint yaws modulo pi/2 (a rectangle's yaw is ambiguous by quarter turns)."""
    a = 4.0 * np.asarray(yaws, dtype=float)
    w = np.asarray(weights, dtype=float)
    return float(math.atan2(np.sum(w * np.sin(a)), np.sum(w * np.cos(a))) / 4.0)


def _weighted_median(values: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Per column, the value where the cumulative weight reaches half of the total."""
    out = []
    for col in values.T:
        order = np.argsort(col, kind="stable")
        cum = np.cumsum(weights[order])
        out.append(col[order][int(np.searchsorted(cum, 0.5 * cum[-1]))])
    return np.array(out)


CUT_ROW = 1.0  # a 2D box starting at or above this image row was cut by the image's top edge


YAW_FLOOR = 0.05  # the yaw weight of a square footprint, relative to a line's


def _yaw_weights(obs: Sequence[Observation], w: np.ndarray) -> np.ndarray:
    """Yaw weights: the score weights times the footprint's elongation (long - short) / (long + short), floored at
    YAW_FLOOR. A square footprint's fitted rectangle may take any yaw (a small object's few points, a partial view
    of a phone); an elongated one's yaw follows its long side."""
    fp = np.array([o.box.size[:2] for o in obs], dtype=float)
    elong = np.abs(fp[:, 0] - fp[:, 1]) / np.maximum(fp.sum(axis=1), 1e-9)
    return w * np.maximum(elong, YAW_FLOOR)


def merge_observations(obs: Sequence[Observation], counts: Sequence[float] | None = None,
                       elongation_yaw: bool = False) -> ExtractedObject:
    """One object from observations of one category (weighted by score); ``counts``: how many observations each
    one stands for (an evenly thinned reservoir, :mod:`.summary`), None: one each (the exact merge);
    ``elongation_yaw``: the mean yaw weights each footprint by its elongation too (:func:`_yaw_weights`)."""
    w = np.array([max(o.score, 1e-3) for o in obs])
    if counts is not None:
        w = w * np.asarray(counts, dtype=float)
    centers = np.array([o.box.center for o in obs])
    center = (w[:, None] * centers).sum(0) / w.sum()
    # Sizes: a rectangle's x/y extents swap with a quarter turn of yaw, so sort them along the mean yaw.
    yaw = _yaw_mean([o.box.yaw for o in obs], _yaw_weights(obs, w) if elongation_yaw else w)
    sizes = []
    for o in obs:
        sx, sy, sz = o.box.size
        turn = round((o.box.yaw - yaw) / (math.pi / 2))
        sizes.append((sy, sx, sz) if turn % 2 else (sx, sy, sz))
    size = np.array(sizes, dtype=float)
    size = np.median(size, axis=0) if counts is None else _weighted_median(size, np.asarray(counts, dtype=float))
    # A frame whose 2D box starts at the image's top row saw the object cut there: its top is a lower bound
    # (tall furniture from close by, the camera pitched down). The top rises to the upper quartile of their tops.
    cut = [o.box.center[2] + 0.5 * o.box.size[2] for o in obs if o.box2d is not None and o.box2d[1] <= CUT_ROW]
    if cut:
        top = max(center[2] + 0.5 * size[2], float(np.quantile(cut, 0.75)))
        bottom = center[2] - 0.5 * size[2]
        center[2], size[2] = 0.5 * (top + bottom), top - bottom
    if counts is None:
        cols = [o.color for o in obs if o.color is not None]
        col = np.mean(cols, axis=0) if cols else None
    else:
        n = np.asarray(counts, dtype=float)
        has = [k for k, o in enumerate(obs) if o.color is not None]
        col = np.average([obs[k].color for k in has], axis=0, weights=n[has]) if has else None
    color = tuple(int(round(c)) for c in np.clip(col, 0, 255)) if col is not None else None
    tags = sorted({o.tag_id for o in obs if o.tag_id is not None})
    return ExtractedObject(obs[0].category, Box3D(tuple(center), tuple(size), yaw), float(max(o.score for o in obs)),
                           color, sorted({o.frame for o in obs}), list(obs), tags)


def _apart(a, b, share: float = 0.0) -> bool:
    """Are two image boxes (x0, y0, x1, y1) of one frame two objects: not overlapping, or overlapping by less than
    ``share`` of the smaller box's area (ExtractionConfig.side_by_side)?"""
    if a is None or b is None:
        return False
    ix, iy = min(a[2], b[2]) - max(a[0], b[0]), min(a[3], b[3]) - max(a[1], b[1])
    if ix <= 0 or iy <= 0:
        return True
    smaller = min((a[2] - a[0]) * (a[3] - a[1]), (b[2] - b[0]) * (b[3] - b[1]))
    return ix * iy < share * smaller


def extract_objects(observations: Iterable[Observation], config: ExtractionConfig | None = None) -> list[ExtractedObject]:
    """Merge observations of one category at a similar 3D position (greedy, in order; each observation joins the
    nearest current object of its category within :func:`same_object_distance`, unless that object already
    holds an observation of the same frame whose image box is apart from this one's: :func:`_apart`)."""
    cfg = config or ExtractionConfig()
    groups: list[list[Observation]] = []
    means: list[np.ndarray] = []
    frames_of: list[set[int]] = []
    for o in observations:
        c = np.asarray(o.box.center)
        best, best_d = -1, math.inf
        for k, g in enumerate(groups):
            if g[0].category != o.category:
                continue
            # Two detections of one frame whose image boxes are apart are two objects.
            if o.frame in frames_of[k] and any(p.frame == o.frame and _apart(p.box2d, o.box2d, cfg.side_by_side)
                                               for p in g):
                continue
            d = float(np.linalg.norm(means[k] - c))
            if d < best_d and d <= max(same_object_distance(o.box, cfg), same_object_distance(g[0].box, cfg)):
                best, best_d = k, d
        if best < 0:
            groups.append([o])
            means.append(c.copy())
            frames_of.append({o.frame})
        else:
            groups[best].append(o)
            means[best] += (c - means[best]) / len(groups[best])
            frames_of[best].add(o.frame)
    return _merge_pass([merge_observations(g, elongation_yaw=cfg.elongation_yaw) for g in groups], cfg)


def _merge_pass(objs: list[ExtractedObject], cfg: ExtractionConfig) -> list[ExtractedObject]:
    """Second pass: join the closest pair of one category within the merge distance (of the larger of the two)
    until none is left, so an object whose first views were partial (a far-off centre) is not left split."""
    objs = list(objs)
    while True:
        best, pair = math.inf, None
        for a in range(len(objs)):
            for b in range(a + 1, len(objs)):
                A, B = objs[a], objs[b]
                if A.category != B.category:
                    continue
                d = float(np.linalg.norm(np.subtract(A.box.center, B.box.center)))
                if d > max(same_object_distance(A.box, cfg), same_object_distance(B.box, cfg)) or d >= best:
                    continue
                if any(p.frame == q.frame and _apart(p.box2d, q.box2d, cfg.side_by_side)
                       for p in A.observations for q in B.observations):
                    continue
                best, pair = d, (a, b)
        if pair is None:
            return objs
        a, b = pair
        merged = merge_observations(objs[a].observations + objs[b].observations, elongation_yaw=cfg.elongation_yaw)
        objs = [o for k, o in enumerate(objs) if k not in pair] + [merged]


def suppress_duplicates(detections: Sequence, iou: float = 0.5) -> list[int]:
    """Indices of one frame's detections kept after per-category non-maximum suppression at ``iou`` (the
    per-frame duplicates of one object: two boxes of one class that overlap that much)."""
    order = sorted(range(len(detections)), key=lambda i: -detections[i].score)
    kept: list[int] = []
    for i in order:
        a = detections[i]
        dup = False
        for j in kept:
            b = detections[j]
            if b.category != a.category:
                continue
            ix = max(0.0, min(a.box[2], b.box[2]) - max(a.box[0], b.box[0]))
            iy = max(0.0, min(a.box[3], b.box[3]) - max(a.box[1], b.box[1]))
            inter = ix * iy
            union = (a.box[2] - a.box[0]) * (a.box[3] - a.box[1]) + (b.box[2] - b.box[0]) * (b.box[3] - b.box[1]) - inter
            if union > 0 and inter / union >= iou:
                dup = True
                break
        if not dup:
            kept.append(i)
    return sorted(kept)
