"""MAP parse graph under the S-AOG scene priors (system B, eq. 1-6; docs/equations.md, "System B: S-AOG priors
and MAP parse graph").

Input: the candidate objects of one room (after duplicate merge) with their detection probabilities and
attributes, and the candidate relations between them with their geometric probabilities. Output: the scene
type and the kept objects/relations of the maximum-a-posteriori parse graph, with per-node posteriors.
"""
from __future__ import annotations

import math
import numbers
from collections import defaultdict
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Sequence

from .model import RELATION_TYPES, SCENE_TYPES

if TYPE_CHECKING:
    from .priors import ScenePriors

__all__ = ["CandidateObject", "CandidateRelation", "ParseResult", "map_parse_graph", "detection_probability"]


@dataclass
class CandidateObject:
    """One extracted object (after duplicate merge)."""

    category: str
    score: float  # detection probability in [0, 1]
    attributes: dict[str, Any] = field(default_factory=dict)  # e.g. {"color": "red", "size": "small"}
    frames: int = 1  # frames it was detected in (read by map_parse_graph's frame_evidence)


@dataclass
class CandidateRelation:
    """A geometric relation between two candidate objects ("subject <type> object", model.py directions)."""

    subject: int  # index into the objects list
    object: int
    type: str  # "support" | "parent" | "adjacency"
    probability: float


@dataclass
class ParseResult:
    """The MAP parse: scene type and its posterior, the kept candidate objects and relations."""
    scene_type: str
    scene_posterior: dict[str, float]  # normalised posterior over the seven scene types
    objects: list[int]  # indices of kept candidate objects
    relations: list[int]  # indices of kept candidate relations
    object_posterior: list[float]  # per candidate object
    relation_posterior: list[float]  # per candidate relation


_EPS = 1e-6


