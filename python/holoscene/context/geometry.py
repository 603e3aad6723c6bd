"""Scene geometry as context (after Hoiem, Efros and Hebert, "Putting objects in perspective", 2006), and
same-class containment (a detection inside a better one of its own class). Both are learned from the
labelled scenes and enter :class:`~holoscene.context.ContextModel` as two more likelihood-ratio factors
beside the NBP's (docs/equations.md, "Scene geometry and containment").

**Horizon and heights.** For an object standing on a flat ground seen by a camera of height y_c, its image
height is h = (H_c / y_c) (v_f - v_h): proportional to its foot row v_f below the horizon row v_h (rows
normalised by the image height). So r = log h - log(v_f - v_h) = log(H_c / y_c) depends only on the object's
metric height: per class a learned 1-d distribution (a histogram smoothed by a Gaussian kernel), the road's r is 0 (its top edge is the horizon).
Learning: the horizon of each training scene and the class distributions are estimated jointly (alternating
a grid search of v_h per scene, robust to outliers, with the per-class median / spread of r; start v_h = 0.5);
the classes whose r spreads by at most :data:`GROUND_SPREAD` (robust std) are the *ground* classes, which
locate the horizon; the horizon's prior is the mean / std of the scenes' estimates. A box whose foot is above
the horizon falls in one more cell, "above". At inference the horizon posterior on a grid is the prior times,
per ground-class detection i with score s_i, s_i f_i(v_h) + 1 - s_i (a correct detection follows its class's
distribution, a wrong one says nothing); each detection's factor is E[f_i(v_h)] under the posterior with its
own term left out, where f(r) = p_class(r) / p_any(r), p_any the distribution of every labelled box (the
clutter hypothesis of the potentials: a box of any class).

**Containment.** cont = the largest fraction of a box's area inside another box of its class (a detection:
inside a higher-scoring one). Labelled objects of most classes are seldom inside one of their own class, so a
contained detection is likely a fragment or a duplicate: its factor is p_class(cont bin) / p_class(bin 0) from
the labelled scenes' histogram (10 bins, add-one smoothed). Both factors are mixed with the outlier rate eps:
(1 - eps) f + eps.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .scenes import LabelledScene

__all__ = ["GeometryModel", "learn_geometry", "geometry_factors", "containment", "GROUND_SPREAD"]

#: a class locates the horizon when its r = log h - log(v_f - v_h) has a robust std of at most this (+-28 %)
GROUND_SPREAD = 0.25
_R_LO, _R_HI, _R_BINS = -4.0, 4.0, 320         # histogram of r (bin 0.025)
_CONT_BINS = 10
_GRID = np.linspace(0.0, 1.0, 401)             # horizon rows searched when learning
_MIN_FOOT = 1e-3                                # v_f - v_h below this counts as "above"


def _r(boxes: np.ndarray, H: float, vh) -> tuple[np.ndarray, np.ndarray]:
    """(r, below) of (n, 4) boxes for horizon rows ``vh`` (scalar or (g, 1)): below = foot under the horizon."""
    h = np.maximum(boxes[:, 3] - boxes[:, 1], 1e-3) / H
    d = boxes[:, 3] / H - vh
    below = d > _MIN_FOOT
    return np.log(h) - np.log(np.where(below, d, 1.0)), below


def containment(boxes: np.ndarray, order: np.ndarray | None = None) -> np.ndarray:
    """(n,) largest fraction of each box's area inside another box; with ``order`` (a rank per box, lower =
    better) only inside a better-ranked one."""
    b = np.asarray(boxes, np.float64).reshape(-1, 4)
    n = len(b)
    if n < 2:
        return np.zeros(n)
    ix = np.clip(np.minimum(b[:, None, 2], b[None, :, 2]) - np.maximum(b[:, None, 0], b[None, :, 0]), 0, None)
    iy = np.clip(np.minimum(b[:, None, 3], b[None, :, 3]) - np.maximum(b[:, None, 1], b[None, :, 1]), 0, None)
    area = np.maximum((b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1]), 1e-9)
    frac = ix * iy / area[:, None]
    np.fill_diagonal(frac, 0.0)
    if order is not None:
        frac = np.where(np.asarray(order)[None, :] < np.asarray(order)[:, None], frac, 0.0)
    return np.clip(frac.max(axis=1), 0.0, 1.0)


def _hist(r: np.ndarray, above: int, min_bw: float, smooth: float = 0.5) -> np.ndarray:
    """Probabilities of the r bins plus the last "above" cell: a histogram smoothed by a Gaussian of
    Silverman's bandwidth (at least ``min_bw`` and one bin), add-``smooth`` per cell, r clipped to the range."""
    width = (_R_HI - _R_LO) / _R_BINS
    idx = np.clip(((r - _R_LO) / width).astype(int), 0, _R_BINS - 1)
    c = np.bincount(idx, minlength=_R_BINS).astype(np.float64)
    if len(r) > 1:
        q75, q25 = np.percentile(r, [75, 25])
        spread = min(float(np.std(r)), (q75 - q25) / 1.34) or float(np.std(r))
        bw = max(width, min_bw, 0.9 * spread * len(r) ** -0.2)
        k = np.arange(-int(4 * bw / width) - 1, int(4 * bw / width) + 2) * width
        kern = np.exp(-0.5 * (k / bw) ** 2)
        c = np.convolve(c, kern / kern.sum(), mode="same")
    c = np.append(c, float(above)) + smooth * width / 0.1  # add-``smooth`` per 0.1 of r
    return c / c.sum()


