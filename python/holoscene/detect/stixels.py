r"""Stixels and obstacle hypotheses from a disparity map and its v-disparity ground line.

A **stixel** is one upright, fronto-parallel slab of an obstacle standing on the road, one per column band of
``stixel_width`` px (band ``k`` covers columns ``[k w, min((k+1) w, W))``); a band holds at most one stixel, the
*nearest* obstacle that stands on the road, so the stixels' base rows are the free-space boundary.

Notation: ``d_road(v) = a v + c`` the ground line (:class:`~holoscene.stereo.ground.GroundEstimate`), ``f``
focal (px), ``b`` baseline (m), ``c_y`` principal row, ``d_offs`` the ground's principal-point offset,
``theta = atan((c_y - v_horizon) / f)`` the camera pitch, ``v_road(d) = (d - c) / a`` the road row of
disparity ``d``. Per band:

1. **Obstacle pixels**: valid pixels closer than the road of their row,
   ``d > d_road(v) + max(tau_g, rho_g d_road(v))`` (``ground_tolerance``, ``ground_tolerance_rel``).
2. **Obstacle disparities** from the band's u-disparity histogram of obstacle pixels (integer bins, summed
   over 3 neighbouring bins): bin ``d`` is a candidate when its count reaches
   ``max(min_pixels, count_fraction * n_cols * min_height * (d + d_offs) / (b cos(theta)))``, i.e. a fraction
   of the pixels an obstacle of ``min_height`` metres fills at that disparity. Candidates are tried nearest
   (largest ``d``) first; the candidate's disparity ``d_o`` is the mean of its obstacle pixels in the 3 bins.
3. **Matching rows**: an obstacle pixel (never a road pixel: the road at the obstacle's foot has the same
   disparity) matches when ``|d - d_o| <= max(tau_m, rho_m d_o)`` (``match_tolerance``,
   ``match_tolerance_rel``); a row matches when at least ``ceil(row_fraction * n_cols)`` of its band's columns
   do.
4. **Runs**: matching rows separated by fewer than ``max_gap`` non-matching rows form one run (scanning
   upward, a run ends at the first ``max_gap`` consecutive non-matching rows).
5. **Standing on the road**: a run stands on the road when its lowest row lies between ``max_clearance``
   metres above the road contact row ``v_road(d_o)`` and 2 rows below it (the underbody of a car leaves a
   gap; an overhanging tree crown does not stand on the road). The tallest such run is the stixel:
   ``top_row`` its highest row, ``v_low`` its lowest; without one the candidate is rejected.
6. **Result**: ``disparity`` = median of the matching pixels in rows ``[top_row, v_low]``;
   ``depth = f b / (disparity + d_offs)``; ``base_row = clip(round(v_road(disparity)), top_row, H - 1)``
   (the free-space boundary: the lowest image row of the obstacle, where it meets the road);
   metric ``height = b cos(theta) (v_road(disparity) - top_row + 1/2) / (disparity + d_offs)`` (the metric
   height of the rows between the road contact and the top edge of the top pixel). A candidate lower than
   ``min_height`` is rejected and the next nearest one is tried (up to ``max_candidates``). ``col0``/``col1``
   are the band's columns holding at least a quarter of the busiest column's matching pixels.

:func:`obstacles` joins adjacent stixels whose depths differ by at most
``max(merge_gap, merge_gap_rel * min(z1, z2))`` into :class:`Obstacle` blobs (image box, depth, lateral position,
metric width = lateral extent, height, depth extent); :meth:`ObstacleList.hypotheses` turns blobs (or windows of
consecutive stixels inside wider blobs) of a class's size into candidate boxes on the ground plane for a
classifier, :meth:`ObstacleList.to_detections` into :class:`~holoscene.detect.detection.Detection`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from .._validation import disparity_map, number
from ..config import Config, option
from ..stereo.ground import GroundEstimate
from .detection import Detection
from .evaluate import iou_matrix

__all__ = ["StixelConfig", "Stixels", "stixels", "ObstacleConfig", "Obstacle", "ObstacleList", "obstacles",
           "HYPOTHESIS_SIZES", "NOMINAL_WIDTH", "MIN_ASPECT"]

#: Metric size ranges ``((min_height, max_height), (min_width, max_width))`` (m) of the hypothesis kinds.
HYPOTHESIS_SIZES: dict[str, tuple[tuple[float, float], tuple[float, float]]] = {
    "pedestrian": ((1.0, 2.1), (0.3, 1.2)),
    "vehicle": ((1.2, 3.5), (1.4, 3.0)),
}
#: Window width (m) of the hypotheses cut out of blobs wider than the kind's range.
NOMINAL_WIDTH: dict[str, float] = {"pedestrian": 0.6, "vehicle": 1.8}
#: Smallest width / height of a hypothesis box (narrower boxes are widened around their centre).
MIN_ASPECT: dict[str, float] = {"pedestrian": 0.3, "vehicle": 0.0}


@dataclass
class StixelConfig(Config):
    """Parameters of :func:`stixels` (the definition is in the module docstring)."""

    stixel_width: int = option(5, ge=1, doc="width (px) of a column band; one stixel per band")
    ground_tolerance: float = option(1.0, ge=0, doc="px above the road line for an obstacle pixel")
    ground_tolerance_rel: float = option(0.05, ge=0, doc="... or this fraction of the road disparity, if larger")
    min_height: float = option(0.5, gt=0, doc="smallest obstacle height (m); lower ones (curbs) are not stixels")
    count_fraction: float = option(0.5, gt=0, le=1,
                                   doc="u-disparity support needed, as a fraction of a min_height obstacle's pixels")
    min_pixels: int = option(8, ge=1, doc="smallest u-disparity support (pixels over 3 bins) of a candidate")
    match_tolerance: float = option(1.0, gt=0, doc="px: a pixel matches the obstacle's disparity within this ...")
    match_tolerance_rel: float = option(0.08, ge=0, doc="... or this fraction of the obstacle's disparity")
    row_fraction: float = option(0.2, gt=0, le=1, doc="fraction of a band's columns that must match in a row")
    max_gap: int = option(3, ge=1, doc="rows of mismatch that end the upward scan")
    max_clearance: float = option(0.8, ge=0, doc="m: largest gap between the road and an obstacle's lowest pixel")
    max_candidates: int = option(4, ge=1, doc="obstacle disparities tried per band, nearest first")
    max_depth: float | None = option(None, gt=0, doc="ignore obstacles farther than this (m); None: no limit")
    min_road_fraction: float = option(0.02, ge=0, le=1,
                                      doc="the ground must fit at least this fraction of the valid pixels "
                                          "below the horizon, otherwise it belongs to another image")


@dataclass(frozen=True, eq=False)
class Stixels:
    """Per-band stixels of one disparity map (arrays of length ``n_bands``; invalid bands: ``valid`` False,
    rows -1, floats NaN). Columns ``[u0, u1)`` are the band, ``[col0, col1)`` the columns the obstacle fills;
    ``base_row`` is the road contact row (free-space boundary), ``top_row`` the highest matching row,
    ``bottom_row`` the lowest row of the obstacle's silhouette: ``base_row`` when its lowest matching pixel
    reaches the rows where it is hidden in the road's ground tolerance (it touches the road: feet, wheels),
    else that lowest matching row (it hangs above the road: a car body between its wheels)."""

    stixel_width: int
    image_shape: tuple[int, int]
    u0: np.ndarray
    u1: np.ndarray
    valid: np.ndarray
    col0: np.ndarray
    col1: np.ndarray
    base_row: np.ndarray
    bottom_row: np.ndarray
    top_row: np.ndarray
    disparity: np.ndarray
    depth: np.ndarray
    height: np.ndarray
    fill: np.ndarray
    horizon_row: float
    focal: float
    baseline: float
    cx: float
    cy: float
    pitch: float
    doffs: float = 0.0
    ground: GroundEstimate | None = field(default=None, repr=False)

    @property
    def n_bands(self) -> int:
        """Number of column bands."""
        return int(self.valid.size)

    def __len__(self) -> int:
        """Number of stixels (valid bands)."""
        return int(self.valid.sum())

    @property
    def free_space(self) -> np.ndarray:
        """Free-space boundary row per band (int32): the base row of its stixel, or the first row below the
        horizon (clipped to the image) where the band has none."""
        h = self.image_shape[0]
        far = int(np.clip(math.ceil(self.horizon_row), 0, h - 1))
        return np.where(self.valid, self.base_row, far).astype(np.int32)

    def lateral(self) -> np.ndarray:
        """Lateral position x (m, camera frame, right positive) of each stixel's centre column."""
        centre = 0.5 * (self.col0 + self.col1 - 1)
        return ((centre - self.cx) * self.depth / self.focal).astype(np.float32)

    def boxes(self) -> np.ndarray:
        """(N, 4) float64 ``[x0, y0, x1, y1]`` (x1/y1 exclusive) of the valid stixels, left to right."""
        k = np.flatnonzero(self.valid)
        return np.stack([self.col0[k], self.top_row[k], self.col1[k], self.base_row[k] + 1], 1).astype(np.float64)



