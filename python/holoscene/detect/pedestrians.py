r"""Stereo pedestrian detection: HOG searched around the stixel hypotheses, each detection re-scored by its
consistency with the stereo geometry that the monocular full-image mode does not have.

Per HOG box ``[x0, y0, x1, y1]`` (tight person box, px):

1. **Its disparity** ``d``: the median of the *obstacle* pixels (valid, closer than the road of their row by
   the stixels' ground tolerance) in the box's central columns (``core_width`` of its width) and rows from
   ``core_top`` to ``core_bottom`` of its height below its top: torso and thighs (above them a box too tall
   holds the background; at the feet the road has the person's disparity and is no obstacle pixel). Fewer
   than ``min_support`` of those pixels: the geometry is unknown and the score is multiplied by
   ``unknown_factor``.
2. **Metric height** ``h = b cos(theta) (y1 - y0) / (d + d_offs)``; outside ``[min_height, max_height]`` by the
   log-ratio ``e`` the score is multiplied by ``exp(-e^2 / (2 sigma_h^2))`` (``height_sigma``).
3. **Foot on the ground plane**: the road row of ``d`` is ``v_road(d) = (d - c) / a``; the foot's offset
   ``o = b cos(theta) (y1 - v_road(d)) / (d + d_offs)`` metres (positive: below the road contact, negative: the
   box floats above it); beyond ``foot_tolerance`` the score is multiplied by
   ``exp(-(|o| - tol)^2 / (2 sigma_f^2))`` (``foot_sigma``).

HOG searches around each stixel hypothesis and around its ground-plane person box
(:func:`ground_person_boxes`: the box a person of ``ground_height`` standing on the road would have at the
hypothesis' disparity; a blob cut by a merged neighbour, or a stixel covering part of a person, gives a
hypothesis of the wrong rows and scale). HOG runs at ``low_threshold``; a box scoring below the hit threshold
is kept only if its disparity is known and its geometry factor is at least ``low_min_factor``.

A person standing on the road at the box's depth keeps its HOG score; a window on a facade, a tree trunk
or a car (impossible height at its depth, or not standing on the road there) falls down the ranking, and below
``min_factor`` it is dropped. Notation as in :mod:`holoscene.detect.stixels`.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from .._validation import number
from ..config import Config, ConfigError, option
from .detection import Detection
from .hog import HOGPedestrianDetector
from .stixels import HYPOTHESIS_SIZES, MIN_ASPECT, ObstacleConfig, ObstacleList, StixelConfig, Stixels

__all__ = ["PedestrianGeometryConfig", "StereoPedestrianConfig", "geometry_factors", "rescore_by_geometry",
           "detect_pedestrians_stereo", "ground_person_boxes", "pedestrian_stixel_config", "pedestrian_obstacle_config"]


def pedestrian_stixel_config() -> StixelConfig:
    """The stixel settings of the stereo pedestrian mode: up to 8 candidate disparities per band instead of 4
    (spurious near disparities used up the 4 tries in front of groups of people, who then had no stixel)."""
    return StixelConfig(max_candidates=8)


def pedestrian_obstacle_config() -> ObstacleConfig:
    """The obstacle settings of the stereo pedestrian mode: stixel-seeded windows on (thin people, people
    merged into taller blobs); with merged searches and the geometry they cost little and add recall."""
    return ObstacleConfig(seed_pedestrians=True)


@dataclass
class PedestrianGeometryConfig(Config):
    """How a HOG box's stereo geometry weights its score (module docstring)."""

    enabled: bool = option(True, doc="re-score HOG boxes by their stereo geometry (False: HOG scores as they are)")
    min_height: float = option(HYPOTHESIS_SIZES["pedestrian"][0][0], gt=0, doc="m: shortest plausible person")
    max_height: float = option(HYPOTHESIS_SIZES["pedestrian"][0][1], gt=0, doc="m: tallest plausible person")
    height_sigma: float = option(0.1, gt=0, doc="log-ratio width of the fall-off outside the height range")
    foot_tolerance: float = option(0.25, ge=0, doc="m: foot row offset from the road contact that costs nothing")
    foot_sigma: float = option(0.25, gt=0, doc="m: width of the fall-off beyond foot_tolerance")
    core_width: float = option(0.5, gt=0, le=1, doc="central fraction of the box's columns sampled for its disparity")
    core_top: float = option(0.3, ge=0, lt=1, doc="rows from this fraction of the box height below its top ...")
    core_bottom: float = option(0.8, gt=0, le=1, doc="... to this fraction are sampled")
    min_support: float = option(0.15, ge=0, le=1, doc="fraction of the sampled pixels that must be obstacle pixels")
    unknown_factor: float = option(0.5, ge=0, le=1, doc="score factor of a box without enough disparity")
    min_factor: float = option(0.05, ge=0, le=1, doc="boxes whose factor is below this are dropped")

    def check(self) -> None:
        if self.core_bottom <= self.core_top:
            raise ConfigError("core_bottom", f"must be > core_top ({self.core_top:g}), got {self.core_bottom:g}")
        if self.max_height <= self.min_height:
            raise ConfigError("max_height", f"must be > min_height ({self.min_height:g}), got {self.max_height:g}")


