"""Particle nonparametric belief propagation on a :class:`~holoscene.context.tree.ContextTree`
(docs/equations.md, "Context model"; the products and the sampling run in C++, ``_core.context``).

Leaf beliefs: for each class, a Gaussian mixture over box states with one component per detection, weighted
by the detection scores (normalised), standard deviation ``sigma`` per dimension; its particles are the
components (resampled to L by weight when there are more). Bottom-up, every merge of the tree multiplies
its children's messages into pair particles over the link classes (:func:`_core.context.pair_product`:
each particle votes k positions of the other class from the learned offset interval, the pair's weight is
the product of the two children's weights, of the two vote likelihoods and of the relation potential,
mixed with the co-occurrence phi and the outlier rate eps), kept at L particles by resampling. A child with
no detections passes its sibling's belief up unchanged. The root's most weighted pair is the most
consistent configuration.
Top-down, every detection of a class c is scored against the root belief of each class linked to c:
f = phi ((1 - eps) E_root[LR(x_c | votes of the linked class)] + eps) + (1 - phi)
(:func:`_core.context.context_factor`),
the product of its factors is its context likelihood ratio LR, and its score s becomes
s LR^beta / (s LR^beta + 1 - s) (posterior odds = prior odds x LR; LR = 1 leaves s unchanged).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import _core
from .._validation import check_memory
from .potentials import Potentials
from .tree import ContextTree

__all__ = ["Belief", "NBPResult", "run_nbp", "pair_potential"]

_ctx = _core.context


@dataclass
class Belief:
    """Weighted particles of one node: ``index[c]`` = the detection (component) of leaf class c in each
    particle, for the classes of the node that have detections."""

    index: dict[str, np.ndarray]
    weight: np.ndarray

    def __len__(self) -> int:
        return len(self.weight)


@dataclass
class NBPResult:
    """Context likelihood ratios per class (one per detection), the root configuration (class -> detection
    index) and the root belief."""

    ratio: dict[str, np.ndarray]
    configuration: dict[str, int]
    root: Belief | None


def pair_potential(P: Potentials, a: str, b: str, outlier: float = 0.0):
    """The C++ potential of the link (a, b); ``outlier``: probability that a pair violates the relation."""
    i, j = P.index(a), P.index(b)
    return _ctx.PairPotential(P.offset_lo[i, j].copy(), P.offset_hi[i, j].copy(), P.offset_lo[j, i].copy(),
                              P.offset_hi[j, i].copy(), P.relation[i, j].copy(), float(P.phi[i, j]),
                              float(P.volume[i]), float(P.volume[j]), float(outlier), P.box_lo.copy(),
                              P.box_hi.copy())


def _unique_rows(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``np.unique(rows, axis=0, return_inverse=True)`` for small non-negative integer rows, through one
    mixed-radix int64 key per row (first column most significant: the same lexicographic order), which is
    several times faster than the row sort; the row sort when the keys would not fit."""
    lo = rows.min(axis=0) if len(rows) else np.zeros(rows.shape[1], rows.dtype)
    radix = (rows.max(axis=0) - lo + 1) if len(rows) else np.ones(rows.shape[1], rows.dtype)
    if len(rows) == 0 or np.prod(radix.astype(np.float64)) >= 2.0 ** 62:
        uniq, inv = np.unique(rows, axis=0, return_inverse=True)
        return uniq, inv.ravel()
    key = np.zeros(len(rows), np.int64)
    for k in range(rows.shape[1]):
        key = key * int(radix[k]) + (rows[:, k] - lo[k]).astype(np.int64)
    _, first, inv = np.unique(key, return_index=True, return_inverse=True)
    return rows[first], inv.ravel()


def _merge_duplicates(b: Belief) -> Belief:
    """The same mixture with identical particles (resampling repeats them) merged, their weights summed:
    later products and factors then evaluate each distinct configuration once."""
    keys = list(b.index)
    rows = np.stack([b.index[c] for c in keys], axis=1)
    uniq, inv = _unique_rows(rows)
    if len(uniq) == len(rows):
        return b
    w = np.bincount(inv.ravel(), weights=b.weight, minlength=len(uniq))
    return Belief({c: uniq[:, k] for k, c in enumerate(keys)}, w)