def _check_args(disparity, ground, focal, baseline, cy, cx, config):
    if config is None:
        config = StixelConfig()
    elif not isinstance(config, StixelConfig):
        raise ValueError(f"config must be a StixelConfig or None, got {type(config).__name__}")
    else:
        config.validate()
    arr = np.asarray(disparity)
    if arr.dtype.kind != "f":
        raise ValueError(f"disparity must have a floating dtype (float32, NaN = invalid), got {arr.dtype}")
    disp = disparity_map(arr)
    if not isinstance(ground, GroundEstimate):
        raise ValueError(f"ground must be a GroundEstimate (from estimate_ground), got {type(ground).__name__}")
    focal = number(focal, "focal")
    baseline = number(baseline, "baseline")
    if focal <= 0:
        raise ValueError(f"focal must be > 0, got {focal}")
    if baseline <= 0:
        raise ValueError(f"baseline must be > 0, got {baseline}")
    h, w = disp.shape
    cy = (h - 1) / 2.0 if cy is None else number(cy, "cy")
    cx = (w - 1) / 2.0 if cx is None else number(cx, "cx")
    return disp, focal, baseline, cy, cx, config


def _check_ground_fits(disp: np.ndarray, ground: GroundEstimate, cfg: StixelConfig) -> None:
    """The ground line must belong to this disparity map (same image, same resolution)."""
    h = disp.shape[0]
    if not ground.horizon_row < h - 1:
        raise ValueError(f"ground: its horizon row {ground.horizon_row:.1f} is not above the last row {h - 1} of "
                         f"disparity {disp.shape}: the ground estimate does not belong to this disparity map")
    v0 = max(int(math.ceil(ground.horizon_row)), 0)
    sub = disp[v0:]
    road = ground.expected_disparity(np.arange(v0, h))[:, None]
    ok = np.isfinite(sub)
    n = int(ok.sum())
    if n == 0:
        return
    tol = np.maximum(cfg.ground_tolerance, cfg.ground_tolerance_rel * road) + 1.0
    with np.errstate(invalid="ignore"):
        frac = float((np.abs(sub - road) <= tol).sum()) / n
    if frac < cfg.min_road_fraction:
        raise ValueError(
            f"ground does not fit disparity: only {100 * frac:.1f} % of the valid pixels below its horizon lie on "
            f"its road line (need {100 * cfg.min_road_fraction:.1f} %); was it estimated on another image or "
            "resolution?")


