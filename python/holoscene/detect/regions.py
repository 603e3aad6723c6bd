r"""Scene regions (road, sidewalk, sky, building, tree) as :class:`~holoscene.detect.Detection` boxes.

A learned per-cell classifier: the image is cut into a grid of square cells (``cell`` px); each cell gets
colour statistics in CIE Lab (mean and spread), gradient energy (|g|, g_x^2, g_y^2, |Laplacian|), its image
position, and -- when a disparity map is given -- the valid fraction, the disparity relative to the image
width, the height above the ground in baselines, ``(v_g(d) - v) / d`` with ``v_g(d)`` the row where the
ground line has disparity ``d``, and the fraction of pixels on the ground line. The same features averaged
over 3x3 and 7x7 neighbourhoods add context. A small multilayer perceptron (one ReLU hidden layer, softmax
over the five classes and ``other`` = vehicles, people, poles) gives per-cell probabilities; they are
interpolated to pixels, every pixel takes its most probable class, and each 8-connected component of a
class covering at least ``min_fraction`` of the image becomes one detection: ``box`` = its visible extent,
``score`` = the mean probability of the class over its pixels, ``source`` = ``"regions"``.

The shipped model (``detect/models/regions_mlp.npz``) is made by ``holoscene train region-classifier``
on rendered street frames (:mod:`holoscene.detect.regions_train`; command and seeds in docs/regions.md).
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .detection import Detection

__all__ = ["REGION_CLASSES", "LABELS", "RegionClassifier", "RegionDetector", "cell_features", "label_regions",
           "DEFAULT_MODEL"]

#: The detected region classes (context model names); ``other`` is learned but never reported.
REGION_CLASSES: tuple[str, ...] = ("road", "sidewalk", "sky", "building", "tree")
LABELS: tuple[str, ...] = REGION_CLASSES + ("other",)
DEFAULT_MODEL = Path(__file__).with_name("models") / "regions_mlp.npz"
_N_BASE = 19  # per-cell features before the neighbourhood averages


def _check_image(image) -> np.ndarray:
    img = np.asarray(image)
    if img.dtype != np.uint8 or not (img.ndim == 2 or (img.ndim == 3 and img.shape[2] in (3, 4))):
        raise ValueError(f"image must be a uint8 (H, W) or (H, W, 3|4) RGB array, got {img.dtype} {img.shape}")
    if img.shape[0] < 16 or img.shape[1] < 16:
        raise ValueError(f"image must be at least 16 x 16 px, got {img.shape[:2]}")
    if img.ndim == 2:
        img = np.repeat(img[:, :, None], 3, axis=2)
    return np.ascontiguousarray(img[:, :, :3])


def _grid(shape, cell: int) -> tuple[int, int]:
    return max(int(round(shape[0] / cell)), 1), max(int(round(shape[1] / cell)), 1)


def cell_features(image, disparity=None, ground=None, cell: int = 16) -> np.ndarray:
    """(ny, nx, F) float32 features of the grid cells (module doc). ``ground`` is a
    :class:`~holoscene.stereo.ground.GroundEstimate` of ``disparity``; without it the ground features are 0."""
    import cv2

    img = _check_image(image)
    H, W = img.shape[:2]
    ny, nx = _grid((H, W), cell)

    def pool(a):
        return cv2.resize(np.ascontiguousarray(a, np.float32), (nx, ny), interpolation=cv2.INTER_AREA)

    # Colour and texture on the image at half size when cells are >= 8 px (4x fewer pixels, same cells).
    small = cv2.resize(img, (max(W // 2, 1), max(H // 2, 1)), interpolation=cv2.INTER_AREA) if cell >= 8 else img
    lab = cv2.cvtColor(small.astype(np.float32) / 255.0, cv2.COLOR_RGB2Lab) / np.float32([100, 128, 128])
    mean = pool(lab)
    spread = np.sqrt(np.maximum(pool(lab * lab) - mean * mean, 0))
    grey = lab[:, :, 0]
    gx = cv2.Sobel(grey, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(grey, cv2.CV_32F, 0, 1, ksize=3)
    lap = np.abs(cv2.Laplacian(grey, cv2.CV_32F))
    tex = np.stack([pool(np.hypot(gx, gy)), pool(gx * gx), pool(gy * gy), pool(lap)], axis=2)
    tex = np.log1p(20.0 * tex)
    rows = (np.arange(ny, dtype=np.float32) + 0.5) / ny
    cols = (np.arange(nx, dtype=np.float32) + 0.5) / nx
    pos = np.stack(np.meshgrid(cols, rows), axis=2)
    disp_f = np.zeros((ny, nx, 6), np.float32)
    if disparity is not None:
        d = np.asarray(disparity, np.float32)
        if d.shape != (H, W):
            raise ValueError(f"disparity must be (H, W) = {(H, W)} like the image, got {d.shape}")
        valid = np.isfinite(d) & (d > 0)
        dz = np.where(valid, d, 0).astype(np.float32)
        vf = pool(valid)
        disp_f[:, :, 0] = 1.0
        disp_f[:, :, 1] = vf
        disp_f[:, :, 2] = np.where(vf > 0, pool(dz) / np.maximum(vf, 1e-6), 0) / W * 10
        if ground is not None and abs(ground.slope) > 1e-9:
            v = np.arange(H, dtype=np.float32)[:, None]
            v_g = (dz - ground.intercept) / ground.slope
            height = np.clip((v_g - v) / np.maximum(dz, 1e-3), -5, 40) * valid
            on_ground = valid & (np.abs(dz - ground.expected_disparity(v).astype(np.float32)) <= 1.0)
            disp_f[:, :, 3] = 1.0
            disp_f[:, :, 4] = np.where(vf > 0, pool(height) / np.maximum(vf, 1e-6), 0) / 10
            disp_f[:, :, 5] = pool(on_ground)
    base = np.concatenate([mean, spread, tex, pos, disp_f], axis=2)
    # Context: the same features averaged over 3x3 and 7x7 cells (borders replicated).
    ctx = [cv2.blur(base, (k, k), borderType=cv2.BORDER_REPLICATE) for k in (3, 7)]
    return np.concatenate([base] + ctx, axis=2).astype(np.float32)


@dataclass
class RegionClassifier:
    """Standardisation + one-hidden-layer perceptron over :func:`cell_features` (weights as numpy arrays)."""

    mu: np.ndarray
    sigma: np.ndarray
    W1: np.ndarray
    b1: np.ndarray
    W2: np.ndarray
    b2: np.ndarray
    cell: int = 16
    meta: dict | None = None

    def predict_proba(self, X: np.ndarray) -> np.ndarray:
        """(N, len(LABELS)) class probabilities of (N, F) features."""
        X = np.asarray(X, np.float32)
        if X.ndim != 2 or X.shape[1] != self.mu.shape[0]:
            raise ValueError(f"features must be (N, {self.mu.shape[0]}), got {X.shape}")
        h = np.maximum((X - self.mu) / self.sigma @ self.W1 + self.b1, 0)
        z = h @ self.W2 + self.b2
        z -= z.max(axis=1, keepdims=True)
        e = np.exp(z)
        return e / e.sum(axis=1, keepdims=True)

    def save(self, path: str | os.PathLike) -> None:
        """Write the model (.npz) atomically."""
        import io

        from ..io.atomic import atomic_write_bytes

        buf = io.BytesIO()
        np.savez(buf, mu=self.mu, sigma=self.sigma, W1=self.W1, b1=self.b1, W2=self.W2, b2=self.b2,
                 cell=np.int64(self.cell), labels=np.array(LABELS),
                 meta=np.array(json.dumps(self.meta or {}, sort_keys=True)))
        atomic_write_bytes(Path(path), buf.getvalue())

    @classmethod
    def load(cls, path: str | os.PathLike) -> "RegionClassifier":
        """Read a classifier file; OSError if missing, ValueError if malformed."""
        p = Path(path)
        if not p.is_file():
            raise OSError(f"model: region classifier file {str(p)!r} does not exist")
        try:
            with np.load(p, allow_pickle=False) as z:
                labels = tuple(str(s) for s in z["labels"])
                m = cls(z["mu"], z["sigma"], z["W1"], z["b1"], z["W2"], z["b2"], int(z["cell"]),
                        json.loads(str(z["meta"])))
        except (OSError, ValueError, KeyError, EOFError) as exc:
            raise ValueError(f"model: {str(p)!r} is not a region classifier (.npz): {exc}") from None
        if labels != LABELS or m.W1.shape != (m.mu.shape[0], m.b1.shape[0]) or m.W2.shape != (m.b1.shape[0], len(LABELS)):
            raise ValueError(f"model: {str(p)!r} has labels {labels} / inconsistent weight shapes")
        return m


def label_regions(labels: np.ndarray, prob: np.ndarray | None = None, min_fraction: float = 0.002,
                  source: str = "regions") -> list[Detection]:
    """Detections of the 8-connected components of each region class in an (H, W) label map (indices into
    :data:`LABELS`) covering >= ``min_fraction`` of the image; score = mean class probability over the
    component (``prob`` (H, W, len(LABELS))), 1 without ``prob``. Sorted by class then box."""
    import cv2

    H, W = labels.shape
    min_px = max(int(math.ceil(min_fraction * H * W)), 1)
    out = []
    for ci, cls in enumerate(REGION_CLASSES):
        n, comp, stats, _ = cv2.connectedComponentsWithStats((labels == ci).astype(np.uint8), connectivity=8)
        big = [i for i in range(1, n) if stats[i, 4] >= min_px]
        if not big:
            continue
        if prob is not None:
            sums = np.bincount(comp.ravel(), weights=prob[:, :, ci].ravel(), minlength=n)
        for i in big:
            x, y, w, h, area = (int(v) for v in stats[i])
            score = float(np.clip(sums[i] / area, 0, 1)) if prob is not None else 1.0
            out.append(Detection(cls, score, (x, y, x + w, y + h), source=source))
    out.sort(key=lambda d: (d.category, d.box))
    return out


class RegionDetector:
    """Scene regions of one image (module doc). ``detect(image, disparity=None, ground=None)``."""

    def __init__(self, classifier: RegionClassifier, min_fraction: float = 0.002):
        if not (0 <= min_fraction < 1):
            raise ValueError(f"min_fraction must be in [0, 1), got {min_fraction}")
        self.classifier = classifier
        self.min_fraction = min_fraction

    @classmethod
    def load_default(cls, **kw) -> "RegionDetector":
        """The detector with the shipped region model."""
        return cls(RegionClassifier.load(DEFAULT_MODEL), **kw)

    @classmethod
    def load(cls, path: str | os.PathLike, **kw) -> "RegionDetector":
        """The detector with the region model at ``path``."""
        return cls(RegionClassifier.load(path), **kw)

    def probabilities(self, image, disparity=None, ground=None) -> np.ndarray:
        """(H, W, len(LABELS)) per-pixel class probabilities (cells interpolated bilinearly)."""
        import cv2

        img = _check_image(image)
        if disparity is not None and ground is None:
            ground = _try_ground(disparity)
        F = cell_features(img, disparity, ground, self.classifier.cell)
        ny, nx, nf = F.shape
        P = self.classifier.predict_proba(F.reshape(-1, nf)).reshape(ny, nx, -1).astype(np.float32)
        return cv2.resize(P, (img.shape[1], img.shape[0]), interpolation=cv2.INTER_LINEAR)

    def label_map(self, image, disparity=None, ground=None) -> tuple[np.ndarray, np.ndarray]:
        """(labels (H, W) int indices into :data:`LABELS`, probabilities (H, W, len(LABELS)))."""
        P = self.probabilities(image, disparity, ground)
        return P.argmax(axis=2).astype(np.int32), P

    def detect(self, image, disparity=None, ground=None) -> list[Detection]:
        """Region detections (module doc); ``ground`` is estimated from ``disparity`` when not given."""
        lab, P = self.label_map(image, disparity, ground)
        return label_regions(lab, P, self.min_fraction)


def _try_ground(disparity):
    """The v-disparity ground line of ``disparity``, or None when none can be fitted (features then omit it)."""
    from ..stereo.ground import estimate_ground

    d = np.asarray(disparity, np.float32)
    if d.ndim != 2:
        raise ValueError(f"disparity must be an (H, W) array, got shape {d.shape}")
    try:
        return estimate_ground(np.where(np.isfinite(d) & (d > 0), d, np.nan).astype(np.float32))
    except ValueError:
        return None