def _leaf(scores: np.ndarray, L: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    w = np.clip(np.asarray(scores, np.float64), 1e-6, None)
    w = w / w.sum()
    if len(w) <= L:
        return np.arange(len(w)), w
    u = (rng.random() + np.arange(L)) / L  # systematic resampling
    idx = np.minimum(np.searchsorted(np.cumsum(w), u), len(w) - 1)
    return idx, np.full(L, 1.0 / L)


# Bytes the C++ pair product allocates: per pair of the exact product two float messages, the transposed one,
# two int indices and a double weight; per vote a 4-d double state and a float in the kernel; per proposal
# two indices and a weight.
_EXACT_PAIR_BYTES, _VOTE_BYTES, _PROPOSAL_BYTES = 3 * 4 + 2 * 4 + 8, 4 * 8 + 4 * 4, 2 * 4 + 8


def _check_pair_budget(na: int, nb: int, particles: int, votes: int, proposals: int, exact: bool, pair) -> None:
    """The memory budget of one pair product, before the C++ allocates it (particles, votes and proposals
    are free config numbers: ``particles=10**7`` with ``exact`` would ask for terabytes)."""
    pairs = float(na) * nb
    need = (na + nb) * float(votes) * _VOTE_BYTES + (
        pairs * _EXACT_PAIR_BYTES if exact or pairs <= particles else float(proposals) * _PROPOSAL_BYTES) + (
        min(pairs, float(particles)) * _PROPOSAL_BYTES)  # the resampled belief
    check_memory(f"context NBP (particles={particles}, votes={votes}, proposals={proposals}, exact={exact}): "
                 f"the pair product of {pair[0]!r} x {pair[1]!r} ({na} x {nb} particles)", need)


def run_nbp(tree: ContextTree, P: Potentials, states: dict[str, np.ndarray], scores: dict[str, np.ndarray], *,
            particles: int = 100, votes: int = 8, sigma=(0.02, 0.02, 0.1, 0.1), exact: bool = False,
            proposals: int = 400, outlier: float = 0.05, seed: int = 0,
            potential_cache: dict | None = None) -> NBPResult:
    """One frame: ``states[c]`` (n_c, 4) and ``scores[c]`` (n_c,) of each class's detections."""
    sig = np.asarray(sigma, np.float64)
    rng = np.random.default_rng([int(seed) & 0xFFFFFFFF, 0x5EED])
    cache = {} if potential_cache is None else potential_cache

    def pot(a: str, b: str):
        if (a, b) not in cache:
            cache[(a, b)] = pair_potential(P, a, b, outlier)
        return cache[(a, b)]

    A = P.cooccurrence
    beliefs: dict[tuple, Belief | None] = {}
    for c in tree.classes:
        if c in states and len(states[c]):
            idx, w = _leaf(scores[c], particles, rng)
            beliefs[(c,)] = Belief({c: idx}, w)
        else:
            beliefs[(c,)] = None
    links: list[tuple[str, str]] = []
    best_cfg: dict[str, int] = {}
    for m, (left, right, link) in enumerate(tree.merges):
        ba, bb = beliefs.pop(left), beliefs.pop(right)
        if ba is None or bb is None:
            beliefs[left + right] = ba if bb is None else bb
            continue
        a, b = link
        if a not in ba.index or b not in bb.index:  # the learned link is absent: the best present pair
            pairs = [(x, y) for x in ba.index for y in bb.index]
            a, b = max(pairs, key=lambda p: (A[P.index(p[0]), P.index(p[1])], -P.index(p[0]), -P.index(p[1])))
        links.append((a, b))
        xa = states[a][ba.index[a]]
        xb = states[b][bb.index[b]]
        _check_pair_budget(len(xa), len(xb), particles, votes, proposals, exact, (a, b))
        r = _ctx.pair_product(np.ascontiguousarray(xa), ba.weight, np.ascontiguousarray(xb), bb.weight, pot(a, b),
                              particles, votes, sig, exact, proposals, int(seed) * 1000003 + m)
        ia, ib = np.asarray(r["index_a"]), np.asarray(r["index_b"])
        idx = {c: v[ia] for c, v in ba.index.items()}
        idx.update({c: v[ib] for c, v in bb.index.items()})
        beliefs[left + right] = _merge_duplicates(Belief(idx, np.asarray(r["weight"])))
        ba_i, bb_i = r["best"]
        best_cfg = {c: int(v[ba_i]) for c, v in ba.index.items()}
        best_cfg.update({c: int(v[bb_i]) for c, v in bb.index.items()})
    root = beliefs.get(tree.root)
    if root is not None and not links:  # a single class present: its best detection
        best_cfg = {c: int(v[int(np.argmax(root.weight))]) for c, v in root.index.items()}
    ratio = {c: np.ones(len(states[c])) for c in states if c in tree.classes}
    if root is not None:
        for k, (a, b) in enumerate(links):
            for t, s in ((a, b), (b, a)):
                # The root's marginal of s: its distinct detections with their summed weights.
                ids, inv = np.unique(root.index[s], return_inverse=True)
                ws = np.bincount(inv.ravel(), weights=root.weight, minlength=len(ids))
                src = np.ascontiguousarray(states[s][ids])
                f = _ctx.context_factor(np.ascontiguousarray(states[t]), src, ws, pot(t, s), votes, sig,
                                        int(seed) * 7919 + 2 * k + (t == b))
                ratio[t] = ratio[t] * np.asarray(f)
    return NBPResult(ratio, best_cfg, root)
