"""Scene graph <-> Spark-DSG (``spark_dsg.DynamicSceneGraph``, MIT-SPARK's Hydra format; ``pip install
spark-dsg``, imported when a function is called).

Export (:func:`to_spark_dsg`, :func:`write_spark_dsg`, ``SceneGraph.to_spark_dsg()``):

* objects -> nodes ``O<k>`` in the ``OBJECTS`` layer: ``position`` = box centre, ``bounding_box`` = the box
  (dimensions = size, rotation = yaw about z), ``name`` = category, ``semantic_label`` = the category's index
  in the OBJECTS labelspace (set on the graph), ``color`` = the colour (black when unknown);
* rooms -> nodes ``R<k>`` in the ``ROOMS`` layer: ``name`` = scene type, ``semantic_label`` = its index in
  SCENE_TYPES (the ROOMS labelspace), ``position`` = the room box centre, else the centroid of its objects;
* object -> room membership -> inter-layer edges room--object (Spark-DSG's parent/child);
* relations -> object--object edges (a relation to a room: on the room--object edge; room--room relations: ROOMS-layer edges). Spark-DSG's EdgeAttributes hold only ``weight`` and a JSON
  ``metadata`` dict, and an edge is undirected and unique per node pair, so **the relation type, word,
  direction and score live in the edge's metadata**: ``{"relations": [{"type", "specific", "source",
  "target", "score"?, "attributes"?, "index"}, ...]}`` (one entry per holoscene relation on that pair, ids
  are holoscene ids, ``index`` its place in holoscene's relation list); ``weight`` = the first relation's score (1 when none).
* Every node's metadata holds ``{"holoscene": <its holoscene JSON record>}`` and the graph's metadata
  ``{"holoscene": {"format", "version", "attributes"}}``, so :func:`from_spark_dsg` gets the graph back
  exactly.

Import (:func:`from_spark_dsg`, :func:`read_spark_dsg`) of a graph holoscene did not write (Hydra's): objects
from the OBJECTS layer (id ``O<k>``, category = name or the labelspace's label, box from the bounding box,
colour), rooms from ROOMS (scene type when the name is one of SCENE_TYPES, else ``office`` with the name in
``attributes["spark_dsg_name"]``), room membership from the inter-layer edges, and object--object edges without
holoscene metadata as ``adjacency`` ("near"). Places, agents and meshes have no holoscene counterpart and are
left out.
"""
from __future__ import annotations

import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .model import SCENE_TYPES, Box3D, ObjectNode, Relation, RoomNode, SceneGraph
from .serialization import (FORMAT, VERSION, object_from_dict, object_to_dict, relation_from_dict,
                            relation_to_dict, room_from_dict, room_to_dict)

__all__ = ["to_spark_dsg", "from_spark_dsg", "write_spark_dsg", "read_spark_dsg"]


def _sd():
    try:
        import spark_dsg
    except ImportError:
        raise ImportError("Spark-DSG conversion needs spark-dsg: pip install spark-dsg") from None
    return spark_dsg


def _bbox(sd, box: Box3D):
    return sd.BoundingBox(np.asarray(box.size, np.float32), np.asarray(box.center, np.float32), float(box.yaw))


