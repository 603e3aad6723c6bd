"""Versioned JSON form of the scene graph (``"format": "holoscene.scene_graph", "version": 1``).

The schema is documented in ``docs/scene_graph_schema.md``; the types are in :mod:`.model`. Each type has one
``*_to_dict`` / ``*_from_dict`` pair here. Readers take the path of the record in its document (``"objects[3]"``)
and every ValueError they raise starts with the offending key path::

    objects[3].box.size: expected 3 numbers, got 2
    version: 2 is not supported (this reader reads version 1)
    relations[0].target: 'ghost' is not a node
"""
from __future__ import annotations

import contextlib
import json
import os
from typing import Any, Iterable, Iterator

from .model import Box3D, FieldError, ObjectNode, Relation, RoomNode, SceneGraph

__all__ = [
    "FORMAT",
    "VERSION",
    "box_to_dict",
    "box_from_dict",
    "object_to_dict",
    "object_from_dict",
    "room_to_dict",
    "room_from_dict",
    "relation_to_dict",
    "relation_from_dict",
    "graph_to_dict",
    "graph_from_dict",
    "graph_to_json",
    "graph_from_json",
    "read_scene_graph",
    "write_scene_graph",
]

#: Schema name, written as the document's ``format``.
FORMAT = "holoscene.scene_graph"
#: Schema version written, and the only one read.
VERSION = 1


class _DocumentError(ValueError):
    """A ValueError whose message already starts with its key path in the document."""


@contextlib.contextmanager
def _at(path: str) -> Iterator[None]:
    """Re-raise a ValueError from the model under the key path of the record being read (``path``)."""
    try:
        yield
    except _DocumentError:
        raise
    except FieldError as e:
        raise _DocumentError(f"{path}.{e.key}: {e.problem}" if path else f"{e.key}: {e.problem}") from None
    except ValueError as e:
        raise _DocumentError(f"{path}: {e}") from None


def _record(d: Any, path: str, required: Iterable[str]) -> None:
    """``d`` must be a JSON object holding the ``required`` keys."""
    if not isinstance(d, dict):
        raise _DocumentError(f"{path}: expected a JSON object, got {d!r}")
    missing = set(required) - set(d)
    if missing:
        raise _DocumentError(f"{path}: missing {sorted(missing)}")


# ---- boxes and nodes --------------------------------------------------------------------------------
def box_to_dict(box: Box3D) -> dict:
    """The box as JSON-ready data (center, size, yaw)."""
    return {"center": list(box.center), "size": list(box.size), "yaw": box.yaw}


def box_from_dict(d: Any, path: str = "box") -> Box3D:
    """A box from its JSON form; errors name ``path``."""
    _record(d, path, ("center", "size"))
    with _at(path):
        return Box3D(d["center"], d["size"], d.get("yaw", 0.0))


def object_to_dict(obj: ObjectNode) -> dict:
    """The object node as JSON-ready data."""
    d: dict[str, Any] = {"id": obj.id, "category": obj.category, "room": obj.room, "box": box_to_dict(obj.box),
                         "color": list(obj.color) if obj.color is not None else None,
                         "attributes": obj.attributes}
    if obj.score is not None:
        d["score"] = obj.score
    return d


def object_from_dict(d: Any, path: str = "object") -> ObjectNode:
    """An object node from its JSON form; errors name ``path``."""
    _record(d, path, ("id", "category", "box"))
    box = box_from_dict(d["box"], f"{path}.box")
    with _at(path):
        return ObjectNode(id=d["id"], category=d["category"], box=box, room=d.get("room"), color=d.get("color"),
                          attributes=d.get("attributes") or {}, score=d.get("score"))


def room_to_dict(room: RoomNode) -> dict:
    """The room node as JSON-ready data."""
    return {"id": room.id, "scene_type": room.scene_type,
            "box": box_to_dict(room.box) if room.box is not None else None, "attributes": room.attributes}


def room_from_dict(d: Any, path: str = "room") -> RoomNode:
    """A room node from its JSON form; errors name ``path``."""
    _record(d, path, ("id", "scene_type"))
    box = d.get("box")
    box = box_from_dict(box, f"{path}.box") if box is not None else None
    with _at(path):
        return RoomNode(id=d["id"], scene_type=d["scene_type"], box=box, attributes=d.get("attributes") or {})


