"""Pedestrians with OpenCV's HOG people detector (Dalal-Triggs HOG + the default INRIA linear SVM of OpenCV
4.6 objdetect), run in the C++ core (``holoscene._core.detect``; the PyPI cv2 has no HOGDescriptor).

Two modes, both returning :class:`~holoscene.detect.Detection` (category ``"pedestrian"``, source ``"hog"``):

* :meth:`HOGPedestrianDetector.detect`: full-image multi-scale search. The image is upscaled by
  ``upscale`` first: the model's 64x128 window holds a person about 96 px tall, so people 50-100 px tall are
  found only in an enlarged image (the smallest person found is ``0.75 * 128 / upscale`` px).
* :meth:`HOGPedestrianDetector.detect_windows`: the hypothesis mode. Each candidate box (a tight person box
  in image pixels, e.g. from ground-plane stixels) is placed in a model window of the same height and centre,
  resampled to 64x128 and scored; far cheaper than the full search.

Boxes are tight around the person: the detection window shrunk by the margin of the default people model
(:func:`hog_window_geometry`, measured on rendered people). ``score`` is the calibrated score
``1 / (1 + exp(-(calibration_slope * svm + calibration_offset)))`` (Platt scaling of the SVM margin fitted on
rendered people and textured road backgrounds, see ``benchmarks/RESULTS-detect.md``); the raw SVM margin is in
:meth:`HOGPedestrianDetector.detect_arrays` / :meth:`HOGPedestrianDetector.score_windows`. Duplicates are
removed by greedy non-maximum suppression on the tight boxes.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import _core
from .._validation import check_memory, number
from ..config import Config, ConfigError, fill_core, option
from .detection import Detection

__all__ = ["HOGConfig", "HOGPedestrianDetector", "HOGResult", "hog_window_geometry", "hog_tight_box",
           "hog_window_for_box", "merge_search_regions"]

_det = _core.detect


@dataclass
class HOGConfig(Config):
    """Settings of :class:`HOGPedestrianDetector`. The C++ core owns the range rules (``HOGConfig::validate``)
    and checks them when the config is built; the defaults equal the C++ struct's (a test checks it)."""

    upscale: float = option(2.0, gt=0, doc="image upscale before the pyramid (smallest person: 96 / upscale px)")
    scale_step: float = option(1.05, gt=1, doc="ratio between two pyramid levels")
    stride: int = option(8, gt=0, doc="window stride in pyramid pixels (a multiple of 8)")
    border: int = option(16, ge=0, doc="windows may reach this far beyond the image (pyramid px, a multiple of 8)")
    hit_threshold: float = option(0.5, doc="raw SVM score a window needs to be reported")
    nms_iou: float = option(0.4, gt=0, le=1, doc="NMS drops a box overlapping a better one by more than this IoU")
    min_height: float = option(50.0, gt=0, doc="smallest person height searched (tight box, px)")
    max_height: float | None = option(None, gt=0, doc="largest person height searched (px; None: no limit)")
    calibration_slope: float = option(3.45, gt=0, doc="Platt scaling: score = logistic(slope * svm + offset)")
    calibration_offset: float = option(0.93, doc="Platt scaling offset")

    def check(self) -> None:
        if self.max_height is not None and self.max_height < self.min_height:
            raise ConfigError("max_height", f"must be >= min_height ({self.min_height:g}), got {self.max_height:g}")
        self._to_core()

    def _to_core(self):
        """The C++ struct of these values, validated there (its messages name the field)."""
        core = fill_core(_det.HOGConfig(), ((k, 0.0 if (k == "max_height" and v is None) else v)
                                            for k, v in self.__dict__.items()))
        core.validate()
        return core


@dataclass
class HOGResult:
    """Arrays of scored windows: ``boxes`` (N, 4) tight person boxes, ``windows`` (N, 4) the model windows,
    ``svm_scores`` (N,) raw SVM margins, ``scores`` (N,) calibrated scores in [0, 1]; pixels [x0, y0, x1, y1]."""

    boxes: np.ndarray
    windows: np.ndarray
    svm_scores: np.ndarray
    scores: np.ndarray

    def __len__(self) -> int:
        return len(self.scores)

    def detections(self) -> list[Detection]:
        """The rows as :class:`Detection` (category pedestrian, source hog, calibrated score)."""
        return [Detection(category="pedestrian", score=float(s), box=tuple(float(v) for v in b), source="hog")
                for b, s in zip(self.boxes, self.scores)]


