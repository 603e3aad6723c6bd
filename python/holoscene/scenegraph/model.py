"""Scene graph data model (system B): rooms, objects with 3D boxes and attributes, relations; no I/O.

The JSON form lives in :mod:`.serialization`, the networkx form in :mod:`.networkx`.

Frame: world, metres, z up; a box is (center, size, yaw) with ``size`` = (extent along the box's x, y, z axes)
and ``yaw`` the rotation about world z (radians, counter-clockwise seen from above), so the box's bottom face is
at ``center[2] - size[2] / 2``.

Relation direction conventions (an edge reads "source <specific> target"):

* ``support``: from the supported object to its supporter. "cup on desk" = support(cup -> desk, "on").
* ``parent``: from the contained object (part) to its container (whole). "book inside shelf" =
  parent(book -> shelf, "inside"). An object's room is given by its ``room`` field, not by an edge.
* ``adjacency``: from an object to a nearby object (``"nearest"`` attribute true when the target is the
  source's nearest neighbour). Symmetric in meaning: a pair is stored once, either direction.

An invalid field raises :class:`FieldError` (a ValueError) that names the field, so that a reader can report
where in its document the field is (``objects[3].box.size: expected 3 numbers, got 2``).
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from typing import Any, Iterable

import numpy as np

__all__ = [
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

#: Default specific word of each relation type.
_DEFAULT_WORD = {"support": "on", "parent": "inside", "adjacency": "beside"}


def relation_type_of(specific: str) -> str:
    """Abstract relation type of a specific word ("on" -> "support"); ValueError for an unknown word."""
    key = str(specific).strip().lower()
    if key not in RELATION_WORDS:
        raise ValueError(f"specific relation word {specific!r} is unknown; known words: {sorted(RELATION_WORDS)}")
    return RELATION_WORDS[key]


class FieldError(ValueError):
    """One field of a record is invalid.

    ``key`` is the field's path inside its record (``"size"`` in a box, ``"box.size"`` in an object), ``problem``
    says what is wrong, ``where`` names the record for a reader of the message (``"object 'cup_0': "``). The
    message is ``where + key + ": " + problem``; :mod:`.serialization` re-raises it under the field's path in the
    document instead (``objects[3].box.size: ...``)."""

    def __init__(self, key: str, problem: str, where: str = "") -> None:
        super().__init__(f"{where}{key}: {problem}")
        self.key, self.problem, self.where = key, problem, where

    def within(self, key: str, where: str = "") -> "FieldError":
        """The same error seen from the record that holds this one under ``key``."""
        return FieldError(f"{key}.{self.key}", self.problem, where)


def _vec(value: Any, n: int, key: str, where: str = "") -> tuple[float, ...]:
    try:
        a = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise FieldError(key, f"expected {n} numbers, got {value!r}", where) from None
    if a.shape != (n,):
        raise FieldError(key, f"expected {n} numbers, got {a.size}", where)
    if not np.all(np.isfinite(a)):
        raise FieldError(key, f"expected finite numbers, got {a.tolist()}", where)
    return tuple(float(x) for x in a)


def _check_id(value: Any, key: str, where: str = "") -> str:
    if not isinstance(value, str) or not value:
        raise FieldError(key, f"expected a non-empty string, got {value!r}", where)
    return value


def _check_score(score: Any, where: str) -> float | None:
    if score is None:
        return None
    if isinstance(score, bool) or not isinstance(score, (int, float, np.floating, np.integer)):
        raise FieldError("score", f"expected a number in [0, 1] or null, got {score!r}", where)
    s = float(score)
    if not (0.0 <= s <= 1.0):
        raise FieldError("score", f"expected a number in [0, 1], got {s}", where)
    return s


def _check_attributes(attrs: Any, where: str) -> dict:
    if attrs is None:
        return {}
    if not isinstance(attrs, dict) or not all(isinstance(k, str) for k in attrs):
        raise FieldError("attributes", f"expected a dict with string keys, got {type(attrs).__name__}", where)
    try:
        json.dumps(attrs)
    except (TypeError, ValueError) as e:
        raise FieldError("attributes", f"must be JSON-serialisable: {e}", where) from None
    return dict(attrs)


def _as_box(box: Any, where: str) -> "Box3D":
    """A record's ``box`` argument as a Box3D: a Box3D, a JSON box dict, or (center, size[, yaw])."""
    if isinstance(box, Box3D):
        return box
    if isinstance(box, dict):
        from .serialization import box_from_dict  # the one dict -> Box3D conversion

        return box_from_dict(box, f"{where}box")
    try:
        return Box3D(*box)
    except FieldError as e:
        raise e.within("box", where) from None


