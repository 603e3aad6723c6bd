"""Simulators: a C++ ray caster over analytic primitives (:mod:`holoscene.sim.render`), procedural
textures and shading (:mod:`holoscene.sim.textures`), the street world for the ADAS pipeline
(:mod:`holoscene.sim.street`) and the indoor world (:mod:`holoscene.sim.indoor`).

Submodules other than ``render`` are imported on use (``from holoscene.sim import street``)."""
from __future__ import annotations

from .render import Hits, Scene

__all__ = ["Scene", "Hits"]
