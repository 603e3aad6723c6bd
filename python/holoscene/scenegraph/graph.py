"""Scene graph data model (system B): rooms, objects with 3D boxes and attributes, and relations.

Versioned JSON (``"format": "holoscene.scene_graph", "version": 1``), documented in
``docs/scene_graph_schema.md``. Frame: world, metres, z up; a box is (center, size, yaw) with ``size`` =
(extent along the box's x, y, z axes) and ``yaw`` the rotation about world z (radians, counter-clockwise seen
from above), so the box's bottom face is at ``center[2] - size[2] / 2``.

Relation direction conventions (an edge reads "source <specific> target"):

* ``support``: from the supported object to its supporter. "cup on desk" = support(cup -> desk, "on").
* ``parent``: from the contained object (part) to its container (whole). "book inside shelf" =
  parent(book -> shelf, "inside"). An object's room is given by its ``room`` field, not by an edge.
* ``adjacency``: from an object to a nearby object (``"nearest"`` attribute true when the target is the
  source's nearest neighbour). Symmetric in meaning: a pair is stored once, either direction.
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from typing import Any, Iterable

import numpy as np

__all__ = [
    "FORMAT",
    "VERSION",
    "RELATION_TYPES",
    "RELATION_WORDS",
    "SCENE_TYPES",
    "relation_type_of",
    "Box3D",
    "ObjectNode",
    "RoomNode",
    "Relation",
    "SceneGraph",
]

FORMAT = "holoscene.scene_graph"
VERSION = 1

#: The seven scene types of the S-AOG.
SCENE_TYPES = ("bedroom", "living_room", "kitchen", "office", "bathroom", "dining_room", "conference_room")

RELATION_TYPES = ("support", "parent", "adjacency")

#: Specific relation words -> abstract relation type (DESIGN, system B).
RELATION_WORDS: dict[str, str] = {
    **{w: "support" for w in ("on", "over", "under", "cover", "hanging on", "on top of", "lying on",
                              "standing on", "sitting on", "mounted on")},
    **{w: "parent" for w in ("of", "with", "inside", "inside of", "has", "in", "part of", "contained in")},
    **{w: "adjacency" for w in ("beside", "next to", "around", "at", "in front of", "behind", "near",
                                "left of", "right of")},
}


def relation_type_of(specific: str) -> str:
    """Abstract relation type of a specific word ("on" -> "support"); ValueError for an unknown word."""
    key = str(specific).strip().lower()
    if key not in RELATION_WORDS:
        raise ValueError(f"specific relation word {specific!r} is unknown; known words: {sorted(RELATION_WORDS)}")
    return RELATION_WORDS[key]


def _vec(value: Any, n: int, name: str) -> tuple[float, ...]:
    try:
        a = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be {n} numbers, got {value!r}") from None
    if a.shape != (n,):
        raise ValueError(f"{name} must have {n} numbers, got {a.size}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite, got {a.tolist()}")
    return tuple(float(x) for x in a)


def _check_id(value: Any, name: str) -> str:
    if not isinstance(value, str) or not value:
        raise ValueError(f"{name} must be a non-empty string, got {value!r}")
    return value


def _check_score(score: Any, name: str) -> float | None:
    if score is None:
        return None
    if isinstance(score, bool) or not isinstance(score, (int, float, np.floating, np.integer)):
        raise ValueError(f"{name} must be a number in [0, 1] or null, got {score!r}")
    s = float(score)
    if not (0.0 <= s <= 1.0):
        raise ValueError(f"{name} must be in [0, 1], got {s}")
    return s


def _check_attributes(attrs: Any, name: str) -> dict:
    if attrs is None:
        return {}
    if not isinstance(attrs, dict) or not all(isinstance(k, str) for k in attrs):
        raise ValueError(f"{name} must be a dict with string keys, got {type(attrs).__name__}")
    try:
        json.dumps(attrs)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{name} must be JSON-serialisable: {e}") from None
    return dict(attrs)


def _check_record(d: Any, kind: str, required: Iterable[str], named: bool = True) -> None:
    """``d`` must be a JSON object holding the ``required`` keys; the error names the ``kind`` (and, if
    ``named``, the record's id)."""
    if not isinstance(d, dict):
        raise ValueError(f"{kind} must be a JSON object, got {d!r}")
    missing = set(required) - set(d)
    if missing:
        who = f"{kind} {d.get('id', '?')!r}" if named else kind
        raise ValueError(f"{who} is missing {sorted(missing)}")


@dataclass(frozen=True)
class Box3D:
    """Oriented 3D box: ``center`` (x, y, z), ``size`` (sx, sy, sz) > 0 along the box axes, ``yaw`` about z."""

    center: tuple[float, float, float]
    size: tuple[float, float, float]
    yaw: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _vec(self.center, 3, "box.center"))
        size = _vec(self.size, 3, "box.size")
        if min(size) <= 0:
            raise ValueError(f"box.size must be positive, got {list(size)}")
        object.__setattr__(self, "size", size)
        yaw = float(self.yaw)
        if not math.isfinite(yaw):
            raise ValueError(f"box.yaw must be finite, got {self.yaw!r}")
        object.__setattr__(self, "yaw", yaw)

    @property
    def bottom(self) -> float:
        """z of the bottom face."""
        return self.center[2] - 0.5 * self.size[2]

    @property
    def top(self) -> float:
        """z of the top face."""
        return self.center[2] + 0.5 * self.size[2]

    def corners(self) -> np.ndarray:
        """(8, 3) world corners."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
        return np.asarray(self.center) + (signs * 0.5 * np.asarray(self.size)) @ R.T

    def footprint(self) -> np.ndarray:
        """(4, 2) xy corners of the footprint, counter-clockwise."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        hx, hy = 0.5 * self.size[0], 0.5 * self.size[1]
        local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
        return np.asarray(self.center[:2]) + local @ np.array([[c, s], [-s, c]])

    def to_dict(self) -> dict:
        return {"center": list(self.center), "size": list(self.size), "yaw": self.yaw}

    @classmethod
    def from_dict(cls, d: Any) -> "Box3D":
        if not isinstance(d, dict):
            raise ValueError(f"box must be an object with center, size, yaw; got {d!r}")
        missing = {"center", "size"} - set(d)
        if missing:
            raise ValueError(f"box is missing {sorted(missing)}")
        return cls(d["center"], d["size"], d.get("yaw", 0.0))


