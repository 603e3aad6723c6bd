"""Context model (ADAS levels 2-4): a learned tree-structured model over object classes whose particle
belief propagation re-weights every detection by how well it fits the scene.

* :mod:`.scenes`: labelled scenes (JSON) and the street / indoor simulator converters;
* :mod:`.relations`, :mod:`.potentials`: box states, spatial relations, learned potentials;
* :mod:`.tree`: Algorithm 4.1 (:func:`learn_tree`) and the Chow-Liu alternative;
* :mod:`.nbp`: the particle NBP (message kernels in C++);
* :mod:`.geometry`: scene geometry (learned horizon and class heights) and same-class containment factors;
* :mod:`.calibration`: per-class score models (detector score and context likelihood ratio -> probability);
* :mod:`.boxes`: per-class box corrections learned from a detector's training detections (``refine_boxes``);
* :mod:`.model`: :class:`ContextModel` (fit / calibrate / save / load / infer).
"""
from __future__ import annotations

from .geometry import GeometryModel, learn_geometry
from .model import ContextConfig, ContextModel, InferenceResult
from .potentials import Potentials, learn_potentials, mutual_information
from .relations import RELATIONS, box_states, relations
from .scenes import (STREET_CLASS_MAP, LabelledScene, SceneObject, load_scenes, read_scenes_or_street,
                     scenes_from_indoor, scenes_from_street, scenes_from_visual_genome, write_scenes)
from .tree import ContextTree, chow_liu_tree, learn_tree

__all__ = ["ContextConfig", "ContextModel", "InferenceResult", "ContextTree", "learn_tree", "chow_liu_tree",
           "GeometryModel", "learn_geometry",
           "Potentials", "learn_potentials", "mutual_information", "RELATIONS", "box_states", "relations",
           "LabelledScene", "SceneObject", "STREET_CLASS_MAP", "load_scenes", "write_scenes", "scenes_from_street",
           "scenes_from_indoor", "scenes_from_visual_genome", "read_scenes_or_street"]