def to_spark_dsg(graph: SceneGraph):
    """A ``spark_dsg.DynamicSceneGraph`` of ``graph`` (see the module docs for the mapping)."""
    sd = _sd()
    graph.validate()
    G = sd.DynamicSceneGraph()
    categories = sorted({o.category for o in graph.objects.values()})
    label = {c: i for i, c in enumerate(categories)}
    G.set_labelspace(sd.Labelspace(dict(enumerate(categories))), sd.DsgLayers.OBJECTS)
    G.set_labelspace(sd.Labelspace(dict(enumerate(SCENE_TYPES))), sd.DsgLayers.ROOMS)
    G.metadata.set({"holoscene": {"format": FORMAT, "version": VERSION, "attributes": graph.attributes}})
    room_sym = {rid: sd.NodeSymbol("R", k) for k, rid in enumerate(graph.rooms)}
    obj_sym = {oid: sd.NodeSymbol("O", k) for k, oid in enumerate(graph.objects)}
    for rid, r in graph.rooms.items():
        a = sd.RoomNodeAttributes()
        members = [o.box.center for o in graph.objects.values() if o.room == rid]
        centre = r.box.center if r.box is not None else (np.mean(members, axis=0) if members else (0.0, 0.0, 0.0))
        a.position = np.asarray(centre, np.float64)
        if r.box is not None:
            a.bounding_box = _bbox(sd, r.box)
        a.name = r.scene_type
        a.semantic_label = SCENE_TYPES.index(r.scene_type)
        a.metadata.set({"holoscene": room_to_dict(r)})
        G.add_node(sd.DsgLayers.ROOMS, room_sym[rid], a)
    for oid, o in graph.objects.items():
        a = sd.ObjectNodeAttributes()
        a.position = np.asarray(o.box.center, np.float64)
        a.bounding_box = _bbox(sd, o.box)
        a.name = o.category
        a.semantic_label = label[o.category]
        if o.color is not None:
            a.color = np.asarray(o.color, np.uint8)
        a.metadata.set({"holoscene": object_to_dict(o)})
        G.add_node(sd.DsgLayers.OBJECTS, obj_sym[oid], a)
    sym = {**room_sym, **obj_sym}
    pairs: dict[frozenset, tuple[str, str, list[tuple[int, Relation]]]] = {}
    for oid, o in graph.objects.items():
        if o.room is not None:  # membership: the room is the parent (inter-layer edge)
            pairs[frozenset((oid, o.room))] = (o.room, oid, [])
    for i, rel in enumerate(graph.relations):
        pairs.setdefault(frozenset((rel.source, rel.target)), (rel.source, rel.target, []))[2].append((i, rel))
    for a_id, b_id, rels in pairs.values():
        e = sd.EdgeAttributes()
        if rels:
            first = rels[0][1]
            e.weight = float(first.score) if first.score is not None else 1.0
            e.weighted = first.score is not None
            e.metadata.set({"relations": [{**relation_to_dict(r), "index": i} for i, r in rels]})
        G.insert_edge(sym[a_id], sym[b_id], e)
    return G


def _plain(v: Any) -> Any:
    """Spark-DSG hands metadata back as read-only mappingproxy objects: plain dicts and lists."""
    if isinstance(v, Mapping):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    return v


def _meta(x) -> dict:
    try:
        m = x.metadata.get()
    except Exception:  # pragma: no cover - bindings without metadata
        return {}
    return _plain(m) if isinstance(m, Mapping) else {}


def _box_of(attrs) -> Box3D | None:
    bb = attrs.bounding_box
    dims = np.asarray(bb.dimensions, np.float64)
    if not bb.is_valid() or not (np.isfinite(dims).all() and (dims > 0).all()):
        return None
    R = np.asarray(bb.world_R_center, np.float64)
    return Box3D(tuple(np.asarray(bb.world_P_center, np.float64)), tuple(dims), math.atan2(R[1, 0], R[0, 0]))


