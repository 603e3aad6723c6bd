"""Labelled scenes: images with objects (category, box) for learning the context model's priors.

File format (JSON, documented in docs/labelled_scenes.md)::

    {"format": "holoscene.labelled_scenes", "version": 1,
     "scenes": [{"id": "street21/000000", "image_size": [W, H],
                 "objects": [{"category": "vehicle", "box": [x0, y0, x1, y1]}, ...]}, ...]}

:func:`scenes_from_street` converts the street simulator's ``labels/`` (objects and background regions) with
:data:`STREET_CLASS_MAP`; :func:`scenes_from_indoor` the indoor simulator's ``gt/boxes2d/`` (the scene-graph
vocabulary as it is); :func:`scenes_from_visual_genome` imports Visual Genome's ``objects.json``.
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping

from ..io.atomic import atomic_write_bytes
from ..io.jsonfile import read_json

__all__ = ["SceneObject", "LabelledScene", "STREET_CLASS_MAP", "SCENES_FORMAT", "SCENES_VERSION", "load_scenes",
           "write_scenes", "scenes_from_street", "scenes_from_indoor", "scenes_from_visual_genome",
           "read_scenes_or_street"]

SCENES_FORMAT = "holoscene.labelled_scenes"
SCENES_VERSION = 1

#: Street simulator classes -> context classes (poles are not a context class and are dropped).
STREET_CLASS_MAP: dict[str, str] = {
    "car": "vehicle", "van": "vehicle", "truck": "vehicle", "bus": "vehicle", "pedestrian": "pedestrian",
    "tree": "tree", "grass": "tree", "building": "building", "road": "road", "sidewalk": "sidewalk", "sky": "sky"}


def _box(v: Any, where: str) -> tuple[float, float, float, float]:
    if not isinstance(v, (list, tuple)) or len(v) != 4:
        raise ValueError(f"{where}: box must be [x0, y0, x1, y1], got {v!r}")
    try:
        b = tuple(float(x) for x in v)
    except (TypeError, ValueError):
        raise ValueError(f"{where}: box must hold numbers, got {v!r}") from None
    if not all(math.isfinite(x) for x in b) or b[2] <= b[0] or b[3] <= b[1]:
        raise ValueError(f"{where}: box must be finite with x1 > x0 and y1 > y0, got {list(v)}")
    return b  # type: ignore[return-value]


@dataclass(frozen=True)
class SceneObject:
    """One labelled object: its class and its box [x0, y0, x1, y1] in pixels."""

    category: str
    box: tuple[float, float, float, float]


@dataclass
class LabelledScene:
    """One labelled image."""

    id: str
    image_size: tuple[int, int]  # (width, height)
    objects: list[SceneObject] = field(default_factory=list)

    def categories(self) -> set[str]:
        """The categories present in the scene."""
        return {o.category for o in self.objects}

    def to_dict(self) -> dict:
        """The scene as JSON-ready data (boxes rounded to 1e-3 px)."""
        return {"id": self.id, "image_size": list(self.image_size),
                "objects": [{"category": o.category, "box": [round(v, 3) for v in o.box]} for o in self.objects]}

    @classmethod
    def from_dict(cls, d: Any, where: str = "scene") -> "LabelledScene":
        """A scene from ``to_dict``'s form; ValueError naming ``where`` and the field."""
        if not isinstance(d, Mapping):
            raise ValueError(f"{where} must be an object, got {type(d).__name__}")
        size = d.get("image_size")
        if (not isinstance(size, (list, tuple)) or len(size) != 2
                or not all(isinstance(v, (int, float)) and 0 < v < 2**31 for v in size)):
            raise ValueError(f"{where}: image_size must be [width, height] in (0, 2**31), got {size!r}")
        objs = d.get("objects", [])
        if not isinstance(objs, list):
            raise ValueError(f"{where}: objects must be a list, got {type(objs).__name__}")
        out = []
        for i, o in enumerate(objs):
            w = f"{where}.objects[{i}]"
            if not isinstance(o, Mapping) or not isinstance(o.get("category"), str) or not o["category"]:
                raise ValueError(f"{w}: must be an object with a non-empty 'category', got {o!r}")
            out.append(SceneObject(o["category"], _box(o.get("box"), w)))
        return cls(str(d.get("id", where)), (int(size[0]), int(size[1])), out)