def non_maximum_suppression(boxes: np.ndarray, scores: np.ndarray, iou: float) -> np.ndarray:
    """Indices of the boxes kept by greedy NMS (best score first; a box overlapping a kept one by more than
    ``iou`` is dropped)."""
    from .evaluate import iou_matrix

    order = np.argsort(-np.asarray(scores), kind="stable")
    keep: list[int] = []
    for i in order:
        if not keep or iou_matrix(boxes[i:i + 1], boxes[keep]).max() <= iou:
            keep.append(int(i))
    return np.asarray(keep, dtype=np.int64)


def hog_window_geometry() -> dict[str, float]:
    """Where the person sits in the model's 64x128 window: ``width_fraction`` and ``height_fraction`` (tight
    box / window) and ``center_y_fraction`` (tight box centre below the window top / window height)."""
    return dict(_det.hog_window_geometry())


def hog_tight_box(windows: np.ndarray) -> np.ndarray:
    """Tight person boxes (N, 4) of model windows (N, 4)."""
    return np.asarray(_det.hog_tight_box(_boxes(windows, "windows")))


def hog_window_for_box(boxes: np.ndarray) -> np.ndarray:
    """Model windows (N, 4) whose tight boxes have the heights and centres of ``boxes`` (N, 4)."""
    return np.asarray(_det.hog_window_for_box(_boxes(boxes, "boxes")))


def _image(image: np.ndarray) -> np.ndarray:
    if not isinstance(image, np.ndarray):
        raise ValueError(f"image must be a numpy array, got {type(image).__name__}")
    if image.dtype != np.uint8:
        raise ValueError(f"image must have dtype uint8, got {image.dtype}")
    if not (image.ndim == 2 or (image.ndim == 3 and image.shape[2] == 3)):
        raise ValueError(f"image must have shape (H, W) or (H, W, 3), got {image.shape}")
    if image.size == 0:
        raise ValueError(f"image must not be empty, got shape {image.shape}")
    if not image.flags.c_contiguous:
        raise ValueError("image must be C-contiguous (use numpy.ascontiguousarray)")
    return image


