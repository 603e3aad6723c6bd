"""Training and evaluation of the scene-region classifier (:mod:`holoscene.detect.regions`) on rendered
street frames: the renderer's per-pixel object ids and materials give the GT class of every pixel (objects by
their class: building, tree; vehicles, pedestrians, poles -> ``other``; background by material: asphalt and
paint -> road, curb and pavement -> sidewalk, grass -> tree, no hit -> sky).

Training cells take the majority GT class of their pixels; each frame is used three times, with its GT
disparity, with the SGM disparity of its rendered pair (each with the ground line fitted to it) and without
disparity, so one model serves exact, matched and no disparity. The
perceptron is trained by minibatch Adam on a cross-entropy loss; everything is seeded.
"""
from __future__ import annotations

import math
import tempfile
import time
from dataclasses import dataclass, field

import numpy as np

from ..config import Config, option
from .evaluate import GroundTruthBox, evaluate_detections
from .regions import LABELS, REGION_CLASSES, RegionClassifier, RegionDetector, _try_ground, cell_features, label_regions

__all__ = ["RegionTrainConfig", "RegionFrame", "render_region_frames", "gt_label_map", "train_region_classifier",
           "evaluate_regions"]

_OTHER = LABELS.index("other")
_OBJECT_CLASS = {"building": LABELS.index("building"), "tree": LABELS.index("tree")}


@dataclass
class RegionTrainConfig(Config):
    """``holoscene train region-classifier``: rendered training frames and the perceptron."""

    seeds: tuple[int, ...] = option(tuple(range(11, 23)), doc="street simulator seeds of the training frames")
    frames: int = option(9, ge=1, doc="frames rendered per seed")
    frame_step: int = option(4, ge=1, doc="use every n-th rendered frame")
    cell: int = option(16, ge=4, doc="cell size (px)")
    hidden: int = option(64, ge=2, doc="hidden units")
    epochs: int = option(60, ge=1)
    batch: int = option(256, ge=8)
    learning_rate: float = option(0.003, gt=0)
    weight_decay: float = option(1e-4, ge=0)
    seed: int = option(0, doc="initialisation and shuffling seed")
    sgm_max_disparity: int = option(128, ge=16, doc="disparity range of the SGM run on each training pair")


@dataclass
class RegionFrame:
    """One training frame: image, disparity, per-pixel label indices, name."""
    image: np.ndarray
    disparity: np.ndarray
    labels: np.ndarray  # (H, W) int32 indices into LABELS
    name: str = ""
    right: np.ndarray | None = None  # the right camera's image (for stereo matching)


def gt_label_map(world, object_id: np.ndarray, material: np.ndarray) -> np.ndarray:
    """(H, W) int32 GT class indices (module doc) from the renderer's hit object ids and materials."""
    from ..sim.street.labels import REGION_MATERIALS

    obj = np.asarray(object_id)
    mat = np.asarray(material)
    out = np.full(obj.shape, _OTHER, np.int32)
    by_id = {o.id: _OBJECT_CLASS.get(o.cls, _OTHER) for o in world.objects}
    ids = np.unique(obj[obj >= 0])
    for i in ids:
        out[obj == i] = by_id.get(int(i), _OTHER)
    bg = obj == -1
    names = {"road": "road", "sidewalk": "sidewalk", "grass": "tree"}
    for mcls, mats in REGION_MATERIALS.items():
        out[bg & np.isin(mat, mats)] = LABELS.index(names[mcls])
    out[mat == -1] = LABELS.index("sky")
    return out


def render_region_frames(seeds, frames: int, frame_step: int = 1) -> list[RegionFrame]:
    """Frames 0, ``frame_step``, 2 ``frame_step``, ... < ``frames`` of each seed's street (default street
    config), with GT disparity and GT class map. Only those frames are rendered: the sequence is generated at
    fps / frame_step, which gives the same world and the same instants (only the sensor noise differs)."""
    from ..sim.street import generate_street
    from ..sim.street.config import StreetConfig

    if frames < 1 or frame_step < 1:
        raise ValueError(f"frames and frame_step must be >= 1, got {frames} and {frame_step}")
    n = len(range(0, frames, frame_step))
    out: list[RegionFrame] = []
    for seed in seeds:
        got: list = []
        with tempfile.TemporaryDirectory(prefix="holoscene-regions-") as tmp:
            cfg = StreetConfig(seed=int(seed), frames=n, fps=StreetConfig().fps / frame_step)
            world = generate_street(tmp, cfg, progress=False, callback=lambda k, f: got.append((k, f)))
        for k, f in got:
            h = f["hits_left"]
            out.append(RegionFrame(f["left"], f["disparity"], gt_label_map(world, h.object_id, h.material),
                                   f"seed{seed}/{k * frame_step:06d}", f["right"]))
    return out