@dataclass
class GeometryModel:
    """Learned horizon prior, per-class r distributions (``r_prob[c]``: _R_BINS cells + "above"), the
    pooled one, the ground classes and the per-class containment histograms."""

    horizon: tuple[float, float]
    r_prob: dict[str, np.ndarray]
    r_any: np.ndarray
    ground: list[str]
    cont_prob: dict[str, np.ndarray]

    def to_dict(self) -> dict:
        """The ``geometry`` block of a version 2 model file (docs/context_files.md)."""
        return {"horizon": [float(v) for v in self.horizon], "r_bins": [_R_LO, _R_HI, _R_BINS],
                "r_prob": {c: v.tolist() for c, v in self.r_prob.items()}, "r_any": self.r_any.tolist(),
                "ground": list(self.ground), "cont_prob": {c: v.tolist() for c, v in self.cont_prob.items()}}

    @classmethod
    def from_dict(cls, d: dict) -> "GeometryModel":
        """The model of a ``geometry`` block (:meth:`to_dict`); ValueError naming the bad field."""
        if list(d.get("r_bins", [])) != [_R_LO, _R_HI, _R_BINS]:
            raise ValueError(f"geometry: r_bins must be {[_R_LO, _R_HI, _R_BINS]}, got {d.get('r_bins')!r}")
        hz = tuple(float(v) for v in d["horizon"])
        rp = {str(c): np.asarray(v, np.float64).reshape(_R_BINS + 1) for c, v in d["r_prob"].items()}
        cp = {str(c): np.asarray(v, np.float64).reshape(_CONT_BINS) for c, v in d["cont_prob"].items()}
        ra = np.asarray(d["r_any"], np.float64).reshape(_R_BINS + 1)
        if len(hz) != 2 or not (np.isfinite(hz).all() and hz[1] > 0) or any(
                not (np.isfinite(v).all() and (v > 0).all()) for v in [ra, *rp.values(), *cp.values()]):
            raise ValueError("geometry: horizon must be [mean, std > 0] and the probabilities finite and > 0")
        return cls(hz, rp, ra, [str(c) for c in d["ground"]], cp)


def _scene_horizon(boxes, cats, H, stats, prior: float) -> float:
    """Grid search of one scene's horizon: the sum over its ground-class objects of the robust distance
    min(|r - median| / spread, 3) (3 for a foot above the horizon) is least; ``prior`` without any."""
    use = [i for i, c in enumerate(cats) if c in stats]
    if not use:
        return prior
    b = boxes[use]
    med = np.array([stats[cats[i]][0] for i in use])
    sd = np.array([stats[cats[i]][1] for i in use])
    r, below = _r(b, H, _GRID[:, None])
    cost = np.where(below, np.minimum(np.abs(r - med) / sd, 3.0), 3.0).sum(axis=1)
    best = np.flatnonzero(cost <= cost.min() + 1e-9)
    return float(_GRID[best[np.argmin(np.abs(_GRID[best] - prior))]])


