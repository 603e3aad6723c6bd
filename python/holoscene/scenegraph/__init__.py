"""Structured 3D scene graphs (system B, levels 2-4): the data model (``model``: Box3D, ObjectNode, RoomNode,
Relation, SceneGraph, SCENE_TYPES, relation words), its versioned JSON form (``serialization``: FORMAT, VERSION,
``graph_to_dict``/``graph_from_dict``, ``read_scene_graph``/``write_scene_graph``, ...) and its networkx form
(``networkx``: ``to_networkx``/``from_networkx``, networkx imported on call)."""
from . import model, networkx, serialization
from .model import *  # noqa: F401,F403  (re-exported: __all__ below)
from .networkx import *  # noqa: F401,F403
from .serialization import *  # noqa: F401,F403

__all__ = [*model.__all__, *serialization.__all__, *networkx.__all__]  # exactly the submodules' public names
