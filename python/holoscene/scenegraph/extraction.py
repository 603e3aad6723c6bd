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

__all__ = ["Observation", "ExtractedObject", "ExtractionConfig", "extract_objects", "same_object_distance"]


@dataclass
class Observation:
    """One detection of one frame lifted to 3D."""

    frame: int
    category: str
    score: float
    box: Box3D
    color: tuple[float, float, float] | None = None
    tag_id: int | None = None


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
        return len(set(self.frames))


@dataclass
class ExtractionConfig(Config):
    """Settings of :func:`extract_objects`."""

    merge_distance: float = option(0.25, gt=0, doc="merge centres closer than this (m) ...")
    merge_size_fraction: float = option(0.5, gt=0, doc="... or closer than this fraction of the object's diagonal")


def same_object_distance(box: Box3D, cfg: ExtractionConfig) -> float:
    """Largest centre distance at which two observations of one category are the same object."""
    return max(cfg.merge_distance, cfg.merge_size_fraction * float(np.linalg.norm(box.size)))


def _yaw_mean(yaws: Sequence[float], weights: Sequence[float]) -> float:
    """Mean of footprint yaws modulo pi/2 (a rectangle's yaw is ambiguous by quarter turns)."""
    a = 4.0 * np.asarray(yaws, dtype=float)
    w = np.asarray(weights, dtype=float)
    return float(math.atan2(np.sum(w * np.sin(a)), np.sum(w * np.cos(a))) / 4.0)


def merge_observations(obs: Sequence[Observation]) -> ExtractedObject:
    """One object from observations of one category (weighted by score)."""
    w = np.array([max(o.score, 1e-3) for o in obs])
    centers = np.array([o.box.center for o in obs])
    center = (w[:, None] * centers).sum(0) / w.sum()
    # Sizes: a rectangle's x/y extents swap with a quarter turn of yaw, so sort them along the mean yaw.
    yaw = _yaw_mean([o.box.yaw for o in obs], w)
    sizes = []
    for o in obs:
        sx, sy, sz = o.box.size
        turn = round((o.box.yaw - yaw) / (math.pi / 2))
        sizes.append((sy, sx, sz) if turn % 2 else (sx, sy, sz))
    size = np.median(np.array(sizes), axis=0)
    cols = [o.color for o in obs if o.color is not None]
    color = tuple(int(round(c)) for c in np.clip(np.mean(cols, axis=0), 0, 255)) if cols else None
    tags = sorted({o.tag_id for o in obs if o.tag_id is not None})
    return ExtractedObject(obs[0].category, Box3D(tuple(center), tuple(size), yaw), float(max(o.score for o in obs)),
                           color, sorted({o.frame for o in obs}), list(obs), tags)


def extract_objects(observations: Iterable[Observation], config: ExtractionConfig | None = None) -> list[ExtractedObject]:
    """Merge observations of one category at a similar 3D position (greedy, in order; each observation joins the
    nearest current object of its category within :func:`same_object_distance`)."""
    cfg = config or ExtractionConfig()
    groups: list[list[Observation]] = []
    means: list[np.ndarray] = []
    for o in observations:
        c = np.asarray(o.box.center)
        best, best_d = -1, math.inf
        for k, g in enumerate(groups):
            if g[0].category != o.category:
                continue
            d = float(np.linalg.norm(means[k] - c))
            if d < best_d and d <= max(same_object_distance(o.box, cfg), same_object_distance(g[0].box, cfg)):
                best, best_d = k, d
        if best < 0:
            groups.append([o])
            means.append(c.copy())
        else:
            groups[best].append(o)
            means[best] += (c - means[best]) / len(groups[best])
    return [merge_observations(g) for g in groups]
