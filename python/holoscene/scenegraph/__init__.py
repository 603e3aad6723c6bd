"""Structured 3D scene graphs (system B, levels 2-4): data model and JSON format (``graph``)."""
from .graph import (  # noqa: F401  (re-exported: __all__ below)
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
from .graph import __all__ as __all__  # the package exports exactly graph's public names
