"""Vehicle verification by a bag-of-visual-words classifier (C++ core: ``holoscene._core.detect.BowClassifier``).

A crop (an image box) is made grey and resized to ``crop_size`` x ``crop_size``; dense descriptors (SIFT by
default, or ORB) are computed on a regular grid of keypoints (``grid_step`` apart, windows of ``patch_size``
pixels, no orientation); each votes for its nearest visual word of a k-means vocabulary in every cell of a
spatial pyramid (``pyramid_levels`` = 2: the whole crop and its quadrants); each cell's histogram is
normalised (term frequencies, then square-rooted), the concatenation has unit L2 norm, and an SVM (C_SVC,
linear by default: one weight vector) classifies it.
The score is ``sigmoid(score_scale * d)`` of the SVM's signed decision value ``d`` (> 0 = vehicle): monotone
in ``d``, 0.5 on the decision boundary, not a calibrated probability. Training is seeded (``seed``: the same
crops and config give the same model bytes).

* :class:`VehicleClassifier`: ``train(crops, labels, config)``, ``save(path)``, ``load(path)``,
  ``score(image, boxes)``, ``score_crops(crops)``, ``verify(image, boxes)`` -> :class:`Detection` list
  (category ``"vehicle"``, source ``"bow"``); ``VehicleClassifier.default()`` loads the shipped model.
* :func:`vehicle_crops`: a seeded training set from simulated street sequences (``holoscene sim street``):
  positives are car/van/truck boxes, negatives random windows away from every vehicle plus pedestrian,
  tree, pole and building boxes.

The shipped model ``holoscene/detect/models/vehicle_bow.yml`` was made by exactly these commands
(docs/vehicle_classifier.md; the recipe is :data:`DEFAULT_MODEL_RECIPE`, re-run at a reduced size by
tests/python/test_vehicle_classifier.py)::

    holoscene sim street --frames 40 --seed 101 --out /tmp/v101
    holoscene sim street --frames 40 --seed 102 --out /tmp/v102
    holoscene sim street --frames 40 --seed 103 --out /tmp/v103
    holoscene train vehicle-classifier /tmp/v101 /tmp/v102 /tmp/v103 \\
        --out python/holoscene/detect/models/vehicle_bow.yml

(all other settings are the defaults of :class:`VehicleTrainConfig`, written beside the model as
``vehicle_bow.config.yaml``).
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal, Sequence

import numpy as np

from .. import _core
from ..config import Config, fill_core, option
from .detection import Detection

__all__ = [
    "VehicleClassifierConfig",
    "VehicleCropsConfig",
    "VehicleTrainConfig",
    "VehicleClassifier",
    "VehicleCrops",
    "vehicle_crops",
    "train_vehicle_classifier",
    "TrainResult",
    "DEFAULT_MODEL",
    "DEFAULT_MODEL_RECIPE",
    "VEHICLE_CLASSES",
    "NEGATIVE_CLASSES",
]

#: the shipped model (see the module docstring for the commands that made it)
DEFAULT_MODEL = Path(__file__).resolve().parent / "models" / "vehicle_bow.yml"

#: (frames, seed) of the street sequences the shipped model was trained on; everything else is the default
#: VehicleTrainConfig. Held-out evaluation uses other seeds (tests: 107; benchmarks: 201, 202).
DEFAULT_MODEL_RECIPE = {"frames": 40, "seeds": (101, 102, 103)}

VEHICLE_CLASSES = ("car", "van", "truck")
NEGATIVE_CLASSES = ("pedestrian", "tree", "pole", "building")

_CORE_FIELDS = ("vocabulary_size", "descriptor", "crop_size", "grid_step", "patch_size", "pyramid_levels",
                "max_kmeans_descriptors",
                "kmeans_iterations", "kmeans_attempts", "svm_kernel", "svm_c", "svm_gamma", "svm_auto",
                "score_scale", "seed")


@dataclass
class VehicleClassifierConfig(Config):
    """Parameters of :class:`VehicleClassifier` (the C++ core checks the rules across fields)."""

    vocabulary_size: int = option(150, ge=2, doc="visual words (k of k-means)")
    descriptor: Literal["sift", "orb"] = option("sift", doc="dense descriptor on the keypoint grid")
    crop_size: int = option(64, ge=16, le=512, doc="crops are resized to this square size (pixels)")
    grid_step: int = option(4, ge=1, doc="pixels between grid keypoints")
    patch_size: int = option(16, ge=4, doc="descriptor window side in pixels")
    pyramid_levels: int = option(2, ge=1, le=3, doc="spatial pyramid levels (level l: 2^l x 2^l cells)")
    max_kmeans_descriptors: int = option(20000, ge=2, doc="k-means runs on a seeded subsample of this size")
    kmeans_iterations: int = option(30, ge=1)
    kmeans_attempts: int = option(1, ge=1)
    svm_kernel: Literal["linear", "rbf", "chi2"] = option("linear", doc="SVM kernel (linear: the model is one weight vector)")
    svm_c: float = option(10.0, gt=0, doc="SVM C (ignored with svm_auto)")
    svm_gamma: float = option(1.0, gt=0, doc="rbf/chi2 kernel gamma (ignored with svm_auto)")
    svm_auto: bool = option(False, doc="choose C and gamma by 5-fold cross-validation (slow)")
    score_scale: float = option(2.0, gt=0, doc="score = sigmoid(score_scale * SVM decision value)")
    seed: int = option(0, ge=0, doc="seed of the descriptor subsample, k-means++ and the SVM")

    def check(self) -> None:
        self._to_core()

    def _to_core(self):
        core = fill_core(_core.detect.BowConfig(), ((k, getattr(self, k)) for k in _CORE_FIELDS))
        core.validate()
        return core


@dataclass
class VehicleCropsConfig(Config):
    """How :func:`vehicle_crops` cuts a training set out of a simulated street sequence."""

    min_size: int = option(24, ge=1, doc="a positive's longer box side in pixels (shorter side >= min_size / 2)")
    max_occluded: float = option(0.3, ge=0, le=1, doc="positives: at most this occlusion")
    max_truncated: float = option(0.3, ge=0, le=1, doc="positives: at most this truncation")
    random_negatives: int = option(6, ge=0, doc="random windows per frame that touch no vehicle box")
    max_negative_overlap: float = option(0.2, ge=0, le=1,
                                         doc="object negatives: at most this fraction of the box covered by vehicles")
    frame_step: int = option(1, ge=1, doc="use every frame_step-th frame")
    seed: int = option(0, ge=0, doc="seed of the random windows (combined with the frame index)")


@dataclass
class VehicleTrainConfig(Config):
    """``holoscene train vehicle-classifier``: data set, validation split and classifier."""

    data: VehicleCropsConfig = field(default_factory=VehicleCropsConfig)
    classifier: VehicleClassifierConfig = field(default_factory=VehicleClassifierConfig)
    validation_every: int = option(5, ge=2, doc="frames with index % validation_every == validation_every - 1 "
                                                "are held out for validation")


# ---- data set --------------------------------------------------------------------------------------------
@dataclass
class VehicleCrops:
    """A labelled crop set: ``crops[i]`` (uint8 RGB, C-contiguous), ``labels[i]`` (1 vehicle, 0 not),
    ``classes[i]`` (simulator class or ``"background"``), ``frames[i]`` (frame index), ``boxes[i]``
    (x0, y0, x1, y1 in the frame), ``sequences[i]`` (the sequence directory)."""

    crops: list[np.ndarray] = field(default_factory=list)
    labels: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int32))
    classes: list[str] = field(default_factory=list)
    frames: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    boxes: np.ndarray = field(default_factory=lambda: np.zeros((0, 4), np.float64))
    sequences: list[str] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.crops)

    def subset(self, mask: np.ndarray) -> "VehicleCrops":
        """The crops where ``mask`` is true."""
        idx = np.flatnonzero(np.asarray(mask))
        return VehicleCrops([self.crops[i] for i in idx], self.labels[idx], [self.classes[i] for i in idx],
                            self.frames[idx], self.boxes[idx], [self.sequences[i] for i in idx])

    @staticmethod
    def concat(parts: Sequence["VehicleCrops"]) -> "VehicleCrops":
        """All crops of ``parts`` in one set, in order."""
        out = VehicleCrops()
        for p in parts:
            out.crops += p.crops
            out.classes += p.classes
            out.sequences += p.sequences
        out.labels = np.concatenate([out.labels] + [p.labels for p in parts]).astype(np.int32)
        out.frames = np.concatenate([out.frames] + [p.frames for p in parts]).astype(np.int64)
        out.boxes = np.concatenate([out.boxes] + [p.boxes for p in parts]).reshape(-1, 4)
        return out


def _overlap_fraction(box: np.ndarray, others: np.ndarray) -> float:
    """Fraction of ``box``'s area covered by the union bound of its intersections with ``others`` (sum, capped)."""
    if len(others) == 0:
        return 0.0
    ix = np.clip(np.minimum(box[2], others[:, 2]) - np.maximum(box[0], others[:, 0]), 0, None)
    iy = np.clip(np.minimum(box[3], others[:, 3]) - np.maximum(box[1], others[:, 1]), 0, None)
    area = max((box[2] - box[0]) * (box[3] - box[1]), 1e-9)
    return float(min(1.0, (ix * iy).sum() / area))