def _boxes(boxes: np.ndarray, name: str = "boxes") -> np.ndarray:
    try:
        b = np.asarray(boxes, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an (N, 4) array of numbers [x0, y0, x1, y1], got {boxes!r}") from None
    if b.ndim == 1 and b.size == 0:
        b = b.reshape(0, 4)
    if b.ndim != 2 or b.shape[1] != 4:
        raise ValueError(f"{name} must have shape (N, 4) [x0, y0, x1, y1], got {b.shape}")
    if not np.isfinite(b).all():
        raise ValueError(f"{name} must be finite, got non-finite values in rows "
                         f"{np.nonzero(~np.isfinite(b).all(axis=1))[0].tolist()}")
    bad = np.nonzero((b[:, 2] <= b[:, 0]) | (b[:, 3] <= b[:, 1]))[0]
    if len(bad):
        raise ValueError(f"{name} must have x1 > x0 and y1 > y0, got {b[bad[0]].tolist()} in row {bad[0]}")
    return np.ascontiguousarray(b)


class HOGPedestrianDetector:
    """HOG pedestrian detector. ``HOGPedestrianDetector()`` with the defaults, ``HOGPedestrianDetector(cfg)``
    or keyword fields of :class:`HOGConfig`. Images are uint8 (H, W) grey or (H, W, 3) colour (any channel
    order), C-contiguous. Calls release the GIL; the work is spread over ``holoscene.set_num_threads``."""

    category = "pedestrian"
    source = "hog"

    def __init__(self, config: HOGConfig | None = None, **kwargs) -> None:
        if config is None:
            config = HOGConfig(**kwargs)
        elif kwargs:
            raise ValueError("pass either config or keyword parameters, not both")
        if not isinstance(config, HOGConfig):
            raise ValueError(f"config must be a HOGConfig, got {type(config).__name__}")
        self.config = config.validate()
        self._det = _det.HOGPedestrianDetector(config._to_core())
        self._local: dict = {}  # detect_around's narrow-scale detectors, by scale range

    @staticmethod
    def _result(d: dict) -> HOGResult:
        return HOGResult(boxes=np.asarray(d["boxes"]), windows=np.asarray(d["windows"]),
                         svm_scores=np.asarray(d["svm_scores"]), scores=np.asarray(d["scores"]))

    def detect_arrays(self, image: np.ndarray) -> HOGResult:
        """Full-image search as arrays (after the threshold and NMS, best first)."""
        image = _image(image)
        self._check_pyramid_budget(image)
        return self._result(self._det.detect(image))

    def _check_pyramid_budget(self, image: np.ndarray) -> None:
        """The largest pyramid level (the image resampled by ``upscale``, or by the scale where a window holds a
        ``min_height`` person if that is smaller) with HOG's gradient buffers (~16 bytes a pixel), checked
        before the C++ resamples: ``upscale`` 400 with ``min_height`` 0.1 asked for a 256,000-pixel-wide level."""
        c = self.config
        s = min(c.upscale, 128.0 * hog_window_geometry()["height_fraction"] / c.min_height)
        h, w = image.shape[:2]
        ch = image.shape[2] if image.ndim == 3 else 1
        check_memory(f"HOG detect (upscale={c.upscale:g}, min_height={c.min_height:g}): the largest pyramid level "
                     f"of {round(w * s)} x {round(h * s)} px", float(round(w * s)) * round(h * s) * (ch + 16))

    def detect(self, image: np.ndarray) -> list[Detection]:
        """Pedestrians in the whole image (multi-scale search), best first."""
        return self.detect_arrays(image).detections()

    def score_windows(self, image: np.ndarray, boxes: np.ndarray) -> HOGResult:
        """Score every candidate box (N, 4) (tight person boxes, pixels): one row per box in input order,
        no threshold, no NMS."""
        return self._result(self._det.score_windows(_image(image), _boxes(boxes)))

    def detect_windows(self, image: np.ndarray, boxes: np.ndarray) -> list[Detection]:
        """Pedestrians among the candidate boxes (N, 4) (hypothesis mode): scored, thresholded, NMS, best
        first. The returned boxes are the model's tight boxes of the same height and centre as the inputs."""
        return self._result(self._det.detect_windows(_image(image), _boxes(boxes))).detections()

    def detect_around(self, image: np.ndarray, boxes: np.ndarray, *, margin: float = 0.35,
                      scale_range: tuple[float, float] = (0.85, 1.2),
                      hit_threshold: float | None = None, scale_step: float | None = None,
                      merge_scale: float = 1.25) -> list[Detection]:
        """Pedestrians near imprecise candidate boxes (N, 4), such as stereo hypotheses: HOG's score falls
        steeply off the exact window (a box at IoU 0.95 with the person can score below threshold), so each
        box's neighbourhood (``margin`` x its height left and right, 0.2 x above and below) is resampled so that
        the box's height becomes the model's person height and searched over ``scale_range`` of it (the
        config's stride, person sizes and calibration; ``hit_threshold`` defaults to the config's: a stereo
        hypothesis is itself evidence, so a lower one is reasonable here; ``scale_step`` the ratio between the
        searched scales, default the config's). Neighbourhoods that overlap, of boxes whose heights differ by at
        most ``merge_scale`` (1: only equal heights), are searched once as their bounding region, over the union
        of their scale ranges (:func:`merge_search_regions`): wide obstacles give many overlapping windows.
        Detections of all regions, mapped back, NMS, best first."""
        img = _image(image)
        cand = _boxes(boxes)
        lo, hi = (float(v) for v in scale_range)
        if not 0 < lo < 1 < hi or not 0 <= margin <= 2:
            raise ValueError(f"need 0 < scale_range[0] < 1 < scale_range[1] and margin in [0, 2], got "
                             f"{scale_range} and {margin}")
        if isinstance(merge_scale, bool) or not isinstance(merge_scale, (int, float, np.integer, np.floating)):
            raise ValueError(f"merge_scale must be a number, got {type(merge_scale).__name__}")
        if not merge_scale >= 1:
            raise ValueError(f"merge_scale must be >= 1, got {merge_scale}")
        c = self.config
        step = c.scale_step if scale_step is None else number(scale_step, "scale_step")
        if not step > 1:
            raise ValueError(f"scale_step must be > 1, got {scale_step}")
        thr = c.hit_threshold if hit_threshold is None else float(hit_threshold)
        h = cand[:, 3] - cand[:, 1]
        # the config's person sizes hold here too (tiny boxes upsampled give false alarms)
        ok = h * hi >= c.min_height
        if c.max_height is not None:
            ok &= h * lo <= c.max_height
        H, W = img.shape[:2]
        regions = merge_search_regions(cand[ok], (W, H), margin, (lo, hi), merge_scale)
        # Resample so the box is a little taller than the model's person (93 px of the 128 px window): the
        # full-image mode sees small people upscaled too, and HOG scores a sharper-than-minimal person higher.
        person = 1.15 * 128.0 * hog_window_geometry()["height_fraction"]
        import cv2

        found_boxes, found_scores = [], []
        for rx0, ry0, rx1, ry1, href, rlo, rhi in regions:
            rx0, ry0, rx1, ry1 = int(rx0), int(ry0), int(rx1), int(ry1)
            s = person / href
            if round((rx1 - rx0) * s) < 1 or round((ry1 - ry0) * s) < 1:
                continue  # the region shrinks to nothing (cv2.resize raised on the empty size)
            crop = np.ascontiguousarray(cv2.resize(img[ry0:ry1, rx0:rx1], None, fx=s, fy=s,
                                                   interpolation=cv2.INTER_LINEAR))
            r = self._result(self._local_detector(rlo, rhi, thr, step, person).detect(crop))
            if len(r):
                found_boxes.append(r.boxes / s + [rx0, ry0, rx0, ry0])
                found_scores.append(r.scores)
        if not found_boxes:
            return []
        b, sc = np.concatenate(found_boxes), np.concatenate(found_scores)
        keep = non_maximum_suppression(b, sc, self.config.nms_iou)
        return HOGResult(boxes=b[keep], windows=b[keep], svm_scores=sc[keep], scores=sc[keep]).detections()

    def _local_detector(self, lo: float, hi: float, thr: float, step: float, person: float):
        """detect_around's narrow-scale detector (people of ``lo``..``hi`` x ``person`` px in the resampled
        region, no upscale; windows reach the config's ``border`` past the region, as in the full-image mode:
        with 8 px, people at the image's left and right edges were missed), cached by its parameters."""
        key = (lo, hi, thr, step)
        local = self._local.get(key)
        if local is None:
            c = self.config
            local = self._local[key] = _det.HOGPedestrianDetector(HOGConfig(
                upscale=1.0, scale_step=step, stride=c.stride, border=c.border, hit_threshold=thr,
                nms_iou=c.nms_iou, min_height=person * lo, max_height=person * hi,
                calibration_slope=c.calibration_slope, calibration_offset=c.calibration_offset)._to_core())
        return local


def merge_search_regions(boxes: np.ndarray, image_size: tuple[int, int], margin: float,
                         scale_range: tuple[float, float], merge_scale: float) -> list[tuple]:
    """The regions :meth:`HOGPedestrianDetector.detect_around` searches for ``boxes`` (N, 4):
    ``(x0, y0, x1, y1, ref_height, lo, hi)``, people of ``lo * ref_height`` .. ``hi * ref_height`` px in
    the image region ``[x0, x1) x [y0, y1)``. Each box's own region is its neighbourhood (``margin`` x its
    height left and right, 0.2 x above and below, clipped to the image) and its scale range ``scale_range`` of
    its height. Greedily, tallest box first, a box joins a region when its own region overlaps it, its height
    is within ``merge_scale`` of the region's smallest and largest, and the joined bounding region is no larger
    than the two apart (merging never searches more pixels). A region's reference height is the geometric
    mean of its extreme heights; ``lo``/``hi`` cover every member's range, rounded outwards to 1/40 (the
    local detectors are cached by them)."""
    W, H = image_size
    lo, hi = scale_range
    out: list[list[float]] = []  # x0, y0, x1, y1, hmin, hmax
    for x0, y0, x1, y1 in boxes[np.argsort(-(boxes[:, 3] - boxes[:, 1]), kind="stable")]:
        h = y1 - y0
        r = [max(0.0, np.floor(x0 - margin * h)), max(0.0, np.floor(y0 - 0.2 * h)),
             min(float(W), np.ceil(x1 + margin * h)), min(float(H), np.ceil(y1 + 0.2 * h)), h, h]
        if r[2] - r[0] < 2 or r[3] - r[1] < 2 or h <= 0:
            continue
        area = (r[2] - r[0]) * (r[3] - r[1])
        for g in out:
            if max(g[5], h) > merge_scale * min(g[4], h):
                continue
            ix = min(g[2], r[2]) - max(g[0], r[0])
            iy = min(g[3], r[3]) - max(g[1], r[1])
            if ix <= 0 or iy <= 0:
                continue
            ux0, uy0, ux1, uy1 = min(g[0], r[0]), min(g[1], r[1]), max(g[2], r[2]), max(g[3], r[3])
            if (ux1 - ux0) * (uy1 - uy0) <= (g[2] - g[0]) * (g[3] - g[1]) + area:
                g[:] = [ux0, uy0, ux1, uy1, min(g[4], h), max(g[5], h)]
                break
        else:
            out.append(r)
    res = []
    for x0, y0, x1, y1, hmin, hmax in out:
        href = float(np.sqrt(hmin * hmax))
        res.append((x0, y0, x1, y1, href, np.floor(40 * lo * hmin / href) / 40, np.ceil(40 * hi * hmax / href) / 40))
    return res
