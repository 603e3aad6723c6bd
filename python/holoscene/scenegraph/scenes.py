"""Labelled indoor scenes: the training data of the S-AOG priors (docs/labelled_scenes.md).

A labelled scene is one room: its scene type, its objects (category + attributes) and the relations between
them (indices into the objects). Versioned JSON (``"format": "holoscene.labelled_scenes", "version": 1``),
read and written here; :func:`scenes_from_graph` turns a scene graph (e.g. the indoor simulator's
``gt_graph.json``) into one labelled scene per room.
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from typing import Any, Iterable

from ..io.atomic import atomic_write
from ..io.jsonfile import read_json
from .attributes import canonical_category, color_name
from .model import RELATION_TYPES, SCENE_TYPES, SceneGraph, relation_type_of

__all__ = ["SCENES_FORMAT", "SCENES_VERSION", "LabelledObject", "LabelledRelation", "LabelledScene",
           "scenes_to_dict", "scenes_from_dict", "read_scenes", "write_scenes", "scenes_from_graph"]

SCENES_FORMAT = "holoscene.labelled_scenes"
SCENES_VERSION = 1


@dataclass
class LabelledObject:
    """One object of a labelled scene: category, attributes and, when labelled, its box extents ``size`` (x, y, z
    in metres, z up; the order of the two horizontal ones does not matter)."""
    category: str
    attributes: dict[str, Any] = field(default_factory=dict)
    size: tuple[float, float, float] | None = None


@dataclass
class LabelledRelation:
    """``subject <type> object`` (the scene graph's directions: support from the supported object to its
    supporter, parent from the part to the container)."""

    subject: int
    object: int
    type: str
    specific: str | None = None


@dataclass
class LabelledScene:
    """A labelled scene: id, scene type, objects and relations between them."""
    id: str
    scene_type: str
    objects: list[LabelledObject] = field(default_factory=list)
    relations: list[LabelledRelation] = field(default_factory=list)

    def __post_init__(self) -> None:
        where = f"scene {self.id!r}"
        if self.scene_type not in SCENE_TYPES:
            raise ValueError(f"{where}.scene_type: expected one of {list(SCENE_TYPES)}, got {self.scene_type!r}")
        for i, o in enumerate(self.objects):
            if not isinstance(o.category, str) or not o.category:
                raise ValueError(f"{where}.objects[{i}].category: expected a non-empty string, got {o.category!r}")
            if not isinstance(o.attributes, dict):
                raise ValueError(f"{where}.objects[{i}].attributes: expected an object, got {o.attributes!r}")
            if o.size is not None:
                sz = o.size
                if (not isinstance(sz, (list, tuple)) or len(sz) != 3
                        or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                                   and v > 0 for v in sz)):
                    raise ValueError(f"{where}.objects[{i}].size: expected 3 extents > 0 (m), got {sz!r}")
                o.size = tuple(float(v) for v in sz)
        n = len(self.objects)
        for i, r in enumerate(self.relations):
            for end in ("subject", "object"):
                v = getattr(r, end)
                if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v < n:
                    raise ValueError(f"{where}.relations[{i}].{end}: expected an object index in 0..{n - 1}, "
                                     f"got {v!r}")
            if r.type not in RELATION_TYPES:
                raise ValueError(f"{where}.relations[{i}].type: expected one of {list(RELATION_TYPES)}, "
                                 f"got {r.type!r}")
            if r.specific is not None and relation_type_of(r.specific) != r.type:
                raise ValueError(f"{where}.relations[{i}].specific: {r.specific!r} is not a {r.type} word")


def scenes_to_dict(scenes: Iterable[LabelledScene], attributes: dict | None = None) -> dict:
    """Scenes as the labelled-scenes JSON document (docs/labelled_scenes.md)."""
    out = []
    for s in scenes:
        rels = []
        for r in s.relations:
            d = {"subject": r.subject, "object": r.object, "type": r.type}
            if r.specific is not None:
                d["specific"] = r.specific
            rels.append(d)
        out.append({"id": s.id, "scene_type": s.scene_type,
                    "objects": [_object_dict(o) for o in s.objects],
                    "relations": rels})
    return {"format": SCENES_FORMAT, "version": SCENES_VERSION, "attributes": dict(attributes or {}),
            "scenes": out}


def _object_dict(o: LabelledObject) -> dict:
    d: dict[str, Any] = {"category": o.category, "attributes": dict(o.attributes)}
    if o.size is not None:
        d["size"] = [round(v, 4) for v in o.size]
    return d


def _get(d: Any, key: str, where: str, default: Any = ...) -> Any:
    if not isinstance(d, dict):
        raise ValueError(f"{where}: expected an object, got {type(d).__name__}")
    if key not in d:
        if default is ...:
            raise ValueError(f"{where}: missing {key!r}")
        return default
    return d[key]


def scenes_from_dict(doc: Any) -> list[LabelledScene]:
    """The scenes of a labelled-scenes document; ValueError naming the key path of a bad value."""
    fmt, version = _get(doc, "format", "document"), _get(doc, "version", "document")
    if fmt != SCENES_FORMAT:
        raise ValueError(f"format: expected {SCENES_FORMAT!r}, got {fmt!r}")
    if version != SCENES_VERSION:
        raise ValueError(f"version: {version!r} is not supported (this reader reads version {SCENES_VERSION})")
    scenes = _get(doc, "scenes", "document")
    if not isinstance(scenes, list):
        raise ValueError(f"scenes: expected a list, got {type(scenes).__name__}")
    out = []
    for i, s in enumerate(scenes):
        w = f"scenes[{i}]"
        objs = _get(s, "objects", w, [])
        rels = _get(s, "relations", w, [])
        if not isinstance(objs, list) or not isinstance(rels, list):
            raise ValueError(f"{w}: objects and relations must be lists")
        objects = [LabelledObject(_get(o, "category", f"{w}.objects[{j}]"), _get(o, "attributes", "", {}) or {},
                                  _get(o, "size", "", None))
                   for j, o in enumerate(objs)]
        relations = [LabelledRelation(_get(r, "subject", f"{w}.relations[{j}]"),
                                      _get(r, "object", f"{w}.relations[{j}]"),
                                      _get(r, "type", f"{w}.relations[{j}]"), _get(r, "specific", "", None))
                     for j, r in enumerate(rels)]
        try:
            out.append(LabelledScene(str(_get(s, "id", w, str(i))), _get(s, "scene_type", w), objects, relations))
        except ValueError as e:
            raise ValueError(f"{w}: {e}") from None
    return out


def read_scenes(path: str | os.PathLike) -> list[LabelledScene]:
    """Labelled scenes from ``path`` (OSError if unreadable, ValueError naming the path if invalid)."""
    doc = read_json(path, "labelled scenes")
    try:
        return scenes_from_dict(doc)
    except ValueError as e:
        raise ValueError(f"{path}: {e}") from None


def write_scenes(path: str | os.PathLike, scenes: Iterable[LabelledScene], attributes: dict | None = None) -> None:
    """Write ``scenes`` atomically."""
    doc = scenes_to_dict(scenes, attributes)
    with atomic_write(path, "w") as f:
        json.dump(doc, f, indent=1)
        f.write("\n")


def scenes_from_graph(graph: SceneGraph, prefix: str = "") -> list[LabelledScene]:
    """One labelled scene per room of ``graph``: the room's objects (category, ``color`` attribute named from
    the object's RGB, the object's string attributes and its box extents as ``size``) and the object-object relations inside the room.
    Objects without a room and relations that leave the room are not used."""
    scenes = []
    for room in graph.rooms.values():
        members = [o for o in graph.objects.values() if o.room == room.id]
        index = {o.id: i for i, o in enumerate(members)}
        objects = []
        for o in members:
            attrs = {k: v for k, v in o.attributes.items() if isinstance(v, str)}  # not ids, tag lists, heights
            if o.color is not None:
                attrs["color"] = color_name(o.color)
            objects.append(LabelledObject(canonical_category(o.category), attrs,
                                          tuple(float(v) for v in o.box.size) if o.box is not None else None))
        relations = [LabelledRelation(index[r.source], index[r.target], r.type, r.specific)
                     for r in graph.relations if r.source in index and r.target in index]
        scenes.append(LabelledScene(f"{prefix}{room.id}", room.scene_type, objects, relations))
    return scenes
