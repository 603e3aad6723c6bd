"""Potentials of the context model learned from labelled scenes (docs/equations.md, "Context model").

* ``cooccurrence[a, b]``: number of scenes holding both classes (diagonal: scenes holding the class);
  ``phi[a, b] = M_ab / sqrt(M_aa M_bb)`` in [0, 1], the normalised co-occurrence potential;
* ``relation_counts[a, b, r]``: over every pair (an object of a, an object of b) of one scene, how often the
  relation of a's box to b's box is r (:data:`~holoscene.context.relations.RELATIONS`);
  ``relation[a, b] = (counts + 1) / (sum + 5)`` (Laplace-smoothed, sums to 1);
* ``offset_lo/offset_hi[a, b]``: the interval [a, b] (``quantiles``, default 2 % and 98 %) of
  state(b) - state(a) over the same pairs, per state dimension (cu, cv, log h, log b); the message from a
  samples b's position in it;
* ``volume[c]``: the state-space volume where a false detection of c may land: the product over
  dimensions of the 1 %-99 % range of the states of all labelled boxes (the same for every class), so
  1 / volume is the density of a box placed at random (the clutter hypothesis); ``box_lo``/``box_hi``
  are that range, to which the message densities are truncated.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .relations import RELATIONS, box_states, relations
from .scenes import LabelledScene

__all__ = ["Potentials", "learn_potentials", "mutual_information"]

# Offset interval of a pair never seen together: uninformative (the whole image, sizes within e^+-4).
_WIDE_LO = np.array([-1.0, -1.0, -4.0, -4.0])
_WIDE_HI = -_WIDE_LO
_MIN_WIDTH = 1e-3


@dataclass
class Potentials:
    """Learned pairwise statistics over ``classes`` (array axes follow the class order)."""

    classes: list[str]
    num_scenes: int
    cooccurrence: np.ndarray     # (C, C) scene counts
    relation_counts: np.ndarray  # (C, C, 5)
    offset_lo: np.ndarray        # (C, C, 4)
    offset_hi: np.ndarray        # (C, C, 4)
    volume: np.ndarray           # (C,)
    box_lo: np.ndarray = None    # (4,) the state box where boxes occur (clutter is uniform on it)
    box_hi: np.ndarray = None

    def __post_init__(self) -> None:
        if self.box_lo is None or self.box_hi is None:  # unbounded box of the right volume
            self.box_lo, self.box_hi = np.full(4, -np.inf), np.full(4, np.inf)

    def index(self, c: str) -> int:
        """Index of class ``c`` on the arrays' axes."""
        return self.classes.index(c)

    @property
    def phi(self) -> np.ndarray:
        """(C, C) normalised co-occurrence in [0, 1]: counts / sqrt(n_a n_b)."""
        d = np.sqrt(np.outer(np.diag(self.cooccurrence), np.diag(self.cooccurrence)).astype(np.float64))
        with np.errstate(invalid="ignore", divide="ignore"):
            p = np.where(d > 0, self.cooccurrence / np.where(d > 0, d, 1.0), 0.0)
        return np.clip(p, 0.0, 1.0)

    @property
    def relation(self) -> np.ndarray:
        """(C, C, 5) relation probabilities of a to b (counts + 1, normalised)."""
        c = self.relation_counts.astype(np.float64) + 1.0
        return c / c.sum(axis=2, keepdims=True)

    def information(self) -> np.ndarray:
        """(C, C) symmetric information of each pair's learned relation: the mean over both directions of
        KL(relation distribution || uniform) in nats (0 for a pair never seen together)."""
        R = self.relation
        kl = np.sum(R * np.log(R * R.shape[2]), axis=2)
        return (kl + kl.T) / 2.0

    def to_dict(self) -> dict:
        """The potentials as JSON-ready lists."""
        return {"classes": list(self.classes), "num_scenes": int(self.num_scenes),
                "cooccurrence": self.cooccurrence.astype(int).tolist(),
                "relation_counts": self.relation_counts.astype(int).tolist(), "relations": list(RELATIONS),
                "offset_lo": self.offset_lo.tolist(), "offset_hi": self.offset_hi.tolist(),
                "volume": self.volume.tolist(),
                "box_lo": [float(v) if np.isfinite(v) else None for v in self.box_lo],
                "box_hi": [float(v) if np.isfinite(v) else None for v in self.box_hi]}

    @classmethod
    def from_dict(cls, d: dict) -> "Potentials":
        """Potentials from ``to_dict``'s form (shapes checked)."""
        C = len(d["classes"])
        p = cls(list(d["classes"]), int(d["num_scenes"]), np.asarray(d["cooccurrence"], np.int64).reshape(C, C),
                np.asarray(d["relation_counts"], np.int64).reshape(C, C, len(RELATIONS)),
                np.asarray(d["offset_lo"], np.float64).reshape(C, C, 4),
                np.asarray(d["offset_hi"], np.float64).reshape(C, C, 4), np.asarray(d["volume"], np.float64).reshape(C),
                np.array([-np.inf if v is None else v for v in d.get("box_lo", [None] * 4)], np.float64),
                np.array([np.inf if v is None else v for v in d.get("box_hi", [None] * 4)], np.float64))
        if not (np.isfinite(p.offset_lo).all() and np.isfinite(p.offset_hi).all() and (p.offset_lo <= p.offset_hi).all()
                and (p.volume > 0).all()):
            raise ValueError("potentials: offsets must be finite with lo <= hi and volumes > 0")
        return p


