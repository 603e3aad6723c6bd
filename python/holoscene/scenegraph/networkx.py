"""Scene graph <-> ``networkx.MultiDiGraph`` (networkx is optional: it is imported when a function is called).

Graph attributes: ``format``, ``version`` and the scene graph's attributes. Nodes: rooms (``kind="room"``,
``scene_type``, ``center``/``size``/``yaw`` of the room box or None, and the room's attributes as node
attributes) and objects (``kind="object"``, ``category``, ``room``, ``center``, ``size``, ``yaw``, ``color``,
``score``, and ``attributes`` as one dict). Edges: the relations, keyed by their ``type``, with ``type``,
``specific``, ``score`` and the relation's attributes. Where a room or relation attribute has the name of one of
these fields, the field wins (and :func:`from_networkx` does not get the attribute back).
"""
from __future__ import annotations

from typing import Any

from .model import Box3D, ObjectNode, Relation, RoomNode, SceneGraph
from .serialization import FORMAT, VERSION

__all__ = ["to_networkx", "from_networkx"]

_ROOM_FIELDS = ("kind", "scene_type", "center", "size", "yaw")
_EDGE_FIELDS = ("type", "specific", "score")


def to_networkx(graph: SceneGraph):
    """A ``networkx.MultiDiGraph`` of ``graph``; ImportError if networkx is not installed."""
    import networkx as nx

    G = nx.MultiDiGraph(**{"format": FORMAT, "version": VERSION, **graph.attributes})
    for r in graph.rooms.values():
        box = r.box
        G.add_node(r.id, **{**r.attributes, "kind": "room", "scene_type": r.scene_type,
                            "center": box.center if box else None, "size": box.size if box else None,
                            "yaw": box.yaw if box else None})
    for o in graph.objects.values():
        G.add_node(o.id, kind="object", category=o.category, room=o.room, center=o.box.center,
                   size=o.box.size, yaw=o.box.yaw, color=o.color, score=o.score, attributes=o.attributes)
    G.add_edges_from((e.source, e.target, e.type,
                      {**e.attributes, "type": e.type, "specific": e.specific, "score": e.score})
                     for e in graph.relations)
    return G


def from_networkx(G: Any, cls: type[SceneGraph] = SceneGraph) -> SceneGraph:
    """The scene graph of a graph made by :func:`to_networkx` (rooms and objects in node order, relations in
    networkx's edge order, i.e. grouped by source node); ValueError for a node without a valid ``kind``, or a
    graph of another ``format``/``version``."""
    meta = dict(G.graph)
    fmt, version = meta.pop("format", FORMAT), meta.pop("version", VERSION)
    if fmt != FORMAT or isinstance(version, bool) or version != VERSION:
        raise ValueError(f"graph is {fmt!r} version {version!r}, expected {FORMAT!r} version {VERSION}")
    g = cls(attributes=meta)
    nodes = list(G.nodes(data=True))
    for nid, d in nodes:
        if d.get("kind") not in ("room", "object"):
            raise ValueError(f"node {nid!r}: kind must be 'room' or 'object', got {d.get('kind')!r}")
    for nid, d in nodes:
        if d["kind"] == "room":
            box = Box3D(d["center"], d["size"], d["yaw"]) if d.get("center") is not None else None
            g.add_room(RoomNode(nid, d["scene_type"], box,
                                {k: v for k, v in d.items() if k not in _ROOM_FIELDS}))
    for nid, d in nodes:
        if d["kind"] == "object":
            g.add_object(ObjectNode(nid, d["category"], Box3D(d["center"], d["size"], d.get("yaw", 0.0)),
                                    room=d.get("room"), color=d.get("color"),
                                    attributes=d.get("attributes") or {}, score=d.get("score")))
    for s, t, d in G.edges(data=True):
        g.add_relation(Relation(s, t, d["type"], d.get("specific"), d.get("score"),
                                {k: v for k, v in d.items() if k not in _EDGE_FIELDS}))
    g.validate()
    return g
