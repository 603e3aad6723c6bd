"""Indoor RGB-D simulator (output layout: :mod:`holoscene.sim.indoor.generate`)."""
from __future__ import annotations

from .generate import DEFAULT_ROOMS, IndoorConfig, camera_trajectory, generate_indoor, generate_indoor_sequence

__all__ = ["IndoorConfig", "generate_indoor", "generate_indoor_sequence", "camera_trajectory", "DEFAULT_ROOMS"]