def vehicle_crops(seq_dir: str | os.PathLike, config: VehicleCropsConfig | None = None) -> VehicleCrops:
    """Labelled crops of one simulated street sequence (``image_2/NNNNNN.png`` + ``labels/NNNNNN.json``).

    Positives: car/van/truck boxes with occlusion <= ``max_occluded``, truncation <= ``max_truncated``,
    longer side >= ``min_size`` and shorter side >= ``min_size / 2``. Negatives: pedestrian, tree, pole and
    building boxes of the same size rule that vehicles cover at most ``max_negative_overlap`` of, and
    ``random_negatives`` windows per frame (sides 24..128 px, aspect 0.5..2, log-uniform) that touch no
    vehicle box at all. The windows come from ``numpy.random.default_rng([seed, frame])``, so a frame's
    crops do not depend on the other frames. OSError if the directory or a file cannot be read."""
    from ..io.tum_rgbd import load_rgb

    cfg = (config or VehicleCropsConfig()).validate()
    root = Path(seq_dir)
    label_dir = root / "labels"
    if not label_dir.is_dir() or not (root / "image_2").is_dir():
        raise OSError(f"seq_dir {str(root)!r} is not a simulated street sequence (needs image_2/ and labels/)")
    out = VehicleCrops()
    crops, labels, classes, frames, boxes = [], [], [], [], []
    label_files = sorted(label_dir.glob("[0-9]*.json"))
    if not label_files:
        raise OSError(f"seq_dir {str(root)!r} has no labels/NNNNNN.json")
    for lf in label_files[::cfg.frame_step]:
        try:
            lab = json.loads(lf.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError) as exc:
            raise OSError(f"cannot read labels {str(lf)!r}: {exc}") from None
        except json.JSONDecodeError as exc:
            raise ValueError(f"{lf}: not valid JSON ({exc})") from None
        k = int(lab.get("frame", int(lf.stem)))
        image = load_rgb(root / "image_2" / f"{lf.stem}.png")
        H, W = image.shape[:2]
        objs = lab.get("objects", [])
        veh = np.array([o["box"] for o in objs if o["class"] in VEHICLE_CLASSES], np.float64).reshape(-1, 4)

        def add(box, label: int, cls: str) -> None:
            x0, y0, x1, y1 = (int(round(v)) for v in box)
            x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, W), min(y1, H)
            if x1 <= x0 or y1 <= y0:
                return
            crops.append(np.ascontiguousarray(image[y0:y1, x0:x1]))
            labels.append(label)
            classes.append(cls)
            frames.append(k)
            boxes.append((x0, y0, x1, y1))

        def big_enough(b) -> bool:
            w, h = b[2] - b[0], b[3] - b[1]
            return max(w, h) >= cfg.min_size and min(w, h) >= cfg.min_size / 2

        for o in objs:
            b = np.asarray(o["box"], np.float64)
            if not big_enough(b):
                continue
            if o["class"] in VEHICLE_CLASSES:
                if o["occluded"] <= cfg.max_occluded and o["truncated"] <= cfg.max_truncated:
                    add(b, 1, o["class"])
            elif o["class"] in NEGATIVE_CLASSES:
                if o.get("box_visible") is not None and o["occluded"] < 0.5 and \
                        _overlap_fraction(b, veh) <= cfg.max_negative_overlap:
                    add(b, 0, o["class"])
        rng = np.random.default_rng([cfg.seed, k])
        placed, tries = 0, 0
        while placed < cfg.random_negatives and tries < 50 * max(cfg.random_negatives, 1):
            tries += 1
            side = math.exp(rng.uniform(math.log(24), math.log(128)))
            aspect = math.exp(rng.uniform(math.log(0.5), math.log(2.0)))
            w, h = min(side * math.sqrt(aspect), W), min(side / math.sqrt(aspect), H)
            x0, y0 = rng.uniform(0, W - w), rng.uniform(0, H - h)
            b = np.array([x0, y0, x0 + w, y0 + h])
            if _overlap_fraction(b, veh) > 0:
                continue
            add(b, 0, "background")
            placed += 1
    out.crops, out.classes = crops, classes
    out.labels = np.asarray(labels, np.int32)
    out.frames = np.asarray(frames, np.int64)
    out.boxes = np.asarray(boxes, np.float64).reshape(-1, 4)
    out.sequences = [str(root)] * len(crops)
    return out


