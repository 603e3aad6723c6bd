"""Indoor RGB-D simulator (system B test data): a multi-room building sampled from the scene grammar, rendered
by the ray caster along a smooth camera trajectory, written in the TUM RGB-D layout with full ground truth and
simulated detections.

* :mod:`.config`: :class:`IndoorConfig`, the depth sensor model :class:`DepthNoise`;
* :mod:`.grammar`: the scene grammar (room types, categories, co-occurrence statistics);
* :mod:`.models`: object models (analytic parts, support surfaces, tag slots);
* :mod:`.world`: :class:`IndoorWorld` (rooms, objects, AprilTags, relations) and :func:`build_world`;
* :mod:`.trajectory`: free space and :func:`camera_trajectory`; :mod:`.scan_path` its ``scan`` walk;
* :mod:`.render`: shading, RGB-D depth noise, per-object 2D ground truth;
* :mod:`.labels`: ground-truth records (frames, instances, AprilTags);
* :mod:`.writer`: the sequence's files (TUM RGB-D + ground truth);
* :mod:`.generate`: :func:`generate_indoor`, the sequence loop (output layout in its docstring).
"""
from __future__ import annotations

from .config import DEFAULT_ROOMS, DepthNoise, IndoorConfig
from .generate import generate_indoor, generate_indoor_sequence
from .trajectory import camera_trajectory, explore_frames_needed
from .world import IndoorWorld, build_world

__all__ = ["IndoorConfig", "generate_indoor", "generate_indoor_sequence", "camera_trajectory", "explore_frames_needed", "DEFAULT_ROOMS",
           "DepthNoise", "IndoorWorld", "build_world"]
