"""Simulators: a C++ ray caster over analytic primitives (:mod:`holoscene.sim.render`), procedural
textures and shading (:mod:`holoscene.sim.textures`), rigid-transform helpers (:mod:`holoscene.sim.geometry`),
the simulated object detector (:mod:`holoscene.sim.detector`) and the output helpers
(:mod:`holoscene.sim.sequence`) shared by the street world for the ADAS pipeline (:mod:`holoscene.sim.street`)
and the indoor world (:mod:`holoscene.sim.indoor`). Each world is a package laid out the same way:
``config``, ``world``, ``labels`` (ground truth), ``writer`` (file layout), ``generate`` (the sequence loop).

The simulators write ground truth and simulated sensors only; real detectors run on their output in
:mod:`holoscene.pipelines` (AprilTags: :mod:`holoscene.pipelines.indoor_tags`).

Submodules other than ``render`` are imported on use (``from holoscene.sim import street``)."""
from __future__ import annotations

from .render import Hits, Scene

__all__ = ["Scene", "Hits"]