def geometry_factors(boxes: np.ndarray, disparity: np.ndarray, stixels: Stixels,
                     config: PedestrianGeometryConfig | None = None,
                     stixel_config: StixelConfig | None = None) -> dict[str, np.ndarray]:
    """Per box (N, 4): ``factor`` (the score weight), ``disparity`` (NaN: unknown), ``height`` (m) and
    ``foot_offset`` (m) as defined in the module docstring; ``stixels`` (made from ``disparity`` with
    ``stixel_config``, whose ground tolerance defines the obstacle pixels) supply the ground line and the
    calibration."""
    cfg = config or PedestrianGeometryConfig()
    scfg = stixel_config or StixelConfig()
    b = _box_array(boxes)
    g = stixels.ground
    if g is None:
        raise ValueError("stixels: carry no ground estimate (make them with holoscene.detect.stixels)")
    disp = np.asarray(disparity, np.float32)
    if disp.shape != tuple(stixels.image_shape):
        raise ValueError(f"disparity: shape {disp.shape} is not the stixels' image {tuple(stixels.image_shape)}")
    H, W = disp.shape
    a, c, doffs = float(g.slope), float(g.intercept), float(g.doffs)
    bcos = stixels.baseline * math.cos(stixels.pitch)
    n = len(b)
    d_box = np.full(n, np.nan)
    for i, (x0, y0, x1, y1) in enumerate(b):
        cx, hw = 0.5 * (x0 + x1), 0.5 * cfg.core_width * (x1 - x0)
        u0, u1 = int(np.clip(np.floor(cx - hw), 0, W)), int(np.clip(np.ceil(cx + hw), 0, W))
        v0 = int(np.clip(np.floor(y0 + cfg.core_top * (y1 - y0)), 0, H))
        v1 = int(np.clip(np.ceil(y0 + cfg.core_bottom * (y1 - y0)), 0, H))
        if u1 <= u0 or v1 <= v0:
            continue
        sub = disp[v0:v1, u0:u1]
        road = (a * np.arange(v0, v1) + c)[:, None]
        tol = np.maximum(scfg.ground_tolerance, scfg.ground_tolerance_rel * road)
        with np.errstate(invalid="ignore"):
            obst = sub[sub > road + tol]
        if obst.size < max(1, cfg.min_support * sub.size):
            continue
        d_box[i] = float(np.median(obst))
    known = np.isfinite(d_box) & (d_box + doffs > 0)
    with np.errstate(invalid="ignore", divide="ignore"):
        height = np.where(known, bcos * (b[:, 3] - b[:, 1]) / (d_box + doffs), np.nan)
        foot = np.where(known, bcos * (b[:, 3] - (d_box - c) / a) / (d_box + doffs), np.nan)
        e = np.maximum(0.0, np.maximum(np.log(cfg.min_height / height), np.log(height / cfg.max_height)))
        fh = np.exp(-0.5 * (e / cfg.height_sigma) ** 2)
        ef = np.maximum(0.0, np.abs(foot) - cfg.foot_tolerance)
        ff = np.exp(-0.5 * (ef / cfg.foot_sigma) ** 2)
    factor = np.where(known, fh * ff, cfg.unknown_factor)
    return {"factor": factor, "disparity": d_box, "height": height, "foot_offset": foot}


def _box_array(boxes) -> np.ndarray:
    """``boxes`` as finite (N, 4) float64 (one box of 4 numbers too); ValueError naming ``boxes`` otherwise."""
    try:
        b = np.asarray(boxes, np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"boxes must be an (N, 4) array of numbers [x0, y0, x1, y1], got {boxes!r}") from None
    if b.ndim > 2 or b.size % 4 or (b.ndim == 2 and b.shape[1] != 4 and b.size):
        raise ValueError(f"boxes must have shape (N, 4) [x0, y0, x1, y1], got {b.shape}")
    b = b.reshape(-1, 4)
    if not np.isfinite(b).all():
        raise ValueError(f"boxes must be finite, got non-finite values in rows "
                         f"{np.nonzero(~np.isfinite(b).all(axis=1))[0].tolist()}")
    return b