@dataclass
class ObjectNode:
    """An object: ``category`` word, ``room`` id (or None), 3D box, RGB colour 0..255, attributes, score."""

    id: str
    category: str
    box: Box3D
    room: str | None = None
    color: tuple[int, int, int] | None = None
    attributes: dict = field(default_factory=dict)
    score: float | None = None

    def __post_init__(self) -> None:
        _check_id(self.id, "object id")
        if not isinstance(self.category, str) or not self.category:
            raise ValueError(f"object {self.id!r}: category must be a non-empty string, got {self.category!r}")
        if not isinstance(self.box, Box3D):
            self.box = Box3D.from_dict(self.box) if isinstance(self.box, dict) else Box3D(*self.box)
        if self.room is not None:
            _check_id(self.room, f"object {self.id!r}: room")
        if self.color is not None:
            col = _vec(self.color, 3, f"object {self.id!r}: color")
            if any(c < 0 or c > 255 or c != int(c) for c in col):
                raise ValueError(f"object {self.id!r}: color must be 3 integers in 0..255, got {list(col)}")
            self.color = tuple(int(c) for c in col)
        self.attributes = _check_attributes(self.attributes, f"object {self.id!r}: attributes")
        self.score = _check_score(self.score, f"object {self.id!r}: score")

    def to_dict(self) -> dict:
        d: dict[str, Any] = {"id": self.id, "category": self.category, "room": self.room, "box": self.box.to_dict(),
                             "color": list(self.color) if self.color is not None else None,
                             "attributes": self.attributes}
        if self.score is not None:
            d["score"] = self.score
        return d

    @classmethod
    def from_dict(cls, d: Any) -> "ObjectNode":
        _check_record(d, "object", ("id", "category", "box"))
        return cls(id=d["id"], category=d["category"], box=Box3D.from_dict(d["box"]), room=d.get("room"),
                   color=d.get("color"), attributes=d.get("attributes") or {}, score=d.get("score"))


