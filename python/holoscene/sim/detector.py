"""Simulated object detector for both simulated worlds (indoor RGB-D and street).

Input: the 2D ground truth of one image (class, modal box, occlusion fraction, truncation fraction). Output:
detections in the DESIGN's per-frame format (category, score, box [x0, y0, x1, y1] pixels) and, kept
separately, an evaluation record saying which detection came from which ground-truth object.

Error model (all rates in :class:`DetectorConfig`, seeded per frame so frames are independent of order):

* misses: ``p_miss = 1 - (1 - miss_base)(1 - miss_occlusion * occ^occlusion_power)(1 - miss_truncation * trunc)
  (1 - miss_small * smallness)``, with ``smallness = clip(1 - sqrt(area) / small_size_px, 0, 1)``; objects
  more occluded than ``max_occlusion`` are never detected;
* box jitter: Gaussian noise of ``jitter`` x box width/height on each edge;
* duplicates: a second, shifted box on the same object with probability ``duplicate_rate``;
* confusions: with probability ``confusion_rate`` the class is replaced by a similar one (``confusions``);
* false positives: their expected number is ``fp_fraction / (1 - fp_fraction)`` x the number of true
  detections of the frame (so about ``fp_fraction`` of all detections are false), plus ``fp_per_image``;
  a share ``fp_context_fraction`` of them is context-inconsistent: placed in an implausible image region for
  its class (a vehicle in the sky, a pedestrian on a roof line, a cup floating mid-room / on the ceiling),
  taken from the ``implausible_mask`` passed to :meth:`SimulatedDetector.detect` or else from the
  per-class vertical bands ``implausible_bands``;
* scores: Beta distributions that overlap (true ``tp_score_beta``, false ``fp_score_beta``), true scores
  lowered with occlusion.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from ..config import Config, ConfigError, option
from ..detect.detection import Detection

__all__ = [
    "GTBox",
    "Detection",
    "DetectorConfig",
    "DetectionResult",
    "SimulatedDetector",
    "DEFAULT_CONFUSIONS",
    "DEFAULT_IMPLAUSIBLE_BANDS",
    "gt_boxes_from_labels",
]

#: Similar classes a detector confuses (symmetric use: each key lists what it may be mistaken for).
DEFAULT_CONFUSIONS: dict[str, list[str]] = {
    "cup": ["bottle", "bowl", "vase"],
    "bottle": ["cup", "vase"],
    "bowl": ["cup", "plate"],
    "plate": ["bowl"],
    "vase": ["bottle", "cup"],
    "chair": ["sofa", "stool"],
    "sofa": ["chair", "bed"],
    "bed": ["sofa"],
    "table": ["desk", "coffee_table"],
    "desk": ["table"],
    "coffee_table": ["table"],
    "cabinet": ["shelf", "nightstand", "refrigerator"],
    "shelf": ["cabinet"],
    "nightstand": ["cabinet"],
    "refrigerator": ["cabinet"],
    "monitor": ["tv", "laptop"],
    "tv": ["monitor"],
    "laptop": ["monitor", "keyboard", "book"],
    "keyboard": ["laptop"],
    "book": ["laptop"],
    "mouse": ["phone"],
    "phone": ["mouse"],
    "plant": ["vase"],
    "lamp": ["plant", "bottle"],
    "car": ["van", "truck"],
    "van": ["car", "truck"],
    "truck": ["van", "bus"],
    "bus": ["truck"],
    "pedestrian": ["cyclist"],
    "cyclist": ["pedestrian"],
}

#: Per class, vertical image bands (fractions of the height, 0 = top) where it is implausible.
DEFAULT_IMPLAUSIBLE_BANDS: dict[str, tuple[float, float]] = {
    "car": (0.0, 0.3), "van": (0.0, 0.3), "truck": (0.0, 0.25), "bus": (0.0, 0.2),
    "pedestrian": (0.0, 0.25), "cyclist": (0.0, 0.25),
    "cup": (0.0, 0.3), "bottle": (0.0, 0.3), "mouse": (0.0, 0.35), "keyboard": (0.0, 0.3),
    "laptop": (0.0, 0.3), "book": (0.0, 0.25), "plate": (0.0, 0.3), "bowl": (0.0, 0.3), "phone": (0.0, 0.35),
    "monitor": (0.0, 0.2), "tv": (0.0, 0.2), "plant": (0.0, 0.2), "lamp": (0.0, 0.15),
    "chair": (0.0, 0.2), "sofa": (0.0, 0.2), "table": (0.0, 0.2), "desk": (0.0, 0.2), "bed": (0.0, 0.2),
}


@dataclass
class GTBox:
    """2D ground truth of one object in one image."""

    gt_id: Any
    category: str
    box: tuple[float, float, float, float]  # modal (visible) box x0, y0, x1, y1 in pixels
    occlusion: float = 0.0                  # fraction of the object hidden by others (0..1)
    truncation: float = 0.0                 # fraction outside the image (0..1)

    def __post_init__(self) -> None:
        b = tuple(float(v) for v in self.box)
        if len(b) != 4 or not all(math.isfinite(v) for v in b) or b[2] <= b[0] or b[3] <= b[1]:
            raise ValueError(f"GT {self.gt_id!r}: box must be finite [x0, y0, x1, y1] with x1 > x0, y1 > y0, "
                             f"got {list(self.box)}")
        self.box = b
        for k in ("occlusion", "truncation"):
            v = float(getattr(self, k))
            if not 0.0 <= v <= 1.0:
                raise ValueError(f"GT {self.gt_id!r}: {k} must be in [0, 1], got {v}")
            setattr(self, k, v)


@dataclass
class DetectorConfig(Config):
    """Error model of :class:`SimulatedDetector` (see the module docstring)."""

    seed: int = 0
    miss_base: float = option(0.05, ge=0, le=1)
    miss_occlusion: float = option(0.9, ge=0, le=1)
    occlusion_power: float = option(1.5, gt=0)
    max_occlusion: float = option(0.9, ge=0, le=1)
    miss_truncation: float = option(0.5, ge=0, le=1)
    miss_small: float = option(0.6, ge=0, le=1)
    small_size_px: float = option(32.0, gt=0)
    min_box_px: float = option(4.0, ge=0)
    jitter: float = option(0.04, ge=0)
    duplicate_rate: float = option(0.05, ge=0, le=1)
    duplicate_shift: float = option(0.15, ge=0)
    confusion_rate: float = option(0.08, ge=0, le=1)
    fp_fraction: float = option(0.15, ge=0, lt=1)
    fp_per_image: float = option(0.0, ge=0)
    fp_context_fraction: float = option(0.5, ge=0, le=1)
    fp_size_px: tuple[float, float] = option((16.0, 160.0), gt=0, doc="(min, max) side of a false positive")
    tp_score_beta: tuple[float, float] = option((6.0, 2.0), gt=0)
    fp_score_beta: tuple[float, float] = option((2.5, 3.5), gt=0)
    occlusion_score_drop: float = option(0.3, ge=0, le=1)
    categories: list[str] = option(default_factory=list, doc="classes for FPs (default: the frame's GT classes)")
    confusions: dict[str, list[str]] = field(default_factory=lambda: {k: list(v) for k, v in
                                                                     DEFAULT_CONFUSIONS.items()})
    implausible_bands: dict[str, tuple[float, float]] = field(default_factory=lambda: dict(
        DEFAULT_IMPLAUSIBLE_BANDS))
    default_implausible_band: tuple[float, float] | None = option(
        (0.0, 0.2), doc="band of the classes without their own")

    def check(self) -> None:
        lo, hi = self.fp_size_px
        if not lo <= hi:
            raise ConfigError("fp_size_px", f"must satisfy min <= max, got {list(self.fp_size_px)}")


@dataclass
class DetectionResult:
    """Detections (for the detector output file) plus the evaluation record (for a separate GT file).

    ``records[i]`` describes ``detections[i]``: ``kind`` in {"tp", "duplicate", "confusion", "fp",
    "fp_context"}, ``gt_id`` (None for false positives), ``gt_category``. ``missed`` lists the GT objects
    with no detection, with their miss probability."""

    detections: list[Detection]
    records: list[dict]
    missed: list[dict]

    def to_json(self) -> list[dict]:
        """The detector output: list of {category, score, box}."""
        return [d.to_dict() for d in self.detections]

    def evaluation(self) -> dict:
        """The evaluation record (kept out of the detector output)."""
        return {"detections": self.records, "missed": self.missed}


def gt_boxes_from_labels(labels: Any, categories: Sequence[str] | None = None, visible_box: bool = True,
                         min_size: float = 2.0) -> list[GTBox]:
    """2D ground truth of one frame from either simulator's label file content:

    * indoor ``gt/boxes2d/<t>.json``: list of {gt_id, category, box, occlusion, truncation};
    * street ``labels/NNNNNN.json``: {"objects": [{id, class, box, box_visible, occluded, truncated}]}
      (``visible_box``: use the visible-part box, as a detector sees it, else the full silhouette box).

    ``categories`` keeps only those classes (e.g. the street's car/van/truck/pedestrian); degenerate boxes
    (side < ``min_size`` px) are dropped."""
    rows = labels.get("objects", []) if isinstance(labels, dict) else labels
    if not isinstance(rows, list):
        raise ValueError(f"labels must be a list of boxes or a dict with 'objects', got {type(labels).__name__}")
    keep = set(categories) if categories is not None else None
    out = []
    for r in rows:
        if not isinstance(r, dict):
            raise ValueError(f"label rows must be objects, got {r!r}")
        cat = r.get("category", r.get("class"))
        if cat is None or (keep is not None and cat not in keep):
            continue
        if "class" not in r:  # indoor rows; street rows carry "class" (and "category" as an alias of it)
            box, occ, trunc, gid = r.get("box"), r.get("occlusion", 0.0), r.get("truncation", 0.0), r.get("gt_id")
        else:
            box = (r.get("box_visible") or r.get("box")) if visible_box else r.get("box")
            occ, trunc, gid = r.get("occluded", 0.0), r.get("truncated", 0.0), r.get("id")
        if box is None or box[2] - box[0] < min_size or box[3] - box[1] < min_size:
            continue
        out.append(GTBox(gid, str(cat), tuple(box), float(occ), float(trunc)))
    return out


def _clip_box(b: np.ndarray, w: int, h: int) -> np.ndarray:
    return np.array([np.clip(b[0], 0, w), np.clip(b[1], 0, h), np.clip(b[2], 0, w), np.clip(b[3], 0, h)])


class SimulatedDetector:
    """Seeded detector simulator; ``detect(gt, image_size, frame_index)`` is a pure function of its
    arguments and the config (the random stream is derived from (seed, frame_index))."""

    def __init__(self, config: DetectorConfig | None = None) -> None:
        self.config = config or DetectorConfig()

    def miss_probability(self, g: GTBox) -> float:
        """Probability that ``g`` gets no (true) detection."""
        c = self.config
        if g.occlusion > c.max_occlusion:
            return 1.0
        x0, y0, x1, y1 = g.box
        side = math.sqrt(max(x1 - x0, 0.0) * max(y1 - y0, 0.0))
        if side < c.min_box_px:
            return 1.0
        small = min(max(1.0 - side / c.small_size_px, 0.0), 1.0)
        keep = ((1 - c.miss_base) * (1 - c.miss_occlusion * g.occlusion ** c.occlusion_power)
                * (1 - c.miss_truncation * g.truncation) * (1 - c.miss_small * small))
        return float(min(max(1.0 - keep, 0.0), 1.0))

    def detect(self, gt: Sequence[GTBox], image_size: tuple[int, int], frame_index: int = 0,
               implausible_mask: np.ndarray | None = None) -> DetectionResult:
        """Simulate the detections of one image of ``image_size`` = (width, height).

        ``implausible_mask`` (H, W bool, optional): pixels where no object can plausibly be (sky, ceiling,
        mid-air); context-inconsistent false positives are centred there (else in ``implausible_bands``)."""
        c = self.config
        w, h = int(image_size[0]), int(image_size[1])
        if w <= 0 or h <= 0:
            raise ValueError(f"image_size must be (width, height) > 0, got {image_size}")
        if implausible_mask is not None:
            implausible_mask = np.asarray(implausible_mask, dtype=bool)
            if implausible_mask.shape != (h, w):
                raise ValueError(f"implausible_mask must have shape ({h}, {w}), got {implausible_mask.shape}")
        rng = np.random.default_rng([int(c.seed) & 0xFFFFFFFF, int(frame_index) & 0xFFFFFFFF])
        dets: list[Detection] = []
        recs: list[dict] = []
        missed: list[dict] = []
        gt = [g if isinstance(g, GTBox) else GTBox(**g) for g in gt]
        for g in gt:
            p_miss = self.miss_probability(g)
            u_miss, u_conf, u_dup = rng.random(3)
            if u_miss < p_miss:
                missed.append({"gt_id": g.gt_id, "category": g.category, "p_miss": round(p_miss, 4)})
                continue
            b = np.asarray(g.box)
            bw, bh = b[2] - b[0], b[3] - b[1]
            box = b + rng.normal(0.0, c.jitter, 4) * np.array([bw, bh, bw, bh])
            box = _clip_box(np.array([min(box[0], box[2] - 1), min(box[1], box[3] - 1), box[2], box[3]]), w, h)
            category, kind = g.category, "tp"
            alts = c.confusions.get(g.category, [])
            if alts and u_conf < c.confusion_rate:
                category, kind = alts[int(rng.integers(len(alts)))], "confusion"
            a, bb = c.tp_score_beta if kind == "tp" else c.fp_score_beta
            score = rng.beta(a, bb) * (1.0 - c.occlusion_score_drop * g.occlusion)
            dets.append(Detection(category, float(score), tuple(box)))
            recs.append({"kind": kind, "gt_id": g.gt_id, "gt_category": g.category, "p_miss": round(p_miss, 4)})
            if u_dup < c.duplicate_rate:
                shift = rng.normal(0.0, c.duplicate_shift, 4) * np.array([bw, bh, bw, bh])
                d2 = _clip_box(box + shift, w, h)
                if d2[2] - d2[0] >= 2 and d2[3] - d2[1] >= 2:
                    dets.append(Detection(category, float(rng.beta(*c.fp_score_beta)), tuple(d2)))
                    recs.append({"kind": "duplicate", "gt_id": g.gt_id, "gt_category": g.category,
                                 "p_miss": round(p_miss, 4)})
        n_true = len(dets)
        lam = c.fp_fraction / (1.0 - c.fp_fraction) * n_true + c.fp_per_image
        n_fp = int(rng.poisson(lam)) if lam > 0 else 0
        classes = list(c.categories) or sorted({g.category for g in gt})
        if classes:
            mask_idx = np.flatnonzero(implausible_mask) if implausible_mask is not None else None
            for _ in range(n_fp):
                category = classes[int(rng.integers(len(classes)))]
                context = rng.random() < c.fp_context_fraction
                side = math.exp(rng.uniform(math.log(c.fp_size_px[0]), math.log(c.fp_size_px[1])))
                aspect = math.exp(rng.normal(0.0, 0.4))
                bw, bh = side * math.sqrt(aspect), side / math.sqrt(aspect)
                if context and mask_idx is not None and len(mask_idx):
                    k = int(mask_idx[int(rng.integers(len(mask_idx)))])
                    cy, cx = divmod(k, w)
                    cx, cy = float(cx), float(cy)
                elif context and (category in c.implausible_bands or c.default_implausible_band):
                    lo, hi = c.implausible_bands.get(category) or c.default_implausible_band
                    cx, cy = rng.uniform(0, w), rng.uniform(lo * h, hi * h)
                else:
                    context = False
                    cx, cy = rng.uniform(0, w), rng.uniform(0, h)
                box = _clip_box(np.array([cx - bw / 2, cy - bh / 2, cx + bw / 2, cy + bh / 2]), w, h)
                if box[2] - box[0] < 2 or box[3] - box[1] < 2:
                    continue
                dets.append(Detection(category, float(rng.beta(*c.fp_score_beta)), tuple(box)))
                recs.append({"kind": "fp_context" if context else "fp", "gt_id": None, "gt_category": None})
        # Shuffle so the output order carries no information about which are true.
        order = rng.permutation(len(dets))
        return DetectionResult([dets[i] for i in order], [recs[i] for i in order], missed)