def learn_potentials(scenes: list[LabelledScene], classes: list[str] | None = None,
                     quantiles: tuple[float, float] = (0.02, 0.98)) -> Potentials:
    """Count co-occurrences, relations and offsets over ``scenes`` (classes: all that occur, sorted)."""
    if not scenes:
        raise ValueError("scenes must not be empty")
    q_lo, q_hi = quantiles
    if not 0.0 <= q_lo < q_hi <= 1.0:
        raise ValueError(f"quantiles must satisfy 0 <= lo < hi <= 1, got {quantiles}")
    cls = sorted({c for s in scenes for c in s.categories()}) if classes is None else list(classes)
    if not cls:
        raise ValueError("scenes hold no objects")
    idx = {c: i for i, c in enumerate(cls)}
    C = len(cls)
    M = np.zeros((C, C), np.int64)
    R = np.zeros((C, C, len(RELATIONS)), np.int64)
    offsets: dict[tuple[int, int], list[np.ndarray]] = {}
    states: list[list[np.ndarray]] = [[] for _ in range(C)]
    for s in scenes:
        by = {}
        for o in s.objects:
            if o.category in idx:
                by.setdefault(idx[o.category], []).append(o.box)
        present = sorted(by)
        for i in present:
            for j in present:
                M[i, j] += 1
        st = {i: box_states(by[i], s.image_size) for i in present}
        for i in present:
            states[i].append(st[i])
        for i in present:
            for j in present:
                if i == j:
                    continue
                R[i, j] += np.bincount(relations(by[i], by[j]).ravel(), minlength=len(RELATIONS))
                offsets.setdefault((i, j), []).append((st[j][None, :, :] - st[i][:, None, :]).reshape(-1, 4))
    lo = np.broadcast_to(_WIDE_LO, (C, C, 4)).copy()
    hi = np.broadcast_to(_WIDE_HI, (C, C, 4)).copy()
    for (i, j), rows in offsets.items():
        d = np.concatenate(rows)
        lo[i, j] = np.quantile(d, q_lo, axis=0)
        hi[i, j] = np.maximum(np.quantile(d, q_hi, axis=0), lo[i, j] + _MIN_WIDTH)
    # Clutter: a false detection is a box placed anywhere boxes of any class appear, so one volume for all.
    allx = np.concatenate([x for st in states for x in st])
    box_lo = np.quantile(allx, 0.01, axis=0)
    box_hi = np.maximum(np.quantile(allx, 0.99, axis=0), box_lo + 0.01)
    vol = np.full(C, float(np.prod(box_hi - box_lo)))
    return Potentials(cls, len(scenes), M, R, lo, hi, vol, box_lo, box_hi)


def mutual_information(scenes_or_counts, classes: list[str] | None = None) -> np.ndarray:
    """(C, C) mutual information (nats) of the classes' presence indicators over scenes, from a
    :class:`Potentials` (its co-occurrence counts) or a list of scenes; add-one smoothed 2x2 tables."""
    P = scenes_or_counts if isinstance(scenes_or_counts, Potentials) else learn_potentials(scenes_or_counts, classes)
    M = P.cooccurrence.astype(np.float64)
    n = float(P.num_scenes)
    occ = np.diag(M)
    C = len(occ)
    mi = np.zeros((C, C))
    for i in range(C):
        for j in range(C):
            if i == j:
                continue
            t = np.array([[n - occ[i] - occ[j] + M[i, j], occ[j] - M[i, j]], [occ[i] - M[i, j], M[i, j]]]) + 1.0
            t /= t.sum()
            pi, pj = t.sum(axis=1), t.sum(axis=0)
            mi[i, j] = float(np.sum(t * np.log(t / np.outer(pi, pj))))
    return mi