@dataclass
class RoomNode:
    """A room: ``scene_type`` (one of SCENE_TYPES), optional extent box, attributes."""

    id: str
    scene_type: str
    box: Box3D | None = None
    attributes: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        _check_id(self.id, "room id")
        if self.scene_type not in SCENE_TYPES:
            raise ValueError(f"room {self.id!r}: scene_type must be one of {list(SCENE_TYPES)}, got {self.scene_type!r}")
        if self.box is not None and not isinstance(self.box, Box3D):
            self.box = Box3D.from_dict(self.box)
        self.attributes = _check_attributes(self.attributes, f"room {self.id!r}: attributes")

    def to_dict(self) -> dict:
        return {"id": self.id, "scene_type": self.scene_type,
                "box": self.box.to_dict() if self.box is not None else None, "attributes": self.attributes}

    @classmethod
    def from_dict(cls, d: Any) -> "RoomNode":
        _check_record(d, "room", ("id", "scene_type"))
        box = d.get("box")
        return cls(id=d["id"], scene_type=d["scene_type"], box=Box3D.from_dict(box) if box is not None else None,
                   attributes=d.get("attributes") or {})


@dataclass
class Relation:
    """Directed relation ``source --type/specific--> target`` (see the module docstring for directions)."""

    source: str
    target: str
    type: str
    specific: str | None = None
    score: float | None = None
    attributes: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        _check_id(self.source, "relation source")
        _check_id(self.target, "relation target")
        if self.type not in RELATION_TYPES:
            raise ValueError(f"relation {self.source}->{self.target}: type must be one of {list(RELATION_TYPES)}, "
                             f"got {self.type!r}")
        if self.specific is None:
            self.specific = {"support": "on", "parent": "inside", "adjacency": "beside"}[self.type]
        word_type = relation_type_of(self.specific)
        if word_type != self.type:
            raise ValueError(f"relation {self.source}->{self.target}: specific word {self.specific!r} is a "
                             f"{word_type} word, not {self.type}")
        if self.source == self.target:
            raise ValueError(f"relation {self.type} {self.source!r}->{self.target!r}: source and target are the same")
        self.score = _check_score(self.score, f"relation {self.source}->{self.target}: score")
        self.attributes = _check_attributes(self.attributes, f"relation {self.source}->{self.target}: attributes")

    def to_dict(self) -> dict:
        d: dict[str, Any] = {"source": self.source, "target": self.target, "type": self.type,
                             "specific": self.specific}
        if self.score is not None:
            d["score"] = self.score
        if self.attributes:
            d["attributes"] = self.attributes
        return d

    @classmethod
    def from_dict(cls, d: Any) -> "Relation":
        _check_record(d, "relation", ("source", "target", "type"), named=False)
        return cls(source=d["source"], target=d["target"], type=d["type"], specific=d.get("specific"),
                   score=d.get("score"), attributes=d.get("attributes") or {})


