"""MAP parse graph under the S-AOG scene priors (system B, eq. 1-6; docs/equations.md, "System B: S-AOG priors
and MAP parse graph").

Input: the candidate objects of one room (after duplicate merge) with their detection probabilities and
attributes, and the candidate relations between them with their geometric probabilities. Output: the scene
type and the kept objects/relations of the maximum-a-posteriori parse graph, with per-node posteriors.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Sequence

if TYPE_CHECKING:
    from .priors import ScenePriors

__all__ = ["CandidateObject", "CandidateRelation", "ParseResult", "map_parse_graph"]


@dataclass
class CandidateObject:
    """One extracted object (after duplicate merge)."""

    category: str
    score: float  # detection probability in [0, 1]
    attributes: dict[str, Any] = field(default_factory=dict)  # e.g. {"color": "red", "size": "small"}


@dataclass
class CandidateRelation:
    """A geometric relation between two candidate objects ("subject <type> object", model.py directions)."""

    subject: int  # index into the objects list
    object: int
    type: str  # "support" | "parent" | "adjacency"
    probability: float


@dataclass
class ParseResult:
    scene_type: str
    scene_posterior: dict[str, float]  # normalised posterior over the seven scene types
    objects: list[int]  # indices of kept candidate objects
    relations: list[int]  # indices of kept candidate relations
    object_posterior: list[float]  # per candidate object
    relation_posterior: list[float]  # per candidate relation


def map_parse_graph(objects: Sequence[CandidateObject], relations: Sequence[CandidateRelation],
                    priors: "ScenePriors", object_threshold: float = 0.05,
                    relation_threshold: float = 0.05) -> ParseResult:
    """The MAP parse graph of one room's candidates under ``priors`` (eq. 1-6)."""
    raise NotImplementedError("map_parse_graph: implementation follows")