@dataclass(frozen=True)
class Box3D:
    """Oriented 3D box: ``center`` (x, y, z), ``size`` (sx, sy, sz) > 0 along the box axes, ``yaw`` about z."""

    center: tuple[float, float, float]
    size: tuple[float, float, float]
    yaw: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _vec(self.center, 3, "center", "box."))
        size = _vec(self.size, 3, "size", "box.")
        if min(size) <= 0:
            raise FieldError("size", f"must be positive, got {list(size)}", "box.")
        object.__setattr__(self, "size", size)
        if isinstance(self.yaw, bool) or not isinstance(self.yaw, (int, float, np.integer, np.floating)):
            raise FieldError("yaw", f"expected a number, got {self.yaw!r}", "box.")  # not "1.5", null, [1]
        yaw = float(self.yaw)
        if not math.isfinite(yaw):
            raise FieldError("yaw", f"must be finite, got {self.yaw!r}", "box.")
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
        _check_id(self.id, "id", "object ")
        where = f"object {self.id!r}: "
        if not isinstance(self.category, str) or not self.category:
            raise FieldError("category", f"expected a non-empty string, got {self.category!r}", where)
        self.box = _as_box(self.box, where)
        if self.room is not None:
            _check_id(self.room, "room", where)
        if self.color is not None:
            col = _vec(self.color, 3, "color", where)
            if any(c < 0 or c > 255 or c != int(c) for c in col):
                raise FieldError("color", f"expected 3 integers in 0..255, got {list(col)}", where)
            self.color = tuple(int(c) for c in col)
        self.attributes = _check_attributes(self.attributes, where)
        self.score = _check_score(self.score, where)


@dataclass
class RoomNode:
    """A room: ``scene_type`` (one of SCENE_TYPES), optional extent box, attributes."""

    id: str
    scene_type: str
    box: Box3D | None = None
    attributes: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        _check_id(self.id, "id", "room ")
        where = f"room {self.id!r}: "
        if self.scene_type not in SCENE_TYPES:
            raise FieldError("scene_type", f"expected one of {list(SCENE_TYPES)}, got {self.scene_type!r}", where)
        if self.box is not None:
            self.box = _as_box(self.box, where)
        self.attributes = _check_attributes(self.attributes, where)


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
        _check_id(self.source, "source", "relation ")
        _check_id(self.target, "target", "relation ")
        where = f"relation {self.source}->{self.target}: "
        if self.type not in RELATION_TYPES:
            raise FieldError("type", f"expected one of {list(RELATION_TYPES)}, got {self.type!r}", where)
        if self.specific is None:
            self.specific = _DEFAULT_WORD[self.type]
        try:
            word_type = relation_type_of(self.specific)
        except ValueError as e:
            raise FieldError("specific", str(e), where) from None
        if word_type != self.type:
            raise FieldError("specific", f"{self.specific!r} is a {word_type} word, not {self.type}", where)
        if self.source == self.target:
            raise FieldError("target", f"{self.target!r} is the same as the source",
                             f"relation {self.type} {self.source!r}->{self.target!r}: ")
        self.score = _check_score(self.score, where)
        self.attributes = _check_attributes(self.attributes, where)