def learn_geometry(scenes: list[LabelledScene], classes: list[str], bandwidth: float = 0.1,
                   iterations: int = 4) -> GeometryModel:
    """Horizon prior, r distributions, ground classes and containment histograms of ``classes``;
    ``bandwidth``: the least kernel width of the r distributions (a detection's log-height error: the
    NBP's leaf sigma of log h)."""
    data = []
    for s in scenes:
        keep = [k for k, o in enumerate(s.objects) if o.category in classes]
        data.append((np.array([s.objects[k].box for k in keep], np.float64).reshape(-1, 4),
                     [s.objects[k].category for k in keep], float(s.image_size[1])))
    vh = np.full(len(data), 0.5)
    stats: dict[str, tuple[float, float]] = {}
    for _ in range(iterations):
        rs: dict[str, list[np.ndarray]] = {}
        for (b, cats, H), v in zip(data, vh):
            r, below = _r(b, H, v)
            for k, c in enumerate(cats):
                if below[k]:
                    rs.setdefault(c, []).append(r[k])
        stats = {}
        for c, v in rs.items():
            v = np.asarray(v)
            med = float(np.median(v))
            sd = 1.4826 * float(np.median(np.abs(v - med)))
            if len(v) >= 5 and sd <= GROUND_SPREAD:
                stats[c] = (med, max(sd, 0.02))
        if not stats:
            break
        prior = float(np.median(vh))
        vh = np.array([_scene_horizon(b, cats, H, stats, prior) for b, cats, H in data])
    rp, cp, all_r, all_above = {}, {}, [], 0
    for c in classes:
        r_c, above, cont = [], 0, []
        for (b, cats, H), v in zip(data, vh):
            m = np.array([x == c for x in cats], bool)
            if not m.any():
                continue
            r, below = _r(b[m], H, v)
            r_c.append(r[below])
            above += int((~below).sum())
            cont.append(containment(b[m]))
        r_c = np.concatenate(r_c) if r_c else np.zeros(0)
        all_r.append(r_c)
        all_above += above
        rp[c] = _hist(r_c, above, bandwidth)
        cb = np.bincount(np.minimum((np.concatenate(cont) * _CONT_BINS).astype(int), _CONT_BINS - 1),
                         minlength=_CONT_BINS) if cont else np.zeros(_CONT_BINS)
        cp[c] = (cb + 1.0) / (cb.sum() + _CONT_BINS)
    sd = float(np.std(vh)) if len(vh) > 1 else 0.0
    return GeometryModel((float(np.mean(vh)), max(sd, 0.01)), rp, _hist(np.concatenate(all_r), all_above, bandwidth),
                         sorted(stats), cp)


def _cells(r: np.ndarray, below: np.ndarray) -> np.ndarray:
    idx = np.clip(((r - _R_LO) / (_R_HI - _R_LO) * _R_BINS).astype(int), 0, _R_BINS - 1)
    return np.where(below, idx, _R_BINS)


def geometry_factors(g: GeometryModel, boxes: np.ndarray, cats: list[str], scores: np.ndarray, H: float,
                     outlier: float, grid: int = 81) -> tuple[np.ndarray, np.ndarray, float]:
    """Per detection (boxes (n, 4), categories, scores, image height): the geometry factor, the containment
    factor (1 for classes the model lacks) and the posterior mean horizon row (normalised)."""
    n = len(cats)
    f_geo, f_cont = np.ones(n), np.ones(n)
    mu, sd = g.horizon
    if n == 0:
        return f_geo, f_cont, mu
    b = np.asarray(boxes, np.float64).reshape(-1, 4)
    s = np.clip(np.nan_to_num(np.asarray(scores, np.float64), nan=0.0), 0.0, 1.0)
    known = np.array([c in g.r_prob for c in cats], bool)
    vh = mu + sd * np.linspace(-4.0, 4.0, grid)
    r, below = _r(b, H, vh[:, None])                                   # (grid, n)
    cells = _cells(r, below)
    ratio = np.ones_like(r)
    for c in set(cats) & set(g.r_prob):
        m = np.array([x == c for x in cats], bool)
        ratio[:, m] = g.r_prob[c][cells[:, m]] / g.r_any[cells[:, m]]
    ground = np.array([c in g.ground for c in cats], bool)
    term = np.where(ground[None, :], s[None, :] * ratio + 1.0 - s[None, :], 1.0)
    logt = np.log(term)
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
        cont = containment(b[idx], order)
        prob = g.cont_prob[c]
        f = prob[np.minimum((cont * _CONT_BINS).astype(int), _CONT_BINS - 1)] / prob[0]
        f_cont[idx] = 1.0 + (1.0 - outlier) * (f - 1.0)
    return f_geo, f_cont, horizon