# ---- classifier ------------------------------------------------------------------------------------------
def _check_image(image, name: str) -> np.ndarray:
    if not isinstance(image, np.ndarray):
        raise ValueError(f"{name} must be a numpy array, got {type(image).__name__}")
    if image.dtype != np.uint8:
        raise ValueError(f"{name} must have dtype uint8, got {image.dtype}")
    if not (image.ndim == 2 or (image.ndim == 3 and image.shape[2] == 3)):
        raise ValueError(f"{name} must have shape (H, W) or (H, W, 3), got {image.shape}")
    if image.size == 0:
        raise ValueError(f"{name} must not be empty, got shape {image.shape}")
    return np.ascontiguousarray(image)


def _check_crops(crops) -> list[np.ndarray]:
    if isinstance(crops, np.ndarray) and crops.ndim in (3, 4) and crops.dtype == np.uint8:
        crops = list(crops)  # a stacked (N, H, W[, 3]) batch
    if isinstance(crops, (str, bytes)) or not isinstance(crops, Sequence):
        raise ValueError(f"crops must be a list of uint8 images, got {type(crops).__name__}")
    return [_check_image(c, f"crops[{i}]") for i, c in enumerate(crops)]


def _check_boxes(boxes) -> np.ndarray:
    try:
        b = np.asarray(boxes, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"boxes must be an (N, 4) array of [x0, y0, x1, y1], got {boxes!r}") from None
    if b.size == 0:
        return np.zeros((0, 4), np.float64)
    if b.ndim != 2 or b.shape[1] != 4:
        raise ValueError(f"boxes must have shape (N, 4), got {b.shape}")
    if not np.isfinite(b).all():
        raise ValueError("boxes must be finite")
    if (b[:, 2] < b[:, 0]).any() or (b[:, 3] < b[:, 1]).any():
        raise ValueError("boxes must have x1 >= x0 and y1 >= y0")
    return np.ascontiguousarray(b)


