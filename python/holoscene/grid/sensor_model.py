"""The inverse sensor model's probabilities, shared by the 2D grid (:class:`~holoscene.grid.SensorModel`) and
OctoMap (:class:`~holoscene.grid.OctoMapConfig`). The C++ structs own the defaults (OctoMap's: clamping at
0.1192 / 0.971) and the rules; these dataclasses mirror them and have the core check every value."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

from .. import _core
from ..config import Config

__all__ = ["SensorProbabilities"]

_DEFAULTS = _core.grid.SensorModel()


@dataclass
class SensorProbabilities(Config):
    """``prob_hit`` / ``prob_miss``: the occupancy probability a return gives its cell / a beam gives every cell
    it crosses before the return; cells are clamped to ``[clamp_min, clamp_max]`` (all as probabilities;
    ``0 < clamp_min < prob_miss < 0.5 < prob_hit < clamp_max < 1``)."""

    _CORE: ClassVar[Any] = None  # the C++ struct of the subclass

    prob_hit: float = _DEFAULTS.prob_hit
    prob_miss: float = _DEFAULTS.prob_miss
    clamp_min: float = _DEFAULTS.clamp_min
    clamp_max: float = _DEFAULTS.clamp_max

    def check(self) -> None:
        self._to_core()

    def _to_core(self) -> Any:
        c = type(self)._CORE()
        for k, v in self.to_dict().items():
            setattr(c, k, v)
        c.validate()
        return c