def write_scenes(path: str | os.PathLike, scenes: Iterable[LabelledScene]) -> Path:
    """Write labelled scenes as JSON (atomic)."""
    doc = {"format": SCENES_FORMAT, "version": SCENES_VERSION, "scenes": [s.to_dict() for s in scenes]}
    atomic_write_bytes(path, (json.dumps(doc, separators=(",", ":")) + "\n").encode())
    return Path(path)


def load_scenes(path: str | os.PathLike) -> list[LabelledScene]:
    """Read a labelled-scenes JSON file (format above)."""
    p = Path(path)
    doc = read_json(p, "labelled scenes")
    if not isinstance(doc, dict) or doc.get("format") != SCENES_FORMAT:
        raise ValueError(f"labelled scenes {p}: 'format' must be {SCENES_FORMAT!r}, got "
                         f"{doc.get('format') if isinstance(doc, dict) else type(doc).__name__!r}")
    if doc.get("version") != SCENES_VERSION:
        raise ValueError(f"labelled scenes {p}: unsupported version {doc.get('version')!r} "
                         f"(this holoscene reads {SCENES_VERSION})")
    rows = doc.get("scenes")
    if not isinstance(rows, list):
        raise ValueError(f"labelled scenes {p}: 'scenes' must be a list")
    return [LabelledScene.from_dict(r, f"{p.name}: scenes[{i}]") for i, r in enumerate(rows)]


def street_frame_objects(labels: Mapping, class_map: Mapping[str, str] | None = None,
                         min_size: float = 2.0) -> list[SceneObject]:
    """Context-class objects of one street ``labels/NNNNNN.json``: objects by their visible box (fully
    occluded ones skipped) and the background regions, classes mapped by ``class_map``."""
    cmap = STREET_CLASS_MAP if class_map is None else class_map
    out = []
    for r in list(labels.get("objects", [])) + list(labels.get("regions", [])):
        cls = cmap.get(r.get("class", r.get("category")))
        box = r.get("box_visible", r.get("box")) if "box_visible" in r else r.get("box")
        if cls is None or box is None or box[2] - box[0] < min_size or box[3] - box[1] < min_size:
            continue
        out.append(SceneObject(cls, tuple(float(v) for v in box)))  # type: ignore[arg-type]
    return out


def scenes_from_street(seq_dir: str | os.PathLike, class_map: Mapping[str, str] | None = None,
                       min_size: float = 2.0) -> list[LabelledScene]:
    """Labelled scenes of a simulated street sequence (``holoscene sim street``), one per frame."""
    d = Path(seq_dir)
    files = sorted((d / "labels").glob("*.json"))
    if not files:
        raise OSError(f"seq_dir {d} has no labels/*.json (not a street sequence?)")
    out = []
    for f in files:
        lab = json.loads(f.read_text())
        if "regions" not in lab:
            raise ValueError(f"{f}: no 'regions' (written by an older simulator); regenerate the sequence")
        w, h = lab["image_size"]
        objs = street_frame_objects(lab, class_map, min_size)
        out.append(LabelledScene(f"{d.name}/{f.stem}", (int(w), int(h)), objs))
    return out


