"""Learned object detectors: YOLOv5 / YOLOv8 ONNX exports run through OpenCV DNN (C++ core,
``holoscene._core.detect``). Nothing is downloaded: the model file and the class names are the caller's.

The image is letterboxed to a square ``input_size`` (aspect kept, grey 114 padding, centred), given to the
network as RGB scaled by 1/255, and the output decoded:

- YOLOv5 layout ``[1, N, 5 + nc]``: rows ``cx, cy, w, h, objectness, class scores``; score = objectness x
  class score;
- YOLOv8 layout ``[1, 4 + nc, N]``: columns ``cx, cy, w, h, class scores``; score = class score.

``layout="auto"`` decides from the output shape ``[1, A, B]``: the longer axis holds the candidates (a
detector has far more candidates than attributes), so ``A > B`` is YOLOv5 and ``B > A`` is YOLOv8; ``A == B``
is ambiguous and must be set explicitly. Any other shape (rank, batch != 1, no class column) is rejected when
the model is loaded. Each candidate keeps its best class; candidates with score >= ``conf`` are kept, their
boxes mapped back to the original image (letterbox undone, clipped), then class-wise NMS drops a box whose
IoU with a higher-scored box of the same class is > ``iou``. Scores must be sigmoid outputs in [0, 1].
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, Sequence

import numpy as np

from .. import _core
from ..config import Config
from .detection import Detection

__all__ = ["ONNXDetector", "ONNXDetectorConfig", "YoloLayout", "decode_yolo", "letterbox", "read_class_names"]

YoloLayout = Literal["auto", "v5", "v8"]
_det = _core.detect
_CORE_DEFAULTS = _det.ONNXDetectorConfig()


@dataclass
class ONNXDetectorConfig(Config):
    """Settings of :class:`ONNXDetector`. The C++ core owns the range rules and checks them when the config
    is built (``input_size`` in [32, 8192], ``conf`` and ``iou`` in [0, 1])."""

    input_size: int = _CORE_DEFAULTS.input_size
    conf: float = round(float(_CORE_DEFAULTS.conf), 6)  # the C++ float, as the decimal it was written as
    iou: float = round(float(_CORE_DEFAULTS.iou), 6)
    layout: YoloLayout = _CORE_DEFAULTS.layout  # type: ignore[assignment]

    def check(self) -> None:
        self._to_core()

    def _to_core(self):
        c = _det.ONNXDetectorConfig()
        c.input_size = self.input_size
        c.conf = self.conf
        c.iou = self.iou
        c.layout = self.layout
        c.validate()
        return c


def read_class_names(path: str | os.PathLike) -> list[str]:
    """Class names from a text file, one per line (surrounding spaces stripped; blank lines at the end are
    ignored, blank lines in between are an error). OSError if unreadable, ValueError naming the file
    and line otherwise."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise OSError(f"cannot read class names {str(p)!r}: {getattr(exc, 'strerror', None) or exc}") from None
    lines = [ln.strip() for ln in text.splitlines()]
    while lines and not lines[-1]:
        lines.pop()
    for i, name in enumerate(lines):
        if not name:
            raise ValueError(f"{p}: line {i + 1} is empty (one class name per line)")
    if not lines:
        raise ValueError(f"{p}: no class names (one per line)")
    return lines


def _class_list(classes: str | os.PathLike | Sequence[str]) -> list[str]:
    if isinstance(classes, (str, os.PathLike)):
        return read_class_names(classes)
    try:
        names = list(classes)
    except TypeError:
        raise ValueError(f"classes must be a path or a list of names, got {type(classes).__name__}") from None
    for i, n in enumerate(names):
        if not isinstance(n, str) or not n:
            raise ValueError(f"classes[{i}] must be a non-empty string, got {n!r}")
    if not names:
        raise ValueError("classes must not be empty")
    return names


def letterbox(image: np.ndarray, input_size: int = 640) -> tuple[np.ndarray, "_core.detect.Letterbox"]:
    """The letterboxed ``(input_size, input_size, 3)`` uint8 image of an (H, W, 3) uint8 image and its
    geometry (``scale``, ``pad_x``, ``pad_y``, ``resized_width``, ``resized_height``)."""
    if not isinstance(image, np.ndarray):
        raise ValueError(f"image must be a numpy array, got {type(image).__name__}")
    if image.ndim < 2:
        raise ValueError(f"image must have shape (H, W, 3), got {image.shape}")
    lb = _det.make_letterbox(int(image.shape[1]), int(image.shape[0]), int(input_size))
    return np.asarray(_det.apply_letterbox(image, lb)), lb