class SceneGraph:
    """Rooms + objects + relations, with JSON (de)serialisation and validation.

    >>> g = SceneGraph()
    >>> g.add_room(RoomNode("room_0", "office"))
    >>> g.add_object(ObjectNode("desk_1", "desk", Box3D((1, 1, 0.375), (1.4, 0.7, 0.75)), room="room_0"))
    """

    def __init__(self, rooms: Iterable[RoomNode] = (), objects: Iterable[ObjectNode] = (),
                 relations: Iterable[Relation] = (), attributes: dict | None = None) -> None:
        self.rooms: dict[str, RoomNode] = {}
        self.objects: dict[str, ObjectNode] = {}
        self.relations: list[Relation] = []
        self.attributes: dict = _check_attributes(attributes, "graph attributes")
        for r in rooms:
            self.add_room(r)
        for o in objects:
            self.add_object(o)
        for e in relations:
            self.add_relation(e)

    # ---- construction ---------------------------------------------------------------------------
    def _check_new_id(self, node_id: str) -> None:
        if node_id in self.rooms or node_id in self.objects:
            raise ValueError(f"duplicate node id {node_id!r}")

    def add_room(self, room: RoomNode) -> RoomNode:
        self._check_new_id(room.id)
        self.rooms[room.id] = room
        return room

    def add_object(self, obj: ObjectNode) -> ObjectNode:
        self._check_new_id(obj.id)
        if obj.room is not None and obj.room not in self.rooms:
            raise ValueError(f"object {obj.id!r}: room {obj.room!r} is not a room of the graph")
        self.objects[obj.id] = obj
        return obj

    def add_relation(self, rel: Relation) -> Relation:
        self._check_relation(rel)
        self.relations.append(rel)
        self._pair_index[(rel.type, frozenset((rel.source, rel.target)))] = rel
        self._pair_index_n = len(self.relations)
        return rel

    def _check_relation(self, rel: Relation) -> None:
        for end, nid in (("source", rel.source), ("target", rel.target)):
            if nid not in self.objects and nid not in self.rooms:
                raise ValueError(f"relation {rel.type} {rel.source!r}->{rel.target!r}: {end} {nid!r} is not a node")
        if rel.type == "support" and (rel.source not in self.objects or rel.target not in self.objects):
            raise ValueError(f"support {rel.source!r}->{rel.target!r}: both ends must be objects")
        if rel.type == "parent" and rel.source not in self.objects:
            raise ValueError(f"parent {rel.source!r}->{rel.target!r}: source must be an object")
        if rel.type == "adjacency" and ((rel.source in self.rooms) != (rel.target in self.rooms)):
            raise ValueError(f"adjacency {rel.source!r}->{rel.target!r}: must join two objects or two rooms")
        index = self._index()
        e = index.get((rel.type, frozenset((rel.source, rel.target))))
        if e is not None:
            if e.source == rel.source or rel.type == "adjacency":
                raise ValueError(f"duplicate {rel.type} relation {rel.source!r}->{rel.target!r}")
            raise ValueError(f"{rel.type} {rel.source!r}->{rel.target!r} contradicts the existing "
                             f"{e.source!r}->{e.target!r}")

    def _index(self) -> dict:
        """(type, {source, target}) -> relation; rebuilt when ``relations`` was changed directly."""
        idx = getattr(self, "_pair_index", None)
        if idx is None or getattr(self, "_pair_index_n", -1) != len(self.relations) or (
                self.relations and idx.get((self.relations[-1].type, frozenset(
                    (self.relations[-1].source, self.relations[-1].target)))) is not self.relations[-1]):
            idx = {}
            for e in self.relations:
                idx.setdefault((e.type, frozenset((e.source, e.target))), e)
            self._pair_index, self._pair_index_n = idx, len(self.relations)
        return idx

    # ---- queries --------------------------------------------------------------------------------
    def relations_of(self, node_id: str, type: str | None = None, outgoing: bool = True) -> list[Relation]:
        """Relations leaving (``outgoing``) or entering ``node_id``, optionally of one type."""
        key = "source" if outgoing else "target"
        return [r for r in self.relations if getattr(r, key) == node_id and (type is None or r.type == type)]

    def supporter_of(self, obj_id: str) -> str | None:
        """The object supporting ``obj_id`` (support edge target), or None."""
        rs = self.relations_of(obj_id, "support")
        return rs[0].target if rs else None

    def objects_in_room(self, room_id: str) -> list[ObjectNode]:
        return [o for o in self.objects.values() if o.room == room_id]

    # ---- validation -----------------------------------------------------------------------------
    def validate(self) -> None:
        """Re-check the whole graph (ids, references, relation ends, support cycles); ValueError on failure."""
        ids = set()
        for nid in list(self.rooms) + list(self.objects):
            if nid in ids:
                raise ValueError(f"duplicate node id {nid!r}")
            ids.add(nid)
        for o in self.objects.values():
            if o.room is not None and o.room not in self.rooms:
                raise ValueError(f"object {o.id!r}: room {o.room!r} is not a room of the graph")
        rels, self.relations = self.relations, []
        try:
            for r in rels:
                self.add_relation(r)
        finally:
            self.relations = rels
        # Support must be acyclic (a supporter chain ends on the floor).
        support = {}
        for r in rels:
            if r.type == "support":
                support.setdefault(r.source, []).append(r.target)
        state: dict[str, int] = {}

        def visit(n: str, path: list[str]) -> None:
            state[n] = 1
            for t in support.get(n, []):
                if state.get(t) == 1:
                    raise ValueError(f"support relations form a cycle: {' -> '.join(path + [n, t])}")
                if t not in state:
                    visit(t, path + [n])
            state[n] = 2

        for n in list(support):
            if n not in state:
                visit(n, [])

    # ---- serialisation --------------------------------------------------------------------------
    def to_dict(self) -> dict:
        """The JSON document as a dict (rooms, objects and relations in insertion order)."""
        return {"format": FORMAT, "version": VERSION, "attributes": self.attributes,
                "rooms": [r.to_dict() for r in self.rooms.values()],
                "objects": [o.to_dict() for o in self.objects.values()],
                "relations": [r.to_dict() for r in self.relations]}

    def to_json(self, indent: int | None = 1) -> str:
        """The JSON document as text."""
        return json.dumps(self.to_dict(), indent=indent)

    @classmethod
    def from_dict(cls, doc: Any) -> "SceneGraph":
        """Parse and validate a document dict; ValueError naming the first problem."""
        if not isinstance(doc, dict):
            raise ValueError(f"scene graph document must be a JSON object, got {type(doc).__name__}")
        if doc.get("format") != FORMAT:
            raise ValueError(f"format must be {FORMAT!r}, got {doc.get('format')!r}")
        if doc.get("version") != VERSION:
            raise ValueError(f"version {doc.get('version')!r} is not supported (this reader reads version {VERSION})")
        for key in ("rooms", "objects", "relations"):
            if not isinstance(doc.get(key, []), list):
                raise ValueError(f"{key} must be a list, got {type(doc.get(key)).__name__}")
        g = cls(attributes=doc.get("attributes") or {})
        for r in doc.get("rooms", []):
            g.add_room(RoomNode.from_dict(r))
        for o in doc.get("objects", []):
            g.add_object(ObjectNode.from_dict(o))
        for e in doc.get("relations", []):
            g.add_relation(Relation.from_dict(e))
        g.validate()
        return g

    @classmethod
    def from_json(cls, text: str | bytes | dict) -> "SceneGraph":
        """Parse JSON text (or an already-decoded dict)."""
        if isinstance(text, dict):
            return cls.from_dict(text)
        try:
            doc = json.loads(text)
        except json.JSONDecodeError as e:
            raise ValueError(f"scene graph is not valid JSON: {e}") from None
        return cls.from_dict(doc)

    def save(self, path: str | os.PathLike) -> None:
        """Write the JSON atomically (temp file + rename)."""
        from ..io.atomic import atomic_write

        self.validate()
        with atomic_write(path, "w") as fh:
            fh.write(self.to_json())

    @classmethod
    def load(cls, path: str | os.PathLike) -> "SceneGraph":
        """Read a JSON scene graph; OSError if unreadable, ValueError if invalid."""
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
        return cls.from_json(text)

    def to_networkx(self):
        """A ``networkx.MultiDiGraph``: nodes are rooms (kind="room") and objects (kind="object", with category,
        room, center, size, yaw, color, attributes, score); edges are the relations (key = type, attributes type,
        specific, score). ImportError if networkx is not installed (it is an optional dependency)."""
        import networkx as nx

        G = nx.MultiDiGraph(**{"format": FORMAT, "version": VERSION, **self.attributes})
        for r in self.rooms.values():
            G.add_node(r.id, kind="room", scene_type=r.scene_type, **r.attributes)
        for o in self.objects.values():
            G.add_node(o.id, kind="object", category=o.category, room=o.room, center=o.box.center,
                       size=o.box.size, yaw=o.box.yaw, color=o.color, score=o.score, attributes=o.attributes)
        G.add_edges_from((e.source, e.target, e.type,
                          {**e.attributes, "type": e.type, "specific": e.specific, "score": e.score})
                         for e in self.relations)
        return G

    def __len__(self) -> int:
        return len(self.rooms) + len(self.objects)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, SceneGraph) and self.to_dict() == other.to_dict()

    def __repr__(self) -> str:
        return (f"SceneGraph({len(self.rooms)} rooms, {len(self.objects)} objects, "
                f"{len(self.relations)} relations)")