def from_spark_dsg(G: Any, cls: type[SceneGraph] = SceneGraph) -> SceneGraph:
    """A holoscene SceneGraph from a ``spark_dsg.DynamicSceneGraph`` (exact for graphs :func:`to_spark_dsg`
    wrote; see the module docs for others)."""
    sd = _sd()
    gm = _meta(G).get("holoscene", {})
    graph = cls(attributes=gm.get("attributes") or {})
    ids: dict[int, str] = {}
    rooms = G.get_layer(sd.DsgLayers.ROOMS) if G.has_layer(sd.DsgLayers.ROOMS) else None
    objects = G.get_layer(sd.DsgLayers.OBJECTS) if G.has_layer(sd.DsgLayers.OBJECTS) else None
    for node in (rooms.nodes if rooms is not None else []):
        rec = _meta(node.attributes).get("holoscene")
        if rec is not None:
            room = room_from_dict(rec, f"room {node.id.str()}")
        else:
            name = str(node.attributes.name)
            st = name if name in SCENE_TYPES else "office"
            room = RoomNode(node.id.str(), st, _box_of(node.attributes),
                            {} if name in SCENE_TYPES else {"spark_dsg_name": name})
        graph.add_room(room)
        ids[node.id.value] = room.id
    labels = {}
    try:
        labels = dict(G.get_labelspace(sd.DsgLayers.OBJECTS).labels_to_names)
    except Exception:
        labels = {}
    obj_nodes = set()
    for node in (objects.nodes if objects is not None else []):
        obj_nodes.add(node.id.value)
        parent = node.get_parent() if node.has_parent() else None
        room_id = ids.get(parent) if parent is not None else None
        rec = _meta(node.attributes).get("holoscene")
        if rec is not None:
            obj = object_from_dict(rec, f"object {node.id.str()}")
        else:
            a = node.attributes
            box = _box_of(a) or Box3D(tuple(np.asarray(a.position, np.float64)), (0.1, 0.1, 0.1))
            cat = str(a.name) or labels.get(int(a.semantic_label), f"label_{int(a.semantic_label)}")
            col = np.asarray(a.color).reshape(-1)[:3]
            obj = ObjectNode(node.id.str(), cat, box, room=room_id, color=tuple(int(c) for c in col))
        graph.add_object(obj)
        ids[node.id.value] = obj.id
    edges = [e for layer in (objects, rooms) if layer is not None for e in layer.edges]
    found: list[tuple[int, Relation]] = []
    for edge in edges + list(G.interlayer_edges):
        if edge.source not in ids or edge.target not in ids:
            continue  # places, agents, ...
        rels = _meta(edge.info).get("relations")
        if rels:
            for k, rd in enumerate(rels):
                at = rd.pop("index", None)
                found.append((at if isinstance(at, int) else len(found) + 10**9,
                              relation_from_dict(rd, f"edge {edge.source}-{edge.target} relation {k}")))
        elif edge.source in obj_nodes and edge.target in obj_nodes:
            found.append((len(found) + 10**9, Relation(ids[edge.source], ids[edge.target], "adjacency", "near")))
    for _, rel in sorted(found, key=lambda x: x[0]):  # holoscene's relation order back
        graph.add_relation(rel)
    graph.validate()
    return graph


def write_spark_dsg(graph: SceneGraph, path: str | os.PathLike) -> dict[str, int]:
    """Write ``graph`` as a Spark-DSG file (JSON for ``.json``, else Spark-DSG's binary), atomically; returns the
    node and edge counts written."""
    G = to_spark_dsg(graph)
    p = Path(path)
    if not p.resolve().parent.is_dir():
        raise OSError(f"--out: directory {str(p.parent)!r} does not exist")
    tmp = p.with_name(f".{p.stem}.tmp{os.getpid()}{p.suffix}")
    try:
        G.save(str(tmp), include_mesh=False)
        os.replace(tmp, p)
    finally:
        if tmp.exists():
            tmp.unlink()
    n_obj = sum(1 for _ in G.get_layer(_sd().DsgLayers.OBJECTS).nodes)
    return {"objects": n_obj, "rooms": len(graph.rooms), "edges": int(G.num_edges())}


def read_spark_dsg(path: str | os.PathLike, cls: type[SceneGraph] = SceneGraph) -> SceneGraph:
    """Read a Spark-DSG file (``DynamicSceneGraph.load``) as a holoscene SceneGraph."""
    p = Path(path)
    if not p.is_file():
        raise OSError(f"Spark-DSG file {str(p)!r} does not exist")
    sd = _sd()
    try:
        G = sd.DynamicSceneGraph.load(str(p))
    except Exception as exc:
        raise ValueError(f"{p}: not a Spark-DSG file: {exc}") from None
    return from_spark_dsg(G, cls)