def decode_yolo(output: np.ndarray, image_size: tuple[int, int], input_size: int = 640,
                conf: float = 0.25, iou: float = 0.45, layout: YoloLayout = "auto",
                classes: Sequence[str] | None = None) -> list[Detection]:
    """Decode a raw detector output for an image of ``image_size = (width, height)`` that was letterboxed to
    ``input_size`` (the step :meth:`ONNXDetector.detect` runs after the forward pass; no network needed).
    ``output`` is float32 ``(1, N, 5 + nc)`` or ``(1, 4 + nc, N)``. Categories are ``classes[class_id]``,
    or the class id as a string without ``classes``."""
    cfg = ONNXDetectorConfig(input_size=input_size, conf=conf, iou=iou, layout=layout)
    w, h = image_size
    lb = _det.make_letterbox(int(w), int(h), cfg.input_size)
    if not isinstance(output, np.ndarray):
        raise ValueError(f"output must be a numpy array, got {type(output).__name__}")
    raw = _det.decode_yolo(output, lb, cfg.conf, cfg.iou, cfg.layout)
    names = None if classes is None else _class_list(classes)
    return [_to_detection(r, names) for r in raw]


def _to_detection(raw: tuple, names: list[str] | None) -> Detection:
    cid, score, box = raw
    if names is not None and not 0 <= cid < len(names):
        raise ValueError(f"class id {cid} has no name ({len(names)} classes given)")
    return Detection(category=names[cid] if names is not None else str(cid), score=float(score),
                     box=box, source="onnx")


class ONNXDetector:
    """A YOLOv5 / YOLOv8 ONNX model (see the module docstring).

    ``ONNXDetector("yolov8n.onnx", classes="coco.names")`` or with a list of names and an
    :class:`ONNXDetectorConfig`. The model is loaded and run once on a blank input when the detector is
    built, so a missing file raises OSError, and a file that is no loadable model, that does not run at
    ``input_size`` or whose output is neither layout raises ValueError, each naming the path; the number of
    class names must match the model's number of classes. ``detect`` serialises calls and releases the GIL.
    """

    def __init__(self, model_path: str | os.PathLike, classes: str | os.PathLike | Sequence[str],
                 config: ONNXDetectorConfig | None = None) -> None:
        if config is None:
            config = ONNXDetectorConfig()
        if not isinstance(config, ONNXDetectorConfig):
            raise ValueError(f"config must be an ONNXDetectorConfig, got {type(config).__name__}")
        if not isinstance(model_path, (str, os.PathLike)):
            raise ValueError(f"model_path must be a path, got {type(model_path).__name__}")
        self.config = config.validate()
        self.classes = _class_list(classes)
        self.model_path = Path(model_path)
        self._det = _det.ONNXDetector(os.fspath(model_path), config._to_core())
        if self._det.num_classes != len(self.classes):
            raise ValueError(f"classes: the model {str(self.model_path)!r} has {self._det.num_classes} classes, "
                             f"got {len(self.classes)} names")

    @property
    def layout(self) -> str:
        """The output layout in use (``"v5"`` or ``"v8"``, resolved from the output shape under ``auto``)."""
        return str(self._det.layout)

    @property
    def num_classes(self) -> int:
        """Number of classes the model outputs."""
        return int(self._det.num_classes)

    def detect(self, image: np.ndarray) -> list[Detection]:
        """Detections in an (H, W, 3) RGB (or (H, W) grey) uint8 C-contiguous image, highest score first;
        boxes in the image's pixels, ``source="onnx"``. ValueError for another dtype or shape."""
        if not isinstance(image, np.ndarray):
            raise ValueError(f"image must be a numpy array, got {type(image).__name__}")
        return [_to_detection(r, self.classes) for r in self._det.detect(image)]

    def forward(self, image: np.ndarray) -> np.ndarray:
        """The raw network output for ``image`` (letterboxed as in :meth:`detect`), before decoding."""
        if not isinstance(image, np.ndarray):
            raise ValueError(f"image must be a numpy array, got {type(image).__name__}")
        out, _ = self._det.forward(image)
        return np.asarray(out)