def rescore_by_geometry(detections: list[Detection], disparity: np.ndarray, stixels: Stixels,
                        config: PedestrianGeometryConfig | None = None,
                        stixel_config: StixelConfig | None = None) -> list[Detection]:
    """``detections`` with ``score`` times their geometry factor and ``depth`` from their disparity, those
    under ``min_factor`` dropped, best first."""
    cfg = config or PedestrianGeometryConfig()
    if not cfg.enabled or not detections:
        return list(detections)
    geo = geometry_factors(np.array([d.box for d in detections]), disparity, stixels, cfg, stixel_config)
    return _apply_geometry(detections, geo, stixels, cfg)


def _apply_geometry(detections: list[Detection], geo: dict, stixels: Stixels,
                    cfg: PedestrianGeometryConfig) -> list[Detection]:
    """:func:`rescore_by_geometry` given the :func:`geometry_factors` ``geo`` of ``detections``."""
    out = []
    for d, f, dd in zip(detections, geo["factor"], geo["disparity"]):
        if f < cfg.min_factor:
            continue
        depth = (stixels.focal * stixels.baseline / (dd + stixels.doffs)) if np.isfinite(dd) else d.depth
        out.append(dataclasses.replace(d, score=float(d.score * f), depth=depth))
    out.sort(key=lambda d: -d.score)
    return out


@dataclass
class StereoPedestrianConfig(Config):
    """The hypothesis mode of :func:`detect_pedestrians_stereo`: how HOG searches around each stereo hypothesis
    (:meth:`~holoscene.detect.HOGPedestrianDetector.detect_around`) and how the geometry re-scores its boxes."""

    margin: float = option(0.35, ge=0, le=2, doc="search this many box heights left and right of a hypothesis")
    scale_min: float = option(0.85, gt=0, lt=1, doc="smallest person searched, as a fraction of the box height")
    scale_max: float = option(1.2, gt=1, doc="largest person searched, as a multiple of the box height")
    # finer than the full image's 1.05: a hypothesis region is small, and HOG's score at the person peaks
    # sharply in scale and position (more levels sample the peak more closely)
    scale_step: float = option(1.03, gt=1, doc="ratio between the searched scales")
    merge_scale: float = option(1.25, ge=1, doc="overlapping searches of boxes whose heights differ by at most "
                                                "this ratio run as one region (1: equal heights only)")
    hit_threshold: float | None = option(None, doc="raw HOG score a detection needs (None: the HOG config's)")
    ground_boxes: bool = option(True, doc="also search, per hypothesis, the person box the ground plane implies at "
                                          "its disparity (hypotheses cut by a merged blob or a partial stixel)")
    ground_height: float = option(1.7, gt=0, doc="m: height of the ground-plane person boxes")
    ground_min_iou: float = option(0.5, ge=0, le=1, doc="a ground-plane box is searched only if its IoU with its "
                                                        "hypothesis is below this (else the two searches coincide)")
    low_threshold: float | None = option(-0.5, doc="raw HOG score a geometry-consistent detection needs "
                                                   "(None: hit_threshold for all; below it, only boxes of known "
                                                   "disparity with geometry factor >= low_min_factor are kept)")
    low_min_factor: float = option(0.5, ge=0, le=1, doc="geometry factor a box scored below hit_threshold needs")
    geometry: PedestrianGeometryConfig = field(default_factory=PedestrianGeometryConfig)


def detect_pedestrians_stereo(hog: HOGPedestrianDetector, image: np.ndarray, disparity: np.ndarray,
                              blobs: ObstacleList, config: StereoPedestrianConfig | None = None,
                              stixel_config: StixelConfig | None = None) -> list[Detection]:
    """Pedestrians of ``image`` (the left image of ``disparity``) from the obstacle ``blobs`` of its stixels
    (made with ``stixel_config``): HOG around every pedestrian hypothesis (:meth:`ObstacleList.hypotheses`)
    and its ground-plane person box (``ground_boxes``), boxes below the hit threshold kept only if
    geometry-consistent (``low_threshold``), then :func:`rescore_by_geometry`; best first."""
    cfg = (config or StereoPedestrianConfig()).validate()
    if not isinstance(blobs, ObstacleList) or blobs.stixels is None:
        raise ValueError("blobs: must be the ObstacleList of obstacles(stixels(...))")
    return _detect_around_hypotheses(hog, image, disparity, blobs, blobs.hypotheses("pedestrian"), cfg, stixel_config)