def stixels(disparity: np.ndarray, ground: GroundEstimate, focal: float, baseline: float, cy: float | None = None,
            config: StixelConfig | None = None, *, cx: float | None = None) -> Stixels:
    """Stixels of ``disparity`` (float (H, W), NaN = invalid) standing on ``ground`` (from
    :func:`~holoscene.stereo.estimate_ground` on the same map); ``focal`` (px), ``baseline`` (m), principal
    point ``cx``, ``cy`` (default: the image centre). Definition in the module docstring."""
    disp, focal, baseline, cy, cx, cfg = _check_args(disparity, ground, focal, baseline, cy, cx, config)
    _check_ground_fits(disp, ground, cfg)
    h, w = disp.shape
    sw = cfg.stixel_width
    nb = -(-w // sw)
    a, c, doffs = float(ground.slope), float(ground.intercept), float(ground.doffs)
    pitch = math.atan((cy - ground.horizon_row) / focal)
    bcos = baseline * math.cos(pitch)  # metres per (row x px of disparity): height = bcos * rows / (d + doffs)

    u0 = np.arange(nb, dtype=np.int32) * sw
    u1 = np.minimum(u0 + sw, w).astype(np.int32)
    ncols = (u1 - u0).astype(np.float64)

    # 1-2. Obstacle pixels and their per-band u-disparity histogram.
    rows = np.arange(h, dtype=np.float64)
    road = (a * rows + c).astype(np.float32)[:, None]
    tol_g = np.maximum(np.float32(cfg.ground_tolerance), np.float32(cfg.ground_tolerance_rel) * road)
    with np.errstate(invalid="ignore"):
        obst = disp > road + tol_g  # NaN compares False
    empty = _empty(nb, sw, (h, w), u0, u1, ground, focal, baseline, cx, cy, pitch, doffs)
    flat = obst.ravel()
    dv = disp.ravel()[flat]
    if dv.size == 0:
        return empty
    bins = (dv + np.float32(0.5)).astype(np.int64)  # obstacle disparities are > 0 below the horizon
    bins[dv < 0] = 0
    n_bins = int(bins.max()) + 3
    band_of_col = (np.arange(w) // sw).astype(np.int64)
    idx = np.broadcast_to(band_of_col * n_bins, (h, w)).ravel()[flat] + bins
    cnt = np.bincount(idx, minlength=nb * n_bins).reshape(nb, n_bins).astype(np.float64)
    sm = np.bincount(idx, weights=dv, minlength=nb * n_bins).reshape(nb, n_bins)
    cnt3 = cnt.copy()
    cnt3[:, 1:] += cnt[:, :-1]
    cnt3[:, :-1] += cnt[:, 1:]
    sm3 = sm.copy()
    sm3[:, 1:] += sm[:, :-1]
    sm3[:, :-1] += sm[:, 1:]
    bin_d = np.arange(n_bins, dtype=np.float64)
    need = np.maximum(cfg.min_pixels,
                      cfg.count_fraction * ncols[:, None] * cfg.min_height * np.maximum(bin_d + doffs, 0) / bcos)
    allowed = (cnt > 0) & (cnt3 >= need)
    if cfg.max_depth is not None:
        allowed &= (bin_d + doffs >= focal * baseline / cfg.max_depth - 0.5)[None, :]
    if not allowed.any():
        return empty

    # (sw, H, nb): column j of every band, obstacle pixels only (the road at an obstacle's foot has the same
    # disparity as the obstacle, so it must not match), the last band padded with NaN.
    d3 = np.full((h, nb * sw), np.nan, np.float32)
    np.copyto(d3[:, :w], disp, where=obst)
    d3 = np.ascontiguousarray(d3.reshape(h, nb, sw).transpose(2, 0, 1))

    def matches(bands: np.ndarray, dk: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(sw, H, k) pixels within the match tolerance of dk, and their disparities."""
        sub = d3 if bands.size == nb else d3[:, :, bands]
        tol = np.maximum(cfg.match_tolerance, cfg.match_tolerance_rel * dk).astype(np.float32)
        with np.errstate(invalid="ignore"):
            return np.abs(sub - dk.astype(np.float32)) <= tol, sub

    need_rows = np.maximum(1, np.ceil(cfg.row_fraction * ncols - 1e-9)).astype(np.int64)
    g = cfg.max_gap
    d_o = np.full(nb, np.nan)
    top = np.full(nb, -1, np.int64)
    low = np.full(nb, -1, np.int64)
    done = np.zeros(nb, bool)
    rows_i = np.arange(h)[:, None]
    for _ in range(cfg.max_candidates):
        todo = np.flatnonzero(~done & allowed.any(axis=1))
        if todo.size == 0:
            break
        kbin = n_bins - 1 - np.argmax(allowed[todo, ::-1], axis=1)
        dk = sm3[todo, kbin] / cnt3[todo, kbin]
        # 3. matching rows
        match, _ = matches(todo, dk)
        M = match.sum(axis=0, dtype=np.int16) >= need_rows[todo]
        # 4-5. runs of matching rows (gaps of fewer than g rows closed); the tallest run whose lowest row lies
        # within the clearance window above the contact row stands on the road.
        vc = (dk - c) / a
        clr = cfg.max_clearance * (dk + doffs) / bcos
        q, r = np.nonzero(M.T)  # by band, then row
        ok = np.zeros(todo.size, bool)
        vlow = np.zeros(todo.size, np.int64)
        vtop = np.zeros(todo.size, np.int64)
        if q.size:
            new = np.ones(q.size, bool)
            new[1:] = (q[1:] != q[:-1]) | (r[1:] - r[:-1] > g)
            starts = np.flatnonzero(new)
            ends = np.append(starts[1:] - 1, q.size - 1)
            rq, rtop, rbot = q[starts], r[starts], r[ends]
            elig = (rbot >= vc[rq] - clr[rq] - 0.5) & (rbot <= vc[rq] + 2.5)
            qe, first = np.unique(rq[elig], return_index=True)  # runs are ordered by top row: first = tallest
            ok[qe] = True
            vtop[qe] = rtop[elig][first]
            vlow[qe] = rbot[elig][first]
        height = bcos * (vc - vtop + 0.5) / (dk + doffs)
        ok &= height >= cfg.min_height
        acc = todo[ok]
        d_o[acc], top[acc], low[acc] = dk[ok], vtop[ok], vlow[ok]
        done[acc] = True
        # rejected candidates: drop their bins (and the neighbours they were summed with)
        rej = todo[~ok]
        kb = kbin[~ok]
        for off in (-1, 0, 1):
            allowed[rej, np.clip(kb + off, 0, n_bins - 1)] = False

    k = np.flatnonzero(done)
    if k.size == 0:
        return empty
    # 6. median disparity of the matching pixels of rows [top, low], the columns they fill
    member, sub = matches(k, d_o[k])
    member &= (rows_i >= top[k]) & (rows_i <= low[k])
    vals = np.where(member, sub, np.float32(np.inf)).transpose(2, 0, 1).reshape(k.size, -1)
    vals.sort(axis=1)
    colcnt = member.sum(axis=1, dtype=np.int32).T  # (k, sw)
    n = colcnt.sum(axis=1)
    j = np.arange(k.size)
    med = 0.5 * (vals[j, (n - 1) // 2].astype(np.float64) + vals[j, n // 2])
    colok = colcnt >= np.maximum(1, 0.25 * colcnt.max(axis=1, keepdims=True))
    first = np.argmax(colok, axis=1)
    last = sw - 1 - np.argmax(colok[:, ::-1], axis=1)

    valid = np.zeros(nb, bool)
    valid[k] = True
    col0 = np.full(nb, -1, np.int32)
    col1 = np.full(nb, -1, np.int32)
    col0[k] = u0[k] + first
    col1[k] = np.minimum(u0[k] + last + 1, w)
    vc = (med - c) / a
    base = np.full(nb, -1, np.int32)
    base[k] = np.clip(np.floor(vc + 0.5), top[k], h - 1)
    # an obstacle that reaches down to the rows where its disparity is within the ground tolerance of the road
    # (labelled road there) touches the road: its silhouette ends at the base row; otherwise it hangs above it
    hidden = np.maximum(cfg.ground_tolerance, cfg.ground_tolerance_rel * med) / a
    bottom = np.full(nb, -1, np.int32)
    bottom[k] = np.where(low[k] >= vc - hidden - 1.5, np.maximum(base[k], low[k]), low[k])
    topr = np.full(nb, -1, np.int32)
    topr[k] = top[k]
    dis = np.full(nb, np.nan, np.float32)
    dis[k] = med
    dep = np.full(nb, np.nan, np.float32)
    dep[k] = focal * baseline / (med + doffs)
    hei = np.full(nb, np.nan, np.float32)
    hei[k] = bcos * (vc - top[k] + 0.5) / (med + doffs)
    fill = np.full(nb, np.nan, np.float32)
    fill[k] = n / (ncols[k] * (low[k] - top[k] + 1))
    return Stixels(stixel_width=sw, image_shape=(h, w), u0=u0, u1=u1, valid=valid, col0=col0, col1=col1,
                   base_row=base, bottom_row=bottom, top_row=topr, disparity=dis, depth=dep, height=hei, fill=fill,
                   horizon_row=float(ground.horizon_row), focal=focal, baseline=baseline, cx=cx, cy=cy,
                   pitch=pitch, doffs=doffs, ground=ground)


def _empty(nb, sw, shape, u0, u1, ground, focal, baseline, cx, cy, pitch, doffs) -> Stixels:
    neg = np.full(nb, -1, np.int32)
    nan = np.full(nb, np.nan, np.float32)
    return Stixels(stixel_width=sw, image_shape=shape, u0=u0, u1=u1, valid=np.zeros(nb, bool), col0=neg.copy(),
                   col1=neg.copy(), base_row=neg.copy(), bottom_row=neg.copy(), top_row=neg.copy(), disparity=nan.copy(), depth=nan.copy(),
                   height=nan.copy(), fill=nan.copy(), horizon_row=float(ground.horizon_row), focal=focal,
                   baseline=baseline, cx=cx, cy=cy, pitch=pitch, doffs=doffs, ground=ground)


# ------------------------------------------------------------------------------------------ obstacles
@dataclass
class ObstacleConfig(Config):
    """Parameters of :func:`obstacles`: adjacent stixels join when their depths differ by at most
    ``max(merge_gap, merge_gap_rel * min(z1, z2))``."""

    merge_gap: float = option(1.0, ge=0, doc="m")
    merge_gap_rel: float = option(0.1, ge=0, doc="fraction of the nearer depth")
    min_stixels: int = option(1, ge=1, doc="blobs of fewer stixels are dropped")
    # A thin person is one or two stixels (under the width range) or merges into a taller blob (beside a car, a
    # wall, a tree) whose windows fail the height range; the stixels on the person still have its height.
    # Off by default: on 6 street sequences it raised the hypothesis mode's recall on 3 but its AP on only 1
    # (lower on 3), for 25-70 % more HOG time (BENCHMARKS.md, detection section).
    # The stereo pedestrian mode (detect.pedestrians.pedestrian_obstacle_config) turns it on: with merged
    # detect_around searches and the geometry weights it adds AP there.
    seed_pedestrians: bool = option(False, doc="pedestrian hypotheses also from every blob stixel of pedestrian "
                                               "height (a window of the nominal width centred on it)")
    seed_max_iou: float = option(0.2, ge=0, le=1, doc="a stixel-seeded window overlapping an earlier hypothesis "
                                                      "by more than this IoU is dropped (bounds the cost)")


@dataclass(frozen=True)
class Obstacle:
    """A blob of adjacent stixels. ``box`` = ``(x0, y0, x1, y1)`` px (x1/y1 exclusive: the stixels' columns,
    from the highest top row to the lowest bottom row, i.e. the silhouette of the matching pixels); ``depth`` = median stixel depth z (m); ``lateral`` = x of the blob's centre (m, right positive);
    ``width`` = lateral extent (m, from the left edge at the leftmost stixel's depth to the right edge at the
    rightmost one's); ``length`` = depth extent (max - min stixel depth, m); ``height`` = tallest stixel (m);
    ``score`` = fraction of the stixels' band area filled by matching pixels; ``bands`` = stixel band indices."""

    box: tuple[float, float, float, float]
    depth: float
    lateral: float
    width: float
    length: float
    height: float
    disparity: float
    score: float
    bands: tuple[int, ...]

    @property
    def distance(self) -> float:
        """Range on the ground plane, sqrt(lateral^2 + depth^2) (m)."""
        return math.hypot(self.lateral, self.depth)

    def to_detection(self, category: str = "obstacle", source: str = "stixels") -> Detection:
        """The obstacle as a :class:`Detection` (score clipped to [0, 1], its depth kept)."""
        return Detection(category=category, score=float(np.clip(self.score, 0.0, 1.0)), box=self.box,
                         source=source, depth=self.depth)


def _median(a: np.ndarray) -> float:
    """float(np.median(a)) for a 1-D array, without np.median's per-call overhead (~20 us; a frame has dozens of
    blobs): the middle element, or the mean of the middle two in a's dtype, as numpy computes it."""
    if a.size == 0 or np.isnan(a).any():
        return float(np.median(a))
    s = np.sort(a)
    m = a.size // 2
    return float(s[m]) if a.size % 2 else float((s[m - 1] + s[m]) / a.dtype.type(2))


def _blob(st: Stixels, b: np.ndarray, score: float | None = None) -> Obstacle:
    x0, x1 = int(st.col0[b].min()), int(st.col1[b].max())
    y0, y1 = int(st.top_row[b].min()), int(st.bottom_row[b].max()) + 1
    z = st.depth[b].astype(np.float64)
    zl, zr = float(z[np.argmin(st.col0[b])]), float(z[np.argmax(st.col1[b])])
    xl = (x0 - 0.5 - st.cx) * zl / st.focal
    xr = max((x1 - 0.5 - st.cx) * zr / st.focal, xl)  # a receding surface (a facade) has no lateral extent
    width_cols = (st.col1[b] - st.col0[b]).astype(np.float64)
    rows = (st.bottom_row[b] - st.top_row[b] + 1).astype(np.float64)
    fill = float(np.sum(st.fill[b] * width_cols * rows) / np.sum(width_cols * rows)) if score is None else score
    return Obstacle(box=(float(x0), float(y0), float(x1), float(y1)), depth=_median(z),
                    lateral=0.5 * (xl + xr), width=xr - xl, length=float(z.max() - z.min()),
                    height=float(st.height[b].max()), disparity=_median(st.disparity[b]),
                    score=min(fill, 1.0), bands=tuple(int(i) for i in b))


class ObstacleList(list):
    """The :class:`Obstacle` blobs of one frame (a ``list``), with the stixels and the config they came from."""

    def __init__(self, items=(), stixels: Stixels | None = None, config: ObstacleConfig | None = None) -> None:
        super().__init__(items)
        self.stixels = stixels
        self.config = config if config is not None else ObstacleConfig()

    def to_detections(self, category: str = "obstacle", source: str = "stixels") -> list[Detection]:
        """Every blob as a :class:`Detection` (``score`` = its fill fraction, ``depth`` = its depth)."""
        return [o.to_detection(category, source) for o in self]

    def hypotheses(self, kind: Literal["pedestrian", "vehicle"], *, aspect: float | None = None) -> np.ndarray:
        """Candidate boxes (N, 4) float64 ``[x0, y0, x1, y1]`` (x1/y1 exclusive) where an upright obstacle of
        ``kind``'s size (:data:`HYPOTHESIS_SIZES`) stands on the ground, for a classifier to score:

        * each blob whose height is in the range and whose width is in the range (the lower bound less one
          band's metric width, as the bands quantise the width);
        * in blobs wider than the nominal width plus a band (e.g. two pedestrians side by side, or a van),
          from each stixel the window of consecutive stixels that first reaches the kind's nominal width (:data:`NOMINAL_WIDTH`), if it stays in the width range and its tallest
          stixel is in the height range;
        * pedestrians, with the config's ``seed_pedestrians``: a window of the nominal width centred on each
          blob stixel whose own height is in the range (its top row to its bottom row, clipped to the blob's
          columns), unless it overlaps an earlier box by more than ``seed_max_iou``.

        A box spans the window's columns and rows (top row to silhouette bottom, on the road); its image height
        is the metric height at that depth, ``height (d + d_offs) / (b cos(theta))``. Boxes narrower than
        :data:`MIN_ASPECT` times their height are widened around their centre to that aspect; ``aspect``
        (width / height, e.g. 0.5 for a 64 x 128 HOG window) instead re-cuts every box to exactly that aspect.
        Boxes are clipped to the image; duplicates are removed."""
        if kind not in HYPOTHESIS_SIZES:
            raise ValueError(f"kind must be one of {', '.join(map(repr, HYPOTHESIS_SIZES))}, got {kind!r}")
        if aspect is not None:
            aspect = number(aspect, "aspect")
            if aspect <= 0:
                raise ValueError(f"aspect must be > 0, got {aspect}")
        (hmin, hmax), (wmin, wmax) = HYPOTHESIS_SIZES[kind]
        nominal = NOMINAL_WIDTH[kind]
        st = self.stixels
        boxes: list[np.ndarray] = []
        for o in self:
            slack = (st.stixel_width * o.depth / st.focal) if st is not None else 0.0
            if hmin <= o.height <= hmax and wmin - slack <= o.width <= wmax:
                boxes.append(np.asarray(o.box, np.float64)[None])
            if o.width > nominal + slack and st is not None and len(o.bands) > 1:
                boxes.append(_windows(st, np.asarray(o.bands), (hmin, hmax), (wmin, wmax), nominal))
        out = np.concatenate(boxes) if boxes else np.zeros((0, 4), np.float64)
        cfg = self.config
        if kind == "pedestrian" and cfg.seed_pedestrians and st is not None:
            out = _add_seeded(out, _seeded(st, self, (hmin, hmax), nominal), cfg.seed_max_iou)
        if out.size == 0:
            return np.zeros((0, 4), np.float64)
        out = np.unique(out, axis=0)
        cxs = 0.5 * (out[:, 0] + out[:, 2])
        hgt = out[:, 3] - out[:, 1]
        half = 0.5 * (aspect * hgt if aspect is not None else np.maximum(out[:, 2] - out[:, 0], MIN_ASPECT[kind] * hgt))
        out[:, 0], out[:, 2] = cxs - half, cxs + half
        if st is not None:
            hh, ww = st.image_shape
            out[:, [0, 2]] = np.clip(out[:, [0, 2]], 0, ww)
            out[:, [1, 3]] = np.clip(out[:, [1, 3]], 0, hh)
        return out


def _windows(st: Stixels, b: np.ndarray, hr: tuple[float, float], wr: tuple[float, float], nominal: float
             ) -> np.ndarray:
    """Boxes of the windows b[i..j] (j the first index whose lateral extent reaches ``nominal``) that fit."""
    z = st.depth[b].astype(np.float64)
    xl = (st.col0[b] - 0.5 - st.cx) * z / st.focal
    xr = (st.col1[b] - 0.5 - st.cx) * z / st.focal
    n = b.size
    width = xr[None, :] - xl[:, None]  # (i, j): window b[i..j]
    upper = np.triu(np.ones((n, n), bool))
    reach = upper & (width >= nominal)
    has = reach.any(axis=1)
    i = np.flatnonzero(has)
    j = np.argmax(reach[i], axis=1)
    if i.size == 0:
        return np.zeros((0, 4), np.float64)
    hgt = st.height[b].astype(np.float64)
    top, bot = st.top_row[b], st.bottom_row[b]
    out = []
    for ii, jj in zip(i, j):  # short loop: one window per stixel of a wide blob
        wdt = width[ii, jj]
        hm = hgt[ii:jj + 1].max()
        if wr[0] <= wdt <= wr[1] and hr[0] <= hm <= hr[1]:
            out.append((st.col0[b[ii]], top[ii:jj + 1].min(), st.col1[b[jj]], bot[ii:jj + 1].max() + 1))
    return np.asarray(out, np.float64).reshape(-1, 4)


def _seeded(st: Stixels, blobs, hr: tuple[float, float], nominal: float) -> np.ndarray:
    """Nominal-width windows centred on every blob stixel whose height is in ``hr``, clipped to the blob's
    columns, tallest stixel first."""
    rows = []
    for o in blobs:
        b = np.asarray(o.bands, dtype=np.int64)
        h = st.height[b].astype(np.float64)
        k = b[(h >= hr[0]) & (h <= hr[1])]
        if k.size == 0:
            continue
        half = 0.5 * nominal * st.focal / st.depth[k].astype(np.float64)  # px
        cen = 0.5 * (st.col0[k] + st.col1[k])
        lo, hi = float(st.col0[b].min()), float(st.col1[b].max())
        rows.append(np.column_stack([np.maximum(cen - half, lo), st.top_row[k], np.minimum(cen + half, hi),
                                     st.bottom_row[k] + 1.0, st.height[k]]))
    if not rows:
        return np.zeros((0, 4), np.float64)
    out = np.concatenate(rows).astype(np.float64)
    return out[np.argsort(-out[:, 4], kind="stable"), :4]


def _add_seeded(boxes: np.ndarray, seeds: np.ndarray, max_iou: float) -> np.ndarray:
    """``boxes`` plus each seed not overlapping a kept box by more than ``max_iou`` (greedy)."""
    kept = [b for b in boxes]
    for s_ in seeds:
        if not kept or iou_matrix(s_[None], np.asarray(kept)).max() <= max_iou:
            kept.append(s_)
    return np.asarray(kept, np.float64).reshape(-1, 4)


def obstacles(stixels: Stixels, config: ObstacleConfig | None = None) -> ObstacleList:
    """Adjacent stixels of similar depth grouped into :class:`Obstacle` blobs, left to right."""
    if not isinstance(stixels, Stixels):
        raise ValueError(f"stixels must be a Stixels (from stixels()), got {type(stixels).__name__}")
    if config is None:
        config = ObstacleConfig()
    elif not isinstance(config, ObstacleConfig):
        raise ValueError(f"config must be an ObstacleConfig or None, got {type(config).__name__}")
    else:
        config.validate()
    st = stixels
    idx = np.flatnonzero(st.valid)
    out = ObstacleList(stixels=st, config=config)
    if idx.size == 0:
        return out
    z = st.depth[idx].astype(np.float64)
    adjacent = np.diff(idx) == 1
    close = np.abs(np.diff(z)) <= np.maximum(config.merge_gap, config.merge_gap_rel * np.minimum(z[:-1], z[1:]))
    cuts = np.flatnonzero(~(adjacent & close)) + 1
    for group in np.split(idx, cuts):
        if group.size >= config.min_stixels:
            out.append(_blob(st, group))
    return out
