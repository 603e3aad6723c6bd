"""Street simulator for the ADAS pipeline: a procedural urban street seen by an ego vehicle with a rectified
stereo camera, a front laser scanner and wheel odometry, with exact ground truth.

* :mod:`.config`: :class:`StreetConfig` (with :class:`StereoRig`, :class:`LaserConfig`);
* :mod:`.models`: road cross-section, materials and object models (vehicles, pedestrians, trees, buildings);
* :mod:`.world`: :class:`StreetWorld` and its procedural generation :func:`build_world`;
* :mod:`.labels`: ground truth (per-frame labels, occupancy grids);
* :mod:`.writer`: file writers (KITTI stereo, CARMEN logs, occupancy GT);
* :mod:`.generate`: :func:`generate_street`, the sequence loop (output layout in its docstring).
"""
from __future__ import annotations

from .config import LaserConfig, StereoRig, StreetConfig
from .generate import generate_street
from .labels import occupancy_grid
from .world import StreetWorld, build_world

__all__ = ["StreetConfig", "StreetWorld", "StereoRig", "LaserConfig", "generate_street", "build_world",
           "occupancy_grid"]