def _prob(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not 0.0 <= float(value) <= 1.0:
        raise ValueError(f"{where}: expected a probability in [0, 1], got {value!r}")  # numpy scalars are Real
    return min(max(float(value), _EPS), 1.0 - _EPS)  # a certain detection stays decidable by the prior


def _check(objects: Sequence[CandidateObject], relations: Sequence[CandidateRelation]) -> None:
    for i, o in enumerate(objects):
        if not isinstance(o.category, str) or not o.category:
            raise ValueError(f"objects[{i}].category: expected a non-empty string, got {o.category!r}")
        _prob(o.score, f"objects[{i}].score")
        if not isinstance(o.attributes, dict):
            raise ValueError(f"objects[{i}].attributes: expected a dict, got {type(o.attributes).__name__}")
        if isinstance(o.frames, bool) or not isinstance(o.frames, numbers.Integral) or o.frames < 1:
            raise ValueError(f"objects[{i}].frames: expected an integer >= 1, got {o.frames!r}")
    n = len(objects)
    for i, r in enumerate(relations):
        for end in ("subject", "object"):
            v = getattr(r, end)
            if isinstance(v, bool) or not isinstance(v, numbers.Integral) or not 0 <= v < n:
                raise ValueError(f"relations[{i}].{end}: expected an object index in 0..{n - 1}, got {v!r}")
        if r.subject == r.object:
            raise ValueError(f"relations[{i}]: subject and object are both {r.subject}")
        if r.type not in RELATION_TYPES:
            raise ValueError(f"relations[{i}].type: expected one of {list(RELATION_TYPES)}, got {r.type!r}")
        _prob(r.probability, f"relations[{i}].probability")


def _ranks(objects: Sequence[CandidateObject]) -> list[int]:
    """k of each object among the candidates of its category, by decreasing score (1 = the most confident)."""
    by_cat: dict[str, list[int]] = defaultdict(list)
    for i, o in enumerate(objects):
        by_cat[o.category].append(i)
    rank = [0] * len(objects)
    for idx in by_cat.values():
        for k, i in enumerate(sorted(idx, key=lambda j: (-objects[j].score, j)), start=1):
            rank[i] = k
    return rank


def detection_probability(score: float, frames: int = 1) -> float:
    """d of an object detected in ``frames`` frames with best score ``score``: 1 - (1 - score)^sqrt(n). Read as
    independent looks it would be the noisy-OR with exponent n; consecutive frames repeat a false detection (a
    confusion persists while the view lasts), so n correlated looks count as sqrt(n) independent ones."""
    s = float(score)
    if not 0.0 <= s <= 1.0:  # also NaN
        raise ValueError(f"score must be in [0, 1], got {score!r}")
    if isinstance(frames, bool) or not isinstance(frames, numbers.Integral) or frames < 1:
        raise ValueError(f"frames must be an int >= 1, got {frames!r}")
    return 1.0 - (1.0 - s) ** math.sqrt(int(frames))


def _branches(objects, relations, rank, priors: "ScenePriors", s: str, base_rate: float,
              frame_evidence: bool = False):
    """(real, fake) weights of every object and relation under scene type ``s``. The fake branch does
    not depend on s: false detections and spurious geometric relations happen in any room."""
    obj = []
    for o, k in zip(objects, rank):
        d = _prob(detection_probability(o.score, o.frames) if frame_evidence else o.score, "score")
        pi = priors.instance_probability(s, o.category, k)
        obj.append((d * pi * priors.attribute_ratio(s, o.category, o.attributes), (1 - d) * base_rate))
    rel = []
    for r in relations:
        p = _prob(r.probability, "probability")
        rho = priors.relation_probability(s, objects[r.subject].category, r.type, objects[r.object].category)
        rel.append((p * rho, (1 - p) * base_rate))
    return obj, rel


def map_parse_graph(objects: Sequence[CandidateObject], relations: Sequence[CandidateRelation],
                    priors: "ScenePriors", object_threshold: float = 0.05,
                    relation_threshold: float = 0.05, *, scene_type: str | None = None,
                    base_rate: float = 0.5, frame_evidence: bool = False) -> ParseResult:
    """The MAP parse graph of one room's candidates under ``priors`` (eq. 1-6, docs/equations.md).

    Every scene type s is scored by P(s) x prod over objects and relations of (real + fake) branch weights
    (the detection likelihood marginalised over "the node exists" under the grammar prior of s); the best s
    wins, and under it each node's posterior is real / (real + fake). Scores and relation probabilities are
    read as calibrated for a prior of ``base_rate`` (0.5): a node whose grammar prior equals it keeps its
    score as posterior. Objects with a posterior >= ``object_threshold`` are kept, relations with a posterior
    >= ``relation_threshold`` whose two objects are kept. ``scene_type`` fixes the scene type (e.g. known from
    a room's AprilTag); the posterior is then still reported. ``frame_evidence``: an object's detection
    probability is :func:`detection_probability` of its score and ``frames`` (repeated looks are evidence the
    grammar prior alone cannot veto; off: the score alone). ValueError names the bad candidate field.
    """
    _check(objects, relations)
    for name, t in (("object_threshold", object_threshold), ("relation_threshold", relation_threshold)):
        if isinstance(t, bool) or not isinstance(t, numbers.Real) or not 0.0 <= t <= 1.0:
            raise ValueError(f"{name}: expected a number in [0, 1], got {t!r}")
    if isinstance(base_rate, bool) or not isinstance(base_rate, numbers.Real) or not 0.0 < base_rate < 1.0:
        raise ValueError(f"base_rate: expected a number in (0, 1), got {base_rate!r}")
    if scene_type is not None and scene_type not in SCENE_TYPES:
        raise ValueError(f"scene_type: expected one of {list(SCENE_TYPES)} or None, got {scene_type!r}")
    rank = _ranks(objects)
    prior = priors.scene_prior()
    log_post, weights = {}, {}
    for s in SCENE_TYPES:
        obj, rel = _branches(objects, relations, rank, priors, s, float(base_rate), bool(frame_evidence))
        weights[s] = (obj, rel)
        lp = math.log(prior[s]) if prior[s] > 0 else -math.inf
        log_post[s] = lp + sum(math.log(a + b) for a, b in obj + rel)
    top = max(log_post.values())
    if top == -math.inf:
        raise ValueError("priors: every scene type has prior probability 0")
    z = sum(math.exp(v - top) for v in log_post.values())
    posterior = {s: math.exp(v - top) / z for s, v in log_post.items()}
    best = scene_type or max(SCENE_TYPES, key=lambda s: (log_post[s], -SCENE_TYPES.index(s)))
    obj, rel = weights[best]
    obj_post = [a / (a + b) for a, b in obj]
    rel_post = [a / (a + b) for a, b in rel]
    kept = [i for i, p in enumerate(obj_post) if p >= object_threshold]
    kept_set = set(kept)
    kept_rel = [i for i, (r, p) in enumerate(zip(relations, rel_post))
                if p >= relation_threshold and r.subject in kept_set and r.object in kept_set]
    return ParseResult(best, posterior, kept, kept_rel, obj_post, rel_post)
