"""Plain numpy implementation of :func:`holoscene.context.geometry.geometry_factors` (same definition,
module docstring of :mod:`holoscene.context.geometry`): the peer the C++ core's factors are checked and timed
against (tests, benchmarks/context_nbp.py). Not used by inference."""
from __future__ import annotations

import numpy as np

from .geometry import _CONT_BINS, _MIN_FOOT, _R_BINS, _R_HI, _R_LO, GeometryModel

__all__ = ["numpy_containment", "numpy_geometry_factors"]


def numpy_containment(boxes: np.ndarray, order: np.ndarray | None = None) -> np.ndarray:
    """(n,) largest fraction of each box's area inside another box (with ``order``: a better-ranked one)."""
    b = np.asarray(boxes, np.float64).reshape(-1, 4)
    if len(b) < 2:
        return np.zeros(len(b))
    ix = np.clip(np.minimum(b[:, None, 2], b[None, :, 2]) - np.maximum(b[:, None, 0], b[None, :, 0]), 0, None)
    iy = np.clip(np.minimum(b[:, None, 3], b[None, :, 3]) - np.maximum(b[:, None, 1], b[None, :, 1]), 0, None)
    area = np.maximum((b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1]), 1e-9)
    frac = ix * iy / area[:, None]
    np.fill_diagonal(frac, 0.0)
    if order is not None:
        frac = np.where(np.asarray(order)[None, :] < np.asarray(order)[:, None], frac, 0.0)
    return np.clip(frac.max(axis=1), 0.0, 1.0)


def numpy_geometry_factors(g: GeometryModel, boxes: np.ndarray, cats: list[str], scores: np.ndarray, H: float,
                           outlier: float, grid: int = 81) -> tuple[np.ndarray, np.ndarray, float]:
    """(geometry factors, containment factors, posterior mean horizon row), as the C++ core computes them."""
    n = len(cats)
    f_geo, f_cont = np.ones(n), np.ones(n)
    mu, sd = g.horizon
    if n == 0:
        return f_geo, f_cont, mu
    b = np.asarray(boxes, np.float64).reshape(-1, 4)
    s = np.clip(np.nan_to_num(np.asarray(scores, np.float64), nan=0.0), 0.0, 1.0)
    known = np.array([c in g.r_prob for c in cats], bool)
    vh = mu + sd * np.linspace(-4.0, 4.0, grid)
    h = np.maximum(b[:, 3] - b[:, 1], 1e-3) / H
    d = b[None, :, 3] / H - vh[:, None]                                 # (grid, n)
    below = d > _MIN_FOOT
    r = np.log(h)[None, :] - np.log(np.where(below, d, 1.0))
    cells = np.clip(((r - _R_LO) / (_R_HI - _R_LO) * _R_BINS).astype(int), 0, _R_BINS - 1)
    cells = np.where(below, cells, _R_BINS)
    ratio = np.ones_like(r)
    for c in set(cats) & set(g.r_prob):
        m = np.array([x == c for x in cats], bool)
        ratio[:, m] = g.r_prob[c][cells[:, m]] / g.r_any[cells[:, m]]
    ground = np.array([c in g.ground and c in g.r_prob for c in cats], bool)
    logt = np.log(np.where(ground[None, :], s[None, :] * ratio + 1.0 - s[None, :], 1.0))
    logpost = -0.5 * ((vh - mu) / sd) ** 2 + logt.sum(axis=1)           # (grid,)
    loo = logpost[:, None] - logt                                       # each detection's own term left out
    w = np.exp(loo - loo.max(axis=0, keepdims=True))
    w /= w.sum(axis=0, keepdims=True)
    f_geo = np.where(known, 1.0 + (1.0 - outlier) * ((w * ratio).sum(axis=0) - 1.0), 1.0)  # = (1-eps) f + eps
    p = np.exp(logpost - logpost.max())
    horizon = float((p * vh).sum() / p.sum())
    for c in set(cats) & set(g.cont_prob):
        idx = [i for i, x in enumerate(cats) if x == c]
        if len(idx) < 2:
            continue
        order = np.empty(len(idx), np.int64)
        order[np.lexsort((np.arange(len(idx)), -s[idx]))] = np.arange(len(idx))  # best score first, then input
        cont = numpy_containment(b[idx], order)
        prob = g.cont_prob[c]
        f = prob[np.minimum((cont * _CONT_BINS).astype(int), _CONT_BINS - 1)] / prob[0]
        f_cont[idx] = 1.0 + (1.0 - outlier) * (f - 1.0)
    return f_geo, f_cont, horizon
