"""Plain numpy implementation of the exact message product of :func:`_core.context.pair_product` (same
definition, same votes), the peer the C++ kernel is checked and timed against (tests, benchmarks)."""
from __future__ import annotations

import numpy as np

from .. import _core
from .relations import relations

__all__ = ["numpy_pair_weights", "states_to_boxes"]

_CUTOFF_Z2 = 36.0


def states_to_boxes(x: np.ndarray) -> np.ndarray:
    """Boxes [x0, y0, x1, y1] (image-normalised) of states (cu, cv, log h, log b)."""
    h, w = np.exp(x[:, 2]), np.exp(x[:, 3])
    return np.stack([x[:, 0] - w / 2, x[:, 1] - h / 2, x[:, 0] + w / 2, x[:, 1] + h / 2], axis=1)


def _bandwidth(sigma, lo, hi, k) -> np.ndarray:
    spread = (np.asarray(hi) - np.asarray(lo)) / np.sqrt(12.0) * float(k) ** (-1.0 / 8)
    return np.maximum(np.sqrt(np.asarray(sigma) ** 2 + spread ** 2), 1e-3)


def _mass(votes: np.ndarray, k: int, bw: np.ndarray, lo, hi) -> np.ndarray:
    """Per source: mass of its votes' kernel density inside the box [lo, hi]."""
    from scipy.special import ndtr

    v = votes.reshape(-1, k, 4)
    p = ndtr((np.asarray(hi) - v) / bw) - ndtr((np.asarray(lo) - v) / bw)
    return np.maximum(np.prod(p, axis=2).mean(axis=1), 1e-6)


def _lr(votes: np.ndarray, k: int, targets: np.ndarray, bw: np.ndarray, volume: float, lo, hi) -> np.ndarray:
    """(n_sources, n_targets) likelihood ratio of each target under each source's k votes."""
    v = votes.reshape(-1, k, 1, 4)
    z2 = (((targets[None, None, :, :] - v) / bw) ** 2).sum(axis=3)
    dens = np.where(z2 < _CUTOFF_Z2, np.exp(-0.5 * z2), 0.0).sum(axis=1)
    return dens * volume / (k * np.prod(np.sqrt(2 * np.pi) * bw)) / _mass(votes, k, bw, lo, hi)[:, None]


def numpy_pair_weights(xa, wa, xb, wb, pot: dict, votes: int, sigma, seed: int) -> np.ndarray:
    """(Na, Nb) normalised weights of the exact product of two children's messages. ``pot``: dict with
    lo_ab, hi_ab, lo_ba, hi_ba, relation_ab, cooccurrence, volume_a, volume_b, outlier, box_lo, box_hi (the
    :class:`_core.context.PairPotential` fields). Votes come from the C++ sampler with the seeds the C++
    product uses, so both compute the same product."""
    ctx = _core.context
    va = ctx.sample_votes(xa, pot["lo_ab"], pot["hi_ab"], votes, seed * 4 + 1)
    vb = ctx.sample_votes(xb, pot["lo_ba"], pot["hi_ba"], votes, seed * 4 + 2)
    lo, hi = pot.get("box_lo", np.full(4, -np.inf)), pot.get("box_hi", np.full(4, np.inf))
    la = _lr(va, votes, xb, _bandwidth(sigma, pot["lo_ab"], pot["hi_ab"], votes), pot["volume_b"], lo, hi)
    lb = _lr(vb, votes, xa, _bandwidth(sigma, pot["lo_ba"], pot["hi_ba"], votes), pot["volume_a"], lo, hi).T
    rel = np.asarray(pot["relation_ab"])[relations(states_to_boxes(xa), states_to_boxes(xb))]
    psi = (1 - pot["outlier"]) * la * lb * len(pot["relation_ab"]) * rel + pot["outlier"]
    w = np.outer(wa, wb) * (pot["cooccurrence"] * psi + 1 - pot["cooccurrence"])
    return w / w.sum()