def _detect_around_hypotheses(hog: HOGPedestrianDetector, image: np.ndarray, disparity: np.ndarray,
                              blobs: ObstacleList, boxes: np.ndarray, cfg: StereoPedestrianConfig,
                              stixel_config: StixelConfig | None) -> list[Detection]:
    """:func:`detect_pedestrians_stereo` given the pedestrian hypotheses ``boxes`` of ``blobs`` (already
    computed by a caller that also counts them) and a validated ``cfg``."""
    if not len(boxes):
        return []
    if cfg.ground_boxes:
        boxes = np.concatenate([boxes, ground_person_boxes(boxes, disparity, blobs.stixels, cfg.ground_height,
                                                           cfg.ground_min_iou, stixel_config)])
    thr = hog.config.hit_threshold if cfg.hit_threshold is None else cfg.hit_threshold
    # without the geometry there is nothing to gate the lower threshold with
    low = thr if cfg.low_threshold is None or not cfg.geometry.enabled else min(thr, cfg.low_threshold)
    dets = hog.detect_around(image, boxes, margin=cfg.margin, scale_range=(cfg.scale_min, cfg.scale_max),
                             hit_threshold=low, scale_step=cfg.scale_step, merge_scale=cfg.merge_scale)
    if not cfg.geometry.enabled or not dets:
        return dets
    # one geometry pass: it gates the boxes under the hit threshold and then re-scores those kept
    geo = geometry_factors(np.array([d.box for d in dets]), disparity, blobs.stixels, cfg.geometry, stixel_config)
    if low < thr:
        c = hog.config
        s_thr = 1.0 / (1.0 + math.exp(-(c.calibration_slope * thr + c.calibration_offset)))
        keep = np.array([d.score >= s_thr or (np.isfinite(dd) and f >= cfg.low_min_factor)
                         for d, f, dd in zip(dets, geo["factor"], geo["disparity"])])
        dets = [d for d, k in zip(dets, keep) if k]
        geo = {k: v[keep] for k, v in geo.items()}
    return _apply_geometry(dets, geo, blobs.stixels, cfg.geometry)


def ground_person_boxes(boxes: np.ndarray, disparity: np.ndarray, stixels: Stixels, height: float,
                        min_iou: float, stixel_config: StixelConfig | None = None) -> np.ndarray:
    """Per hypothesis box (N, 4) whose disparity is known (:func:`geometry_factors`), the box of a person of
    ``height`` m standing on the road at that disparity: foot on the road row ``v_road(d)``, image height
    ``height (d + d_offs) / (b cos(theta))``, same centre column and width (at least the pedestrian aspect); only those whose IoU
    with their hypothesis is below ``min_iou`` (M, 4). A blob cut by a merged neighbour or a stixel that
    covers part of the person gives a box of the wrong height and rows, searched at the wrong scales."""
    from .evaluate import iou_matrix

    b = _box_array(boxes)
    if not number(height, "height") > 0:
        raise ValueError(f"height must be > 0 (m), got {height}")
    if not 0 <= number(min_iou, "min_iou") <= 1:
        raise ValueError(f"min_iou must be in [0, 1], got {min_iou}")
    g = stixels.ground
    geo = geometry_factors(b, disparity, stixels, stixel_config=stixel_config)
    d = geo["disparity"]
    ok = np.isfinite(d) & (d + g.doffs > 0)
    if not ok.any():
        return np.zeros((0, 4))
    b, d = b[ok], d[ok]
    foot = (d - g.intercept) / g.slope
    h = height * (d + g.doffs) / (stixels.baseline * math.cos(stixels.pitch))
    cx, half = 0.5 * (b[:, 0] + b[:, 2]), 0.5 * np.maximum(b[:, 2] - b[:, 0], MIN_ASPECT["pedestrian"] * h)
    H, W = stixels.image_shape
    out = np.stack([cx - half, foot - h, cx + half, foot], axis=1)
    out[:, [0, 2]] = np.clip(out[:, [0, 2]], 0, W)
    out[:, [1, 3]] = np.clip(out[:, [1, 3]], 0, H)
    keep = (out[:, 2] - out[:, 0] >= 1) & (out[:, 3] - out[:, 1] >= 1)
    keep &= np.diag(iou_matrix(out, b)) < min_iou
    return out[keep]
