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

from .. import _core
from .scenes import LabelledScene

__all__ = ["GeometryModel", "learn_geometry", "geometry_factors", "containment", "GROUND_SPREAD"]

#: a class locates the horizon when its r = log h - log(v_f - v_h) has a robust std of at most this (+-28 %)
GROUND_SPREAD = 0.25
# the r histogram (bin 0.025), containment bins and the least foot-to-horizon distance: the C++ core's
_R_LO, _R_HI, _R_BINS = _core.context.R_LO, _core.context.R_HI, _core.context.R_BINS
_CONT_BINS, _MIN_FOOT = _core.context.CONT_BINS, _core.context.MIN_FOOT
_GRID = np.linspace(0.0, 1.0, 401)             # horizon rows searched when learning


def _r(boxes: np.ndarray, H: float, vh) -> tuple[np.ndarray, np.ndarray]:
    """(r, below) of (n, 4) boxes for horizon rows ``vh`` (scalar or (g, 1)): below = foot under the horizon."""
    h = np.maximum(boxes[:, 3] - boxes[:, 1], 1e-3) / H
    d = boxes[:, 3] / H - vh
    below = d > _MIN_FOOT
    return np.log(h) - np.log(np.where(below, d, 1.0)), below


def _boxes(boxes) -> np.ndarray:
    b = np.asarray(boxes, np.float64)
    if b.size == 0:
        return np.zeros((0, 4))
    if b.ndim != 2 or b.shape[1] != 4:
        raise ValueError(f"boxes must be (n, 4) [x0, y0, x1, y1], got shape {b.shape}")
    return np.ascontiguousarray(b)


def containment(boxes: np.ndarray, order: np.ndarray | None = None) -> np.ndarray:
    """(n,) largest fraction of each box's area inside another box; with ``order`` (a rank per box, lower =
    better) only inside a better-ranked one (the C++ core's)."""
    b = _boxes(boxes)
    try:
        rank = [] if order is None else [int(v) for v in np.asarray(order).reshape(-1)]
    except (TypeError, ValueError, OverflowError):
        rank = None
    if rank is None or any(not -2**31 <= v < 2**31 for v in rank):
        raise ValueError("order must be a finite integer rank per box (int32)")
    if order is not None and len(rank) != len(b):
        raise ValueError(f"order: {len(rank)} ranks for {len(b)} boxes")
    return _core.context.containment(b, rank)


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

    def classes(self) -> list[str]:
        """The classes with an r distribution or a containment histogram (the core model's class order)."""
        return list(dict.fromkeys([*self.r_prob, *self.cont_prob]))

    def to_dict(self) -> dict:
        """The model as the ``geometry`` document of a version 2 model file (docs/context_files.md)."""
        return {"horizon": [float(v) for v in self.horizon], "r_bins": [_R_LO, _R_HI, _R_BINS],
                "r_prob": {c: v.tolist() for c, v in self.r_prob.items()}, "r_any": self.r_any.tolist(),
                "ground": list(self.ground), "cont_prob": {c: v.tolist() for c, v in self.cont_prob.items()}}

    @classmethod
    def from_dict(cls, d: dict) -> "GeometryModel":
        """Inverse of :meth:`to_dict`; ValueError for other r bins, a bad horizon or probabilities <= 0."""
        if list(d.get("r_bins", [])) != [_R_LO, _R_HI, _R_BINS]:
            raise ValueError(f"geometry: r_bins must be {[_R_LO, _R_HI, _R_BINS]}, got {d.get('r_bins')!r}")
        def vec(v, n: int, name: str) -> np.ndarray:
            a = np.asarray(v, np.float64)
            if a.shape != (n,):
                raise ValueError(f"geometry: {name} must hold {n} probabilities, got shape {a.shape}")
            return a

        hz = tuple(float(v) for v in d["horizon"])
        rp = {str(c): vec(v, _R_BINS + 1, f"r_prob[{c!r}]") for c, v in d["r_prob"].items()}
        cp = {str(c): vec(v, _CONT_BINS, f"cont_prob[{c!r}]") for c, v in d["cont_prob"].items()}
        ra = vec(d["r_any"], _R_BINS + 1, "r_any")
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


def _core_model(g: "GeometryModel"):
    """The model as the C++ core's GeometryModel over :meth:`GeometryModel.classes`, made on first use and kept
    on the instance (``_core``; a model is not changed after learning or loading)."""
    if getattr(g, "_core", None) is None:
        cls = g.classes()
        g._core = _core.context.GeometryModel(
            float(g.horizon[0]), float(g.horizon[1]),
            [np.ascontiguousarray(g.r_prob[c], np.float64) if c in g.r_prob else None for c in cls],
            np.ascontiguousarray(g.r_any, np.float64), [c in g.ground and c in g.r_prob for c in cls],
            [np.ascontiguousarray(g.cont_prob[c], np.float64) if c in g.cont_prob else None for c in cls])
    return g._core


def geometry_factors(g: GeometryModel, boxes: np.ndarray, cats: list[str], scores: np.ndarray, H: float,
                     outlier: float, grid: int = 81) -> tuple[np.ndarray, np.ndarray, float]:
    """Per detection (boxes (n, 4), categories, scores, image height): the geometry factor, the containment
    factor (1 for classes the model lacks) and the posterior mean horizon row (normalised). Runs in the C++
    core (``holoscene/context/geometry.hpp``, GIL released); :mod:`.geometry_reference` is its numpy peer."""
    index = {c: k for k, c in enumerate(g.classes())}
    if isinstance(grid, bool) or not isinstance(grid, (int, np.integer)) or not 2 <= grid <= 10_000:
        raise ValueError(f"grid must be an int in [2, 10000], got {grid!r}")
    b = _boxes(boxes)
    s = np.ascontiguousarray(np.asarray(scores, np.float64).reshape(-1))
    fg, fc, horizon = _core.context.geometry_factors(_core_model(g), b, [index.get(c, -1) for c in cats], s,
                                                     float(H), float(outlier), int(grid))
    return fg, fc, float(horizon)