class VehicleClassifier:
    """A trained vehicle / non-vehicle crop classifier (see the module docstring). Build it with
    :meth:`train`, :meth:`load` or :meth:`default`; the scoring methods release the GIL and may be called
    from several threads at once."""

    def __init__(self, core: "_core.detect.BowClassifier", config: VehicleClassifierConfig) -> None:
        self._clf = core
        self.config = config

    @classmethod
    def train(cls, crops, labels, config: VehicleClassifierConfig | None = None) -> "VehicleClassifier":
        """Train on ``crops`` (uint8 (H, W) or (H, W, 3) images of any size) with ``labels`` (1 vehicle,
        0 not; both present). ValueError naming the argument for empty or mismatched inputs."""
        config = VehicleClassifierConfig() if config is None else config
        if not isinstance(config, VehicleClassifierConfig):
            raise ValueError(f"config must be a VehicleClassifierConfig, got {type(config).__name__}")
        config.validate()
        mats = _check_crops(crops)
        if not mats:
            raise ValueError("crops must not be empty")
        lab = np.asarray(labels)
        if lab.ndim != 1:
            raise ValueError(f"labels must have shape (N,), got {lab.shape}")
        if lab.dtype == bool:
            lab = lab.astype(np.int32)
        if lab.size and not np.issubdtype(lab.dtype, np.integer):
            raise ValueError(f"labels must be integers 0/1, got dtype {lab.dtype}")
        if len(lab) != len(mats):
            raise ValueError(f"labels must have one entry per crop: got {len(lab)} labels for {len(mats)} crops")
        lab = np.ascontiguousarray(lab.astype(np.int32))
        core = _core.detect.BowClassifier.train(mats, lab, config._to_core())
        # svm_auto replaces C and gamma by the chosen ones
        used = VehicleClassifierConfig(**{k: getattr(core.config, k) for k in _CORE_FIELDS})
        return cls(core, used)

    @classmethod
    def load(cls, path: str | os.PathLike) -> "VehicleClassifier":
        """A model written by :meth:`save`. OSError naming the path if it cannot be read, ValueError naming it
        if it is not a holoscene BoW model."""
        core = _core.detect.BowClassifier.load(os.fspath(path))
        return cls(core, VehicleClassifierConfig(**{k: getattr(core.config, k) for k in _CORE_FIELDS}))

    @classmethod
    def default(cls) -> "VehicleClassifier":
        """The model shipped with the package (:data:`DEFAULT_MODEL`)."""
        return cls.load(DEFAULT_MODEL)

    def save(self, path: str | os.PathLike) -> Path:
        """Write the model (vocabulary, SVM, config) to one OpenCV FileStorage YAML file, atomically."""
        p = Path(path)
        self._clf.save(os.fspath(p))
        return p

    @property
    def vocabulary_size(self) -> int:
        """Number of visual words."""
        return int(self._clf.vocabulary_size)

    @property
    def support_vector_count(self) -> int:
        """Number of support vectors of the SVM."""
        return int(self._clf.support_vector_count)

    def histograms(self, crops) -> np.ndarray:
        """(N, vocabulary_size) float32 normalised word histograms."""
        return self._clf.histograms(_check_crops(crops))

    def decision(self, crops) -> np.ndarray:
        """(N,) signed SVM decision values (> 0: vehicle)."""
        return self._clf.decision(_check_crops(crops))

    def score_crops(self, crops) -> np.ndarray:
        """(N,) vehicle scores in (0, 1) of image crops."""
        return self._clf.score(_check_crops(crops))

    def predict(self, crops) -> np.ndarray:
        """(N,) int32 labels (1 vehicle, 0 not): decision value > 0."""
        return (self.decision(crops) > 0).astype(np.int32)

    def score(self, image: np.ndarray, boxes) -> np.ndarray:
        """(N,) vehicle scores in (0, 1) of the ``boxes`` (N, 4) [x0, y0, x1, y1] (pixels, x1/y1 exclusive,
        clipped to the image) of ``image`` (uint8 (H, W) or (H, W, 3) RGB)."""
        img = _check_image(image, "image")
        b = _check_boxes(boxes)
        return self._clf.score_boxes(img, b)

    def verify(self, image: np.ndarray, boxes, threshold: float = 0.5) -> list[Detection]:
        """The boxes whose score is >= ``threshold`` as :class:`Detection` (category ``"vehicle"``, source
        ``"bow"``, score = the classifier's), in the order given. ``boxes`` may also be a list of
        :class:`Detection` (their boxes are used)."""
        if not (isinstance(threshold, (int, float)) and 0.0 <= threshold <= 1.0):
            raise ValueError(f"threshold must be in [0, 1], got {threshold!r}")
        if isinstance(boxes, (list, tuple)) and boxes and all(isinstance(d, Detection) for d in boxes):
            boxes = [d.box for d in boxes]
        b = _check_boxes(boxes)
        scores = self.score(image, b)
        return [Detection(category="vehicle", score=float(s), box=tuple(bb), source="bow")
                for bb, s in zip(b.tolist(), scores) if s >= threshold]


