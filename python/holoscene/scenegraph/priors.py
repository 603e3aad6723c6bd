"""S-AOG scene priors (system B): Or-node branching probabilities by normalised counts (eq. 7) for the seven
scene types, per scene type object-count, attribute and relation probabilities, with a back-off for categories
the priors never saw. Versioned JSON (``ScenePriors.load`` / ``save``); :func:`default_priors` are the ones
shipped with the package."""
from __future__ import annotations

import os

__all__ = ["ScenePriors", "default_priors"]


class ScenePriors:
    """Counts learned from labelled scenes and the probabilities derived from them (implementation follows)."""

    @classmethod
    def load(cls, path: str | os.PathLike) -> "ScenePriors":
        raise NotImplementedError

    def save(self, path: str | os.PathLike) -> None:
        raise NotImplementedError


def default_priors() -> ScenePriors:
    """The priors shipped in the package (learned on simulator scenes; docs/equations.md)."""
    raise NotImplementedError