class SceneGraph:
    """Rooms + objects + relations, with validation. JSON: :mod:`.serialization` (also ``to_json``/``save``...).

    >>> g = SceneGraph()
    >>> g.add_room(RoomNode("room_0", "office"))
    >>> g.add_object(ObjectNode("desk_1", "desk", Box3D((1, 1, 0.375), (1.4, 0.7, 0.75)), room="room_0"))
    """

    def __init__(self, rooms: Iterable[RoomNode] = (), objects: Iterable[ObjectNode] = (),
                 relations: Iterable[Relation] = (), attributes: dict | None = None) -> None:
        self.rooms: dict[str, RoomNode] = {}
        self.objects: dict[str, ObjectNode] = {}
        self.relations: list[Relation] = []
        self.attributes: dict = _check_attributes(attributes, "graph ")
        for r in rooms:
            self.add_room(r)
        for o in objects:
            self.add_object(o)
        for e in relations:
            self.add_relation(e)

    # ---- construction ---------------------------------------------------------------------------
    def _check_new_id(self, node_id: str, kind: str) -> None:
        if node_id in self.rooms or node_id in self.objects:
            raise FieldError("id", f"duplicate node id {node_id!r}", f"{kind} ")

    def add_room(self, room: RoomNode) -> RoomNode:
        """Add a room (FieldError for a duplicate id); returns it."""
        self._check_new_id(room.id, "room")
        self.rooms[room.id] = room
        return room

    def add_object(self, obj: ObjectNode) -> ObjectNode:
        """Add an object (FieldError for a duplicate id or an unknown room); returns it."""
        self._check_new_id(obj.id, "object")
        if obj.room is not None and obj.room not in self.rooms:
            raise FieldError("room", f"{obj.room!r} is not a room of the graph", f"object {obj.id!r}: ")
        self.objects[obj.id] = obj
        return obj

    def add_relation(self, rel: Relation) -> Relation:
        """Add a relation between existing nodes (checked); returns it."""
        self._check_relation(rel)
        self.relations.append(rel)
        self._pair_index[(rel.type, frozenset((rel.source, rel.target)))] = rel
        self._pair_index_n = len(self.relations)
        return rel

    def _check_relation(self, rel: Relation) -> None:
        for end, nid in (("source", rel.source), ("target", rel.target)):
            if nid not in self.objects and nid not in self.rooms:
                raise FieldError(end, f"{nid!r} is not a node", f"relation {rel.type} {rel.source!r}->{rel.target!r}: ")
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
        """The objects of room ``room_id``."""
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
        # Iterative depth-first search (a valid chain of 1200 objects hit the recursion limit).
        state: dict[str, int] = {}  # 1: on the current path, 2: done
        for start in list(support):
            if start in state:
                continue
            path, stack = [start], [iter(support.get(start, []))]
            state[start] = 1
            while stack:
                t = next(stack[-1], None)
                if t is None:
                    state[path.pop()] = 2
                    stack.pop()
                elif state.get(t) == 1:
                    raise ValueError(f"support relations form a cycle: {' -> '.join(path + [t])}")
                elif t not in state:
                    state[t] = 1
                    path.append(t)
                    stack.append(iter(support.get(t, [])))

    # ---- conversions (thin: the one implementation of each is in .serialization / .networkx) ------
    def to_dict(self) -> dict:
        """The JSON document as a dict: :func:`.serialization.graph_to_dict`."""
        from .serialization import graph_to_dict

        return graph_to_dict(self)

    def to_json(self, indent: int | None = 1) -> str:
        """The JSON document as text: :func:`.serialization.graph_to_json`."""
        from .serialization import graph_to_json

        return graph_to_json(self, indent)

    def to_spark_dsg(self):
        """A ``spark_dsg.DynamicSceneGraph``: :func:`.spark_dsg.to_spark_dsg` (needs spark-dsg)."""
        from .spark_dsg import to_spark_dsg

        return to_spark_dsg(self)

    @classmethod
    def from_spark_dsg(cls, G: Any) -> "SceneGraph":
        """From a ``spark_dsg.DynamicSceneGraph``: :func:`.spark_dsg.from_spark_dsg`."""
        from .spark_dsg import from_spark_dsg

        return from_spark_dsg(G, cls)

    @classmethod
    def from_dict(cls, doc: Any) -> "SceneGraph":
        """Parse and validate a document dict: :func:`.serialization.graph_from_dict`."""
        from .serialization import graph_from_dict

        return graph_from_dict(doc, cls)

    @classmethod
    def from_json(cls, text: str | bytes | dict) -> "SceneGraph":
        """Parse JSON text (or an already-decoded dict): :func:`.serialization.graph_from_json`."""
        from .serialization import graph_from_json

        return graph_from_json(text, cls)

    def save(self, path: str | os.PathLike) -> None:
        """Validate, then write the JSON atomically: :func:`.serialization.write_scene_graph`."""
        from .serialization import write_scene_graph

        write_scene_graph(path, self)

    @classmethod
    def load(cls, path: str | os.PathLike) -> "SceneGraph":
        """Read a JSON scene graph: :func:`.serialization.read_scene_graph`."""
        from .serialization import read_scene_graph

        return read_scene_graph(path, cls)

    def to_networkx(self):
        """A ``networkx.MultiDiGraph``: :func:`.networkx.to_networkx`."""
        from .networkx import to_networkx

        return to_networkx(self)

    # ---- comparison ------------------------------------------------------------------------------
    def _content(self) -> tuple:
        return self.attributes, list(self.rooms.values()), list(self.objects.values()), self.relations

    def __len__(self) -> int:
        return len(self.rooms) + len(self.objects)

    def __eq__(self, other: object) -> bool:
        """Same attributes, and the same rooms, objects and relations in the same order."""
        return isinstance(other, SceneGraph) and self._content() == other._content()

    def __repr__(self) -> str:
        return (f"SceneGraph({len(self.rooms)} rooms, {len(self.objects)} objects, "
                f"{len(self.relations)} relations)")