def _cell_targets(labels: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    import cv2

    ny, nx = shape
    frac = np.stack([cv2.resize((labels == c).astype(np.float32), (nx, ny), interpolation=cv2.INTER_AREA)
                     for c in range(len(LABELS))], axis=2)
    return frac.argmax(axis=2).ravel()


def _dataset(frames: list[RegionFrame], cell: int, sgm_max_disparity: int) -> tuple[np.ndarray, np.ndarray]:
    from ..stereo import SGM

    sgm = SGM(max_disparity=sgm_max_disparity)
    Xs, ys = [], []
    for fr in frames:
        versions = [fr.disparity, None]
        if fr.right is not None:
            versions.insert(1, sgm.compute(fr.image, fr.right))
        for disp in versions:
            gr = None if disp is None else _try_ground(disp)
            F = cell_features(fr.image, disp, gr, cell)
            Xs.append(F.reshape(-1, F.shape[2]))
            ys.append(_cell_targets(fr.labels, F.shape[:2]))
    return np.concatenate(Xs), np.concatenate(ys)


def _train_mlp(X: np.ndarray, y: np.ndarray, cfg: RegionTrainConfig) -> RegionClassifier:
    rng = np.random.default_rng(cfg.seed)
    mu = X.mean(axis=0).astype(np.float32)
    sigma = np.maximum(X.std(axis=0), 1e-3).astype(np.float32)
    Z = ((X - mu) / sigma).astype(np.float32)
    n, nf = Z.shape
    k = len(LABELS)
    params = [rng.normal(0, math.sqrt(2.0 / nf), (nf, cfg.hidden)).astype(np.float32), np.zeros(cfg.hidden, np.float32),
              rng.normal(0, math.sqrt(1.0 / cfg.hidden), (cfg.hidden, k)).astype(np.float32), np.zeros(k, np.float32)]
    m = [np.zeros_like(p) for p in params]
    v = [np.zeros_like(p) for p in params]
    b1, b2, eps, step = 0.9, 0.999, 1e-8, 0
    Y = np.eye(k, dtype=np.float32)[y]
    for _ in range(cfg.epochs):
        order = rng.permutation(n)
        for s in range(0, n, cfg.batch):
            idx = order[s:s + cfg.batch]
            xb, yb = Z[idx], Y[idx]
            W1, c1, W2, c2 = params
            pre = xb @ W1 + c1
            h = np.maximum(pre, 0)
            z = h @ W2 + c2
            z -= z.max(axis=1, keepdims=True)
            p = np.exp(z)
            p /= p.sum(axis=1, keepdims=True)
            g = (p - yb) / len(idx)
            gW2 = h.T @ g + cfg.weight_decay * W2
            gh = (g @ W2.T) * (pre > 0)
            grads = [xb.T @ gh + cfg.weight_decay * W1, gh.sum(0), gW2, g.sum(0)]
            step += 1
            lr = cfg.learning_rate * math.sqrt(1 - b2 ** step) / (1 - b1 ** step)
            for i, gr in enumerate(grads):
                m[i] = b1 * m[i] + (1 - b1) * gr
                v[i] = b2 * v[i] + (1 - b2) * gr * gr
                params[i] = (params[i] - lr * m[i] / (np.sqrt(v[i]) + eps)).astype(np.float32)
    return RegionClassifier(mu, sigma, *params, cell=cfg.cell)


@dataclass
class RegionTrainResult:
    classifier: RegionClassifier
    n_frames: int
    n_cells: int
    train_cell_accuracy: float
    train_seconds: float
    class_cells: dict = field(default_factory=dict)


def train_region_classifier(config: RegionTrainConfig | None = None,
                            frames: list[RegionFrame] | None = None) -> RegionTrainResult:
    """Render the configured frames (or use ``frames``) and train the classifier."""
    cfg = (config or RegionTrainConfig()).validate()
    if frames is None:
        frames = render_region_frames(cfg.seeds, cfg.frames, cfg.frame_step)
    if not frames:
        raise ValueError("frames: no training frames")
    X, y = _dataset(frames, cfg.cell, cfg.sgm_max_disparity)
    t0 = time.perf_counter()
    clf = _train_mlp(X, y, cfg)
    secs = time.perf_counter() - t0
    clf.meta = {"seeds": list(cfg.seeds), "frames": cfg.frames, "frame_step": cfg.frame_step, "seed": cfg.seed,
                "hidden": cfg.hidden, "epochs": cfg.epochs}
    acc = float((clf.predict_proba(X).argmax(axis=1) == y).mean())
    counts = {LABELS[c]: int((y == c).sum()) for c in range(len(LABELS))}
    return RegionTrainResult(clf, len(frames), len(y), acc, secs, counts)


def evaluate_regions(detector: RegionDetector, frames: list[RegionFrame], use_disparity: bool = True,
                     iou: float = 0.5) -> dict:
    """Pixel accuracy (over pixels whose GT is a region class), per-class pixel IoU, per-class region AP at
    ``iou`` (GT regions = components of the GT class map, as :func:`label_regions` forms them) and ms/frame."""
    k = len(REGION_CLASSES)
    inter, union = np.zeros(k), np.zeros(k)
    correct = total = 0
    dets, gts = [], []
    secs = 0.0
    for fr in frames:
        t0 = time.perf_counter()
        lab, P = detector.label_map(fr.image, fr.disparity if use_disparity else None)
        dets.append(label_regions(lab, P, detector.min_fraction))
        secs += time.perf_counter() - t0
        gt = fr.labels
        region = gt < k
        correct += int((lab[region] == gt[region]).sum())
        total += int(region.sum())
        for c in range(k):
            a, b = lab == c, gt == c
            inter[c] += (a & b).sum()
            union[c] += (a | b).sum()
        gts.append([GroundTruthBox(d.category, d.box) for d in label_regions(gt, None, detector.min_fraction)])
    classes = {}
    for c, name in enumerate(REGION_CLASSES):
        m = evaluate_detections(dets, gts, name, iou)
        classes[name] = {"iou": round(float(inter[c] / union[c]) if union[c] else 0.0, 4), **m.to_dict()}
    return {"pixel_accuracy": round(correct / max(total, 1), 4), "classes": classes,
            "mean_iou": round(float(np.mean([v["iou"] for v in classes.values()])), 4),
            "mean_ap": round(float(np.mean([v["ap"] for v in classes.values()])), 4),
            "ms_per_frame": round(1000 * secs / max(len(frames), 1), 2), "frames": len(frames)}