# ---- training recipe -------------------------------------------------------------------------------------
@dataclass
class TrainResult:
    """What :func:`train_vehicle_classifier` measured."""

    classifier: VehicleClassifier
    n_train: int
    n_train_positives: int
    n_validation: int
    train_accuracy: float
    validation_accuracy: float
    validation_precision: float
    validation_recall: float
    train_seconds: float


def _metrics(labels: np.ndarray, pred: np.ndarray) -> tuple[float, float, float]:
    if len(labels) == 0:
        return math.nan, math.nan, math.nan
    tp = int(((pred == 1) & (labels == 1)).sum())
    acc = float((pred == labels).mean())
    prec = tp / max(int((pred == 1).sum()), 1)
    rec = tp / max(int((labels == 1).sum()), 1)
    return acc, prec, rec


def train_vehicle_classifier(seq_dirs: Sequence[str | os.PathLike],
                             config: VehicleTrainConfig | None = None) -> TrainResult:
    """Cut crops out of every sequence (:func:`vehicle_crops`), hold out the frames with
    ``index % validation_every == validation_every - 1``, train on the rest and measure both parts."""
    import time

    cfg = (config or VehicleTrainConfig()).validate()
    if isinstance(seq_dirs, (str, os.PathLike)) or not seq_dirs:
        raise ValueError("seq_dirs must be a non-empty list of sequence directories")
    data = VehicleCrops.concat([vehicle_crops(d, cfg.data) for d in seq_dirs])
    val = data.frames % cfg.validation_every == cfg.validation_every - 1
    train, held = data.subset(~val), data.subset(val)
    t0 = time.perf_counter()
    clf = VehicleClassifier.train(train.crops, train.labels, cfg.classifier)
    seconds = time.perf_counter() - t0
    tr_acc, _, _ = _metrics(train.labels, clf.predict(train.crops))
    va = _metrics(held.labels, clf.predict(held.crops)) if len(held) else (math.nan,) * 3
    return TrainResult(clf, len(train), int(train.labels.sum()), len(held), tr_acc, *va, seconds)