def scenes_from_indoor(seq_dir: str | os.PathLike, min_size: float = 2.0,
                       max_occlusion: float = 0.9) -> list[LabelledScene]:
    """Labelled scenes of a simulated indoor sequence (``holoscene sim indoor``), one per frame: the visible
    (modal) 2D box of every object in view from ``gt/boxes2d/<t>.json``, categories as the simulator names
    them. Boxes with a side under ``min_size`` px or more occluded than ``max_occlusion`` (the simulated
    detector never reports those) are left out; the image size is ``intrinsics.json``'s."""
    d = Path(seq_dir)
    files = sorted((d / "gt" / "boxes2d").glob("*.json"))
    if not files:
        raise OSError(f"seq_dir {d} has no gt/boxes2d/*.json (not an indoor sequence?)")
    intr = read_json(d / "intrinsics.json", "intrinsics")
    try:
        size = (int(intr["width"]), int(intr["height"]))
    except (KeyError, TypeError, ValueError):
        raise ValueError(f"{d / 'intrinsics.json'}: needs integer 'width' and 'height'") from None
    out = []
    for f in files:
        rows = read_json(f, "2D ground truth")
        if not isinstance(rows, list):
            raise ValueError(f"{f}: expected a list of boxes, got {type(rows).__name__}")
        objs = []
        for i, r in enumerate(rows):
            if not isinstance(r, Mapping) or not isinstance(r.get("category"), str):
                raise ValueError(f"{f}: [{i}] must be an object with a 'category', got {r!r:.80}")
            b = _box(r.get("box"), f"{f}: [{i}]")
            if b[2] - b[0] < min_size or b[3] - b[1] < min_size or float(r.get("occlusion", 0.0)) > max_occlusion:
                continue
            objs.append(SceneObject(r["category"], b))
        out.append(LabelledScene(f"{d.name}/{f.stem}", size, objs))
    return out


def scenes_from_visual_genome(objects_path: str | os.PathLike, image_data_path: str | os.PathLike | None = None,
                              class_map: Mapping[str, str] | None = None) -> list[LabelledScene]:
    """Labelled scenes from Visual Genome's ``objects.json`` (a list of ``{"image_id", "objects": [{"x", "y",
    "w", "h", "names": [...]}]}``). The category is the object's first name, lower-cased, then mapped by
    ``class_map`` (names it lacks are dropped; None keeps every name). Image sizes come from
    ``image_data.json`` (``[{"image_id", "width", "height"}]``) when given, else the extent of the image's
    boxes stands in."""
    def read(path):
        return read_json(path, "Visual Genome file")

    rows = read(objects_path)
    if not isinstance(rows, list):
        raise ValueError(f"{objects_path}: Visual Genome objects must be a list of images, got {type(rows).__name__}")
    sizes = {}
    if image_data_path is not None:
        for r in read(image_data_path):
            sizes[r["image_id"]] = (int(r["width"]), int(r["height"]))
    out = []
    for i, img in enumerate(rows):
        if not isinstance(img, Mapping) or "objects" not in img:
            raise ValueError(f"{objects_path}: image [{i}] must be an object with 'objects', got {img!r:.80}")
        objs = []
        for k, o in enumerate(img["objects"]):
            names = o.get("names") or ([o["name"]] if "name" in o else [])
            if not names:
                continue
            name = str(names[0]).strip().lower()
            cls = name if class_map is None else class_map.get(name)
            if cls is None or o.get("w", 0) <= 0 or o.get("h", 0) <= 0:
                continue
            box = _box([o["x"], o["y"], o["x"] + o["w"], o["y"] + o["h"]], f"{objects_path}: image [{i}] object [{k}]")
            objs.append(SceneObject(cls, box))
        iid = img.get("image_id", img.get("id", i))
        size = sizes.get(iid) or (int(math.ceil(max([o.box[2] for o in objs], default=1))),
                                  int(math.ceil(max([o.box[3] for o in objs], default=1))))
        out.append(LabelledScene(str(iid), size, objs))
    return out


def read_scenes_or_street(source: str | os.PathLike) -> list[LabelledScene]:
    """A labelled-scenes JSON file, a street sequence directory or an indoor one (it has ``gt/boxes2d/``)."""
    p = Path(source)
    if p.is_dir():
        return scenes_from_indoor(p) if (p / "gt" / "boxes2d").is_dir() else scenes_from_street(p)
    if not p.exists():
        raise OSError(f"scenes {p} does not exist (a labelled-scenes JSON, a street or an indoor sequence "
                      "directory)")
    return load_scenes(p)
