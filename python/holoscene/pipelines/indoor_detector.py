"""An ONNX detector as the indoor pipeline's detection source (``holoscene indoor SEQ_DIR --model M.onnx``).

The YOLOv5 / YOLOv8 model (:class:`holoscene.detect.ONNXDetector`: letterbox, decode, score threshold
``onnx.conf``, class-wise NMS) runs on every colour frame in place of the sequence's ``detections/``.
Class names come from ``class_names`` (a file, one per line) or else from the model's own ``names`` metadata
(what Ultralytics exports write: ``{0: 'person', 1: 'bicycle', ...}``, or a JSON list), read with the
``onnx`` package. Each name becomes a scene-graph category by ``class_map`` (name -> category; an empty
category drops the class) or else by :func:`holoscene.scenegraph.attributes.canonical_category` (lower case,
synonyms such as ``couch`` -> ``sofa``, ``dining table`` -> ``table``, spaces as underscores); a category the
S-AOG priors never saw keeps its detection score as its MAP posterior (docs/labelled_scenes.md). The per-frame
detections are written into a scratch folder that the later stages read.
"""
from __future__ import annotations

import ast
import json
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from ..config import Config, option
from ..detect.detection import write_detections
from ..detect.onnx import ONNXDetector, ONNXDetectorConfig, read_class_names
from ..io.tum_rgbd import load_rgb, read_tum_rgbd
from ..scenegraph.attributes import canonical_category

__all__ = ["IndoorDetectorConfig", "model_class_names", "build_detector", "detector_stage"]


@dataclass
class IndoorDetectorConfig(Config):
    """The ONNX detection source of ``holoscene indoor`` (off while ``model`` is null)."""

    model: str | None = option(None, doc="ONNX detector (YOLOv5/YOLOv8) run on every colour frame instead of "
                                         "the sequence's detections/")
    class_names: str | None = option(None, doc="class names file, one per line (null: the model's 'names' "
                                               "metadata)")
    class_map: dict[str, str] = option(default_factory=dict, doc="model class -> scene-graph category ('' drops "
                                                                 "the class); others by canonical_category")
    onnx: ONNXDetectorConfig = field(default_factory=ONNXDetectorConfig)


def _parse_names(text: str, where: str) -> list[str]:
    try:
        v = json.loads(text)
    except ValueError:
        try:
            v = ast.literal_eval(text)
        except (ValueError, SyntaxError):
            raise ValueError(f"{where}: 'names' metadata is neither JSON nor a Python literal") from None
    if isinstance(v, dict):
        try:
            items = sorted((int(k), n) for k, n in v.items())
        except (TypeError, ValueError):
            raise ValueError(f"{where}: 'names' metadata keys must be class ids") from None
        if [k for k, _ in items] != list(range(len(items))):
            raise ValueError(f"{where}: 'names' metadata must number the classes 0..{len(items) - 1}")
        v = [n for _, n in items]
    if not isinstance(v, list) or not v or not all(isinstance(n, str) and n.strip() for n in v):
        raise ValueError(f"{where}: 'names' metadata must be a non-empty list or id -> name map of strings")
    return [n.strip() for n in v]


def model_class_names(path: str | Path) -> list[str]:
    """Class names from the ONNX model's ``names`` metadata (errors name --model)."""
    where = f"--model {str(path)!r}"
    try:
        import onnx
    except ImportError:
        raise ValueError(f"{where}: reading class names from the model needs the onnx package "
                         "(pip install onnx), or give --class-names") from None
    try:
        m = onnx.load(str(path), load_external_data=False)
    except Exception as exc:  # protobuf's DecodeError and friends: the file is no ONNX model
        raise ValueError(f"{where}: not a readable ONNX model ({type(exc).__name__}: {exc})") from None
    if not m.HasField("graph"):  # an empty (or all-unknown-fields) file parses as an empty ModelProto
        raise ValueError(f"{where}: not a readable ONNX model (no graph; empty or truncated file?)")
    props = {p.key: p.value for p in m.metadata_props}
    if "names" not in props:
        raise ValueError(f"{where}: the model has no 'names' metadata; give --class-names FILE")
    return _parse_names(props["names"], where)


def build_detector(cfg: IndoorDetectorConfig) -> tuple[ONNXDetector, list[str]]:
    """The ONNX detector of ``cfg`` and the scene-graph category of each of its classes ('' = dropped)."""
    p = Path(cfg.model)
    if not p.is_file():
        raise OSError(f"--model: {str(p)!r} is not a file (an ONNX YOLOv5/YOLOv8 model is needed)")
    names = read_class_names(cfg.class_names) if cfg.class_names else model_class_names(p)
    try:
        det = ONNXDetector(p, names, cfg.onnx)
    except (OSError, ValueError) as exc:
        raise type(exc)(f"--model: {exc}") from None
    return det, [cfg.class_map[n] if n in cfg.class_map else canonical_category(n) for n in names]


def detector_stage(sequence: Path, scratch: Path, cfg: IndoorDetectorConfig, max_frames: int | None,
                   progress=None) -> tuple[Path, float, dict]:
    """Run the detector on the sequence's colour frames: (folder of ``<t>.json``, seconds, summary).
    ``progress``: optional wrapper of the frame iterator (a progress bar)."""
    t0 = time.perf_counter()
    det, categories = build_detector(cfg)
    index = {n: i for i, n in enumerate(det.classes)}
    seq = read_tum_rgbd(sequence)
    frames = seq.frames[:max_frames] if max_frames else seq.frames
    out = scratch / "onnx"
    out.mkdir(parents=True, exist_ok=True)
    counts: Counter = Counter()
    unreadable = 0
    for fr in (progress(frames) if progress else frames):
        try:
            rgb = load_rgb(fr.rgb_path)
        except OSError:
            unreadable += 1  # the scene-graph stage skips (and reports) the frame as well
            continue
        dets = []
        for d in det.detect(rgb):
            d.category = categories[index[d.category]]
            if d.category:
                dets.append(d)
                counts[d.category] += 1
        write_detections(out / f"{fr.rgb_path.stem}.json", dets)
    seconds = time.perf_counter() - t0
    return out, seconds, {"model": str(cfg.model), "layout": det.layout, "classes": len(det.classes),
                          "frames": len(frames) - unreadable, "unreadable_frames": unreadable,
                          "detections": dict(sorted(counts.items())),
                          "ms_per_frame": round(1000 * seconds / max(len(frames) - unreadable, 1), 2)}
