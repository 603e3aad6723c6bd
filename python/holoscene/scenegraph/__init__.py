"""Structured 3D scene graphs (system B, levels 2-4): data model and JSON format (``graph``)."""
from .graph import (
    FORMAT,
    RELATION_TYPES,
    RELATION_WORDS,
    SCENE_TYPES,
    VERSION,
    Box3D,
    ObjectNode,
    Relation,
    RoomNode,
    SceneGraph,
    relation_type_of,
)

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
