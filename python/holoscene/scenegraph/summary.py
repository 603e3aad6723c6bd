"""Bounded memory per global object: the oldest members of one category of a :class:`.merge.GlobalNode`,
folded into one :class:`MemberSummary` once the node holds more than ``MergeConfig.max_members`` members.

A summary keeps exactly what the node's sums need (the frame-count-weighted centre sum and its weight, the
best score, the tag set, the frames seen as sorted ``[start, end)`` ranges) and, for what needs the individual
values (the median size and diagonal, the score-weighted mean centre, yaw and colour of the merged box), a
deterministic, evenly spaced reservoir of at most ``cap`` observations and diagonals. When new values are
folded in, each side keeps a share of the reservoir proportional to how many values it stands for, so the
reservoir stays an even thinning of everything folded in (docs/equations.md, "Global merge beyond K members").
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence, TypeVar

import numpy as np

from .extraction import ExtractedObject, Observation
from .model import Box3D

__all__ = ["MemberSummary", "thin_evenly", "to_ranges", "expand_ranges", "union_ranges"]

T = TypeVar("T")


def thin_evenly(items: Sequence[T], n: int) -> list[T]:
    """``n`` items at evenly spaced indices (first and last included); all of them when there are no more."""
    if len(items) <= n:
        return list(items)
    if n <= 0:
        return []
    if n == 1:
        return [items[0]]
    return [items[int(i)] for i in np.linspace(0, len(items) - 1, n).round()]


def _fold(kept: list[T], n_kept: int, new: Sequence[T], n_new: int, cap: int) -> list[T]:
    """Reservoir standing for ``n_kept`` values, plus ``new`` standing for ``n_new``: at most ``cap`` values,
    each side's share in proportion to the values it stands for."""
    if len(kept) + len(new) <= cap:
        return list(kept) + list(new)
    k_old = int(round(cap * n_kept / (n_kept + n_new)))
    return thin_evenly(kept, k_old) + thin_evenly(new, cap - k_old)


# A reservoir observation as one float64 row (frame, score, centre, size, yaw, colour, tag id, image box; NaN =
# none): 136 bytes instead of a ~0.8 KB Observation object, the memory a long run's global objects fill up with.
_ROW = 17


def _rows(obs: Sequence[Observation]) -> np.ndarray:
    out = np.full((len(obs), _ROW), np.nan)
    for r, o in zip(out, obs):
        r[:9] = (o.frame, o.score, *o.box.center, *o.box.size, o.box.yaw)
        if o.color is not None:
            r[9:12] = o.color
        if o.tag_id is not None:
            r[12] = o.tag_id
        if o.box2d is not None:
            r[13:17] = o.box2d
    return out


def _observations(rows: np.ndarray, category: str) -> list[Observation]:
    out = []
    for r in rows.tolist():
        box = Box3D(tuple(r[2:5]), tuple(r[5:8]), r[8])
        out.append(Observation(int(r[0]), category, r[1], box, None if r[9] != r[9] else tuple(r[9:12]),
                               None if r[12] != r[12] else int(r[12]), None if r[13] != r[13] else tuple(r[13:17])))
    return out


def _fold_rows(kept: np.ndarray, n_kept: int, new: np.ndarray, n_new: int, cap: int) -> np.ndarray:
    """:func:`_fold` of reservoir rows (the same rows :func:`_fold` would pick of the observations)."""
    pick = lambda rows, n: rows[np.asarray(thin_evenly(range(len(rows)), n), dtype=np.intp).reshape(-1)]
    if len(kept) + len(new) <= cap:
        return np.concatenate([kept, new])
    k_old = int(round(cap * n_kept / (n_kept + n_new)))
    return np.concatenate([pick(kept, k_old), pick(new, cap - k_old)])


def to_ranges(frames) -> list[tuple[int, int]]:
    """Sorted ``[start, end)`` runs of a set of frame indices."""
    out: list[tuple[int, int]] = []
    for f in sorted(set(frames)):
        if out and out[-1][1] == f:
            out[-1] = (out[-1][0], f + 1)
        else:
            out.append((f, f + 1))
    return out


def union_ranges(*parts) -> np.ndarray:
    """Sorted, disjoint ``[start, end)`` runs (an (n, 2) int64 array, 16 bytes a run) covering every run of
    ``parts`` (each a sequence of runs): merged run by run, never expanded to frames."""
    r = np.concatenate([np.asarray(p, dtype=np.int64).reshape(-1, 2) for p in parts] + [np.zeros((0, 2), np.int64)])
    if len(r) < 2:
        return r
    r = r[np.argsort(r[:, 0], kind="stable")]
    ends = np.maximum.accumulate(r[:, 1])
    first = np.r_[True, r[1:, 0] > ends[:-1]]  # a run that starts after every earlier one ended opens a group
    last = np.r_[first[1:], True]
    return np.stack([r[first, 0], ends[last]], axis=1)


def expand_ranges(ranges) -> list[int]:
    """The frame indices of ``[start, end)`` runs."""
    return [f for a, b in ranges for f in range(a, b)]


@dataclass
class MemberSummary:
    """Members of one category of a global node, folded (module docstring)."""

    category: str
    cap: int
    score: float = 0.0
    weight: float = 0.0  # sum of the members' frame counts: their weight in GlobalNode.center
    center_sum: np.ndarray = field(default_factory=lambda: np.zeros(3))
    n_members: int = 0
    diags: list[float] = field(default_factory=list)  # evenly thinned box diagonals of the members
    n_obs: int = 0
    rows: np.ndarray = field(default_factory=lambda: np.zeros((0, _ROW)))  # the reservoir: evenly thinned, <= cap
    frame_ranges: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), np.int64))  # (n, 2) runs
    tag_ids: set[int] = field(default_factory=set)

    def add(self, members: Sequence[ExtractedObject]) -> None:
        """Fold ``members`` (oldest first) in."""
        w = [float(max(m.n_frames, 1)) for m in members]
        self.weight += sum(w)
        self.center_sum = self.center_sum + sum(wi * np.asarray(m.box.center, dtype=float) for wi, m in zip(w, members))
        self.diags = _fold(self.diags, self.n_members, [float(np.linalg.norm(m.box.size)) for m in members],
                           len(members), self.cap)
        self.n_members += len(members)
        obs = [o for m in members for o in m.observations]
        self.rows = _fold_rows(self.rows, self.n_obs, _rows(obs), len(obs), self.cap)
        self.n_obs += len(obs)
        self.frame_ranges = union_ranges(self.frame_ranges, *(to_ranges(m.frames) for m in members))
        self.tag_ids.update(t for m in members for t in m.tag_ids)
        self.score = max([self.score] + [m.score for m in members])

    def absorb(self, other: "MemberSummary") -> None:
        """Fold another summary of the same category in (two nodes joined)."""
        self.weight += other.weight
        self.center_sum = self.center_sum + other.center_sum
        self.diags = _fold(self.diags, self.n_members, other.diags, other.n_members, self.cap)
        self.n_members += other.n_members
        self.rows = _fold_rows(self.rows, self.n_obs, other.rows, other.n_obs, self.cap)
        self.n_obs += other.n_obs
        self.frame_ranges = union_ranges(self.frame_ranges, other.frame_ranges)
        self.tag_ids |= other.tag_ids
        self.score = max(self.score, other.score)

    @property
    def observations(self) -> list[Observation]:
        """The reservoir as observations (made from its rows when asked for)."""
        return _observations(self.rows, self.category)

    def center(self) -> np.ndarray:
        """Frame-count-weighted mean centre of the folded members (exact)."""
        return self.center_sum / self.weight
