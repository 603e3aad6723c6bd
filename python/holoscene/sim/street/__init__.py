"""Street simulator for the ADAS pipeline (output layout: :mod:`holoscene.sim.street.generate`)."""
from __future__ import annotations

from .generate import LaserConfig, StereoRig, StreetConfig, StreetWorld, build_world, generate_street, occupancy_grid

__all__ = ["StreetConfig", "StreetWorld", "StereoRig", "LaserConfig", "generate_street", "build_world",
           "occupancy_grid"]