def relation_to_dict(rel: Relation) -> dict:
    """The relation as JSON-ready data."""
    d: dict[str, Any] = {"source": rel.source, "target": rel.target, "type": rel.type, "specific": rel.specific}
    if rel.score is not None:
        d["score"] = rel.score
    if rel.attributes:
        d["attributes"] = rel.attributes
    return d


def relation_from_dict(d: Any, path: str = "relation") -> Relation:
    """A relation from its JSON form; errors name ``path``."""
    _record(d, path, ("source", "target", "type"))
    with _at(path):
        return Relation(source=d["source"], target=d["target"], type=d["type"], specific=d.get("specific"),
                        score=d.get("score"), attributes=d.get("attributes") or {})


# ---- whole documents --------------------------------------------------------------------------------
def graph_to_dict(graph: SceneGraph) -> dict:
    """The JSON document as a dict (rooms, objects and relations in insertion order)."""
    return {"format": FORMAT, "version": VERSION, "attributes": graph.attributes,
            "rooms": [room_to_dict(r) for r in graph.rooms.values()],
            "objects": [object_to_dict(o) for o in graph.objects.values()],
            "relations": [relation_to_dict(r) for r in graph.relations]}


def graph_from_dict(doc: Any, cls: type[SceneGraph] = SceneGraph) -> SceneGraph:
    """Check the format and version, parse and validate a document dict (into a ``cls``); ValueError naming the
    key path of the first problem."""
    if not isinstance(doc, dict):
        raise ValueError(f"scene graph document must be a JSON object, got {type(doc).__name__}")
    if doc.get("format") != FORMAT:
        raise _DocumentError(f"format: expected {FORMAT!r}, got {doc.get('format')!r}")
    version = doc.get("version")
    if isinstance(version, bool) or version != VERSION:
        raise _DocumentError(f"version: {version!r} is not supported (this reader reads version {VERSION})")
    for key in ("rooms", "objects", "relations"):
        if not isinstance(doc.get(key, []), list):
            raise _DocumentError(f"{key}: expected a list, got {type(doc.get(key)).__name__}")
    with _at(""):
        g = cls(attributes=doc.get("attributes") or {})
    for i, d in enumerate(doc.get("rooms", [])):
        path = f"rooms[{i}]"
        room = room_from_dict(d, path)
        with _at(path):
            g.add_room(room)
    for i, d in enumerate(doc.get("objects", [])):
        path = f"objects[{i}]"
        obj = object_from_dict(d, path)
        with _at(path):
            g.add_object(obj)
    for i, d in enumerate(doc.get("relations", [])):
        path = f"relations[{i}]"
        rel = relation_from_dict(d, path)
        with _at(path):
            g.add_relation(rel)
    with _at("relations"):  # what is left to check: support cycles
        g.validate()
    return g


def graph_to_json(graph: SceneGraph, indent: int | None = 1) -> str:
    """The JSON document as text."""
    return json.dumps(graph_to_dict(graph), indent=indent)


def graph_from_json(text: str | bytes | dict, cls: type[SceneGraph] = SceneGraph) -> SceneGraph:
    """Parse JSON text (or an already-decoded dict)."""
    if isinstance(text, dict):
        return graph_from_dict(text, cls)
    if not isinstance(text, (str, bytes, bytearray)):
        raise ValueError(f"text must be JSON str or bytes (or a dict), got {type(text).__name__}")
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as e:
        raise ValueError(f"scene graph is not valid JSON: {e}") from None
    except UnicodeDecodeError as e:
        raise ValueError(f"scene graph is not UTF-8 JSON: {e.reason} at byte {e.start}") from None
    except RecursionError:
        raise ValueError("scene graph JSON is nested too deeply") from None
    return graph_from_dict(doc, cls)


# ---- files --------------------------------------------------------------------------------------------
def write_scene_graph(path: str | os.PathLike, graph: SceneGraph) -> None:
    """Validate ``graph``, then write its JSON atomically (temp file + rename)."""
    from ..io.atomic import atomic_write

    graph.validate()
    with atomic_write(path, "w") as fh:
        fh.write(graph_to_json(graph))


def read_scene_graph(path: str | os.PathLike, cls: type[SceneGraph] = SceneGraph) -> SceneGraph:
    """Read a JSON scene graph; OSError if unreadable, ValueError if invalid."""
    try:
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
    except UnicodeDecodeError as e:
        raise ValueError(f"{str(path)!r}: not UTF-8 text ({e.reason} at byte {e.start})") from None
    return graph_from_json(text, cls)
