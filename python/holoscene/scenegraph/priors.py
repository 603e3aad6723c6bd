"""S-AOG scene priors (system B): counts learned from labelled scenes and the Or-node branching probabilities
derived from them by normalised counts (eq. 7), for the seven scene types; docs/equations.md, "System B: S-AOG
priors and MAP parse graph".

Or-nodes and their branches (n = counts over the training scenes):

* scene type: P(s) = n_s / sum n  (the root Or-node);
* per scene type and category, the instance count: P(N_c = k | s) = n_{s,c,k} / n_s; an object parse uses its
  continuation ratio ``instance_probability(s, c, k)`` = P(N_c >= k | N_c >= k-1, s), the prior probability
  that the k-th object of category c exists in a room of type s;
* per scene type, category and attribute key, the value: P(v | c, s) = n_{s,c,v} / n_{s,c};
* per category (all scene types together), the box extents of the labelled objects that carry a size:
  ``size_counts[c][e][k]`` = objects whose extent e (``long`` / ``short``: the sorted horizontal sides,
  ``height``) rounds to k cm; :meth:`ScenePriors.size_quantile` reads quantiles from them. A priors file without
  sizes knows no size (no completion: :mod:`.size_prior`);
* per scene type, subject category, relation type and object category:
  ``relation_probability(s, a, t, b)`` = the fraction of a-objects in s-rooms with a t-relation to a b-object
  (adjacency counted in both directions).

Back-off (``smoothing`` alpha; alpha = 0 gives the bare normalised counts of eq. 7): every scene-specific ratio
x / n is estimated as (x + alpha * g) / (n + alpha), where g is the same ratio over all scene types, itself
(X + alpha * u) / (N + alpha) with u = ``unseen_probability`` (0.5 by default). A category the priors never saw
gets ``unseen_probability`` for its instances and relations and a neutral attribute ratio, so a real detector's
vocabulary is neither dropped nor used as evidence for a scene type: with u = 0.5 its MAP posterior is its
detection score. The prior of a 2nd, 3rd ... instance is floored at ``min_instance_probability`` (0.01): counts
never seen in training (the 7th chair when rooms had at most 6) stay possible for a confident detection.
"""
from __future__ import annotations

import json
import os
from collections import defaultdict
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from typing import Any, Iterable

import numpy as np
from ..config import Config, option
from ..io.atomic import atomic_write
from ..io.jsonfile import read_json
from .model import RELATION_TYPES, SCENE_TYPES
from .scenes import LabelledScene

__all__ = ["PRIORS_FORMAT", "PRIORS_VERSION", "ScenePriors", "PriorsConfig", "branching_probabilities",
           "learn_priors", "default_priors", "DEFAULT_PRIORS_FILE", "SIZE_EXTENTS"]

PRIORS_FORMAT = "holoscene.scene_priors"
PRIORS_VERSION = 1
#: Package data file of :func:`default_priors` (in ``holoscene/scenegraph/``).
DEFAULT_PRIORS_FILE = "default_priors.json"
#: The extents of a labelled size: the sorted horizontal sides and the height.
SIZE_EXTENTS = ("long", "short", "height")


def branching_probabilities(counts: dict[Any, float], smoothing: float = 0.0) -> dict[Any, float]:
    """Eq. 7: an Or-node's branch probabilities are its normalised counts, P(i) = (n_i + alpha) / sum_j (n_j +
    alpha). ValueError for negative counts or when every count (and alpha) is zero."""
    if any(v < 0 for v in counts.values()):
        raise ValueError(f"counts: must be >= 0, got {counts}")
    total = sum(counts.values()) + smoothing * len(counts)
    if total <= 0:
        raise ValueError(f"counts: at least one branch must have a count (got {counts})")
    return {k: (v + smoothing) / total for k, v in counts.items()}


@dataclass
class PriorsConfig(Config):
    """How counts become probabilities (stored with the priors)."""

    smoothing: float = option(1.0, ge=0.0, doc="pseudo-count alpha of the back-off to the all-scene-types ratio")
    unseen_probability: float = option(0.5, gt=0.0, lt=1.0,
                                       doc="prior of an object or relation of a category the priors never saw")
    min_instance_probability: float = option(0.01, ge=0.0, lt=1.0,
                                             doc="floor of the prior of a 2nd, 3rd ... object of a category: "
                                                 "counts beyond the training scenes' stay possible")


def _nested():
    return defaultdict(_nested)


class ScenePriors:
    """Counts of the S-AOG's Or-node branches per scene type, and the probabilities derived from them.

    Built by :func:`learn_priors` (or :meth:`add_scene`), stored as versioned JSON (:meth:`save` / :meth:`load`).
    """

    def __init__(self, config: PriorsConfig | None = None, source: dict | None = None) -> None:
        self.config = config or PriorsConfig()
        self.source: dict = dict(source or {})
        self.scene_counts: dict[str, int] = {s: 0 for s in SCENE_TYPES}
        # scene -> category -> {k: number of scenes with exactly k instances (k >= 1)}
        self.instance_counts: dict[str, dict[str, dict[int, int]]] = {s: {} for s in SCENE_TYPES}
        # scene -> category -> key -> value -> count
        self.attribute_counts: dict[str, dict[str, dict[str, dict[str, int]]]] = {s: {} for s in SCENE_TYPES}
        # scene -> subject category -> type -> object category -> subjects with such a relation
        self.relation_counts: dict[str, dict[str, dict[str, dict[str, int]]]] = {s: {} for s in SCENE_TYPES}
        # category -> extent (long / short / height) -> {centimetres: objects}
        self.size_counts: dict[str, dict[str, dict[int, int]]] = {}
        self._cache: dict = {}

    # ---- learning -------------------------------------------------------------------------------
    def add_scene(self, scene: LabelledScene) -> None:
        """Count one labelled scene."""
        s = scene.scene_type
        self.scene_counts[s] += 1
        per_cat: dict[str, int] = defaultdict(int)
        for o in scene.objects:
            per_cat[o.category] += 1
            if o.size is not None:
                self._count_size(o.category, o.size)
            for key, value in o.attributes.items():
                v = _attr_value(value)
                if v is not None:
                    d = self.attribute_counts[s].setdefault(o.category, {}).setdefault(str(key), {})
                    d[v] = d.get(v, 0) + 1
        for c, k in per_cat.items():
            h = self.instance_counts[s].setdefault(c, {})
            h[k] = h.get(k, 0) + 1
        seen = set()
        for r in scene.relations:
            ends = [(r.subject, r.object)] + ([(r.object, r.subject)] if r.type == "adjacency" else [])
            for a, b in ends:
                key = (a, r.type, scene.objects[b].category)
                if a != b and key not in seen:  # a subject counts once per (type, object category)
                    seen.add(key)
                    d = self.relation_counts[s].setdefault(scene.objects[a].category, {}).setdefault(r.type, {})
                    d[key[2]] = d.get(key[2], 0) + 1
        self._cache.clear()

    def _count_size(self, category: str, size) -> None:
        long, short = sorted((float(size[0]), float(size[1])), reverse=True)
        per = self.size_counts.setdefault(category, {})
        for name, v in zip(SIZE_EXTENTS, (long, short, float(size[2]))):
            h = per.setdefault(name, {})
            k = max(1, int(round(100.0 * v)))
            h[k] = h.get(k, 0) + 1

    # ---- vocabulary -----------------------------------------------------------------------------
    @property
    def n_scenes(self) -> int:
        """Number of labelled scenes counted."""
        return sum(self.scene_counts.values())

    @property
    def categories(self) -> set[str]:
        """Every category the priors saw."""
        return {c for d in self.instance_counts.values() for c in d}

    def knows(self, category: str) -> bool:
        """Whether ``category`` occurs in the counted scenes."""
        return category in self._known()

    def _known(self) -> set[str]:
        if "known" not in self._cache:
            self._cache["known"] = self.categories
        return self._cache["known"]

    # ---- probabilities --------------------------------------------------------------------------
    def _backoff(self, x: float, n: float, g: float) -> float:
        a = self.config.smoothing
        if n + a <= 0:
            return g
        return (x + a * g) / (n + a)

    def scene_prior(self) -> dict[str, float]:
        """P(s) over the seven scene types (eq. 7 with add-alpha smoothing)."""
        if self.n_scenes == 0 and self.config.smoothing == 0:
            return {s: 1.0 / len(SCENE_TYPES) for s in SCENE_TYPES}
        return branching_probabilities(self.scene_counts, self.config.smoothing)

    def _at_least(self, scene: str | None, category: str, k: int) -> tuple[int, int]:
        """(scenes with >= k instances, scenes with >= k-1 instances) of ``category``; all types if scene None."""
        scenes = SCENE_TYPES if scene is None else (scene,)
        ge_k = ge_km1 = 0
        for s in scenes:
            h = self.instance_counts[s].get(category, {})
            ge_k += sum(n for j, n in h.items() if j >= k)
            ge_km1 += self.scene_counts[s] if k == 1 else sum(n for j, n in h.items() if j >= k - 1)
        return ge_k, ge_km1

    def _max_count(self, category: str) -> int:
        key = ("max", category)
        if key not in self._cache:
            self._cache[key] = max((k for d in self.instance_counts.values() for k in d.get(category, {})), default=0)
        return self._cache[key]

    def count_distribution(self, scene: str, category: str) -> dict[int, float]:
        """P(N_c = k | s) for k = 0..max seen (eq. 7 normalised counts; empty for a scene type never seen)."""
        h = dict(self.instance_counts[scene].get(category, {}))
        n = self.scene_counts[scene]
        if n == 0:
            return {}
        counts = {0: n - sum(h.values()), **h}
        return {k: v / n for k, v in sorted(counts.items())}

    def instance_probability(self, scene: str, category: str, k: int = 1) -> float:
        """Prior that the k-th object (k >= 1) of ``category`` exists in a room of type ``scene``:
        P(N_c >= k | N_c >= k-1, s), backed off to all scene types, then to ``unseen_probability``; for k >= 2 at
        least ``min_instance_probability`` (a real room may hold more chairs than any training room); every k
        beyond the largest count seen + 1 gets the value of that first unseen count."""
        if k < 1:
            raise ValueError(f"k: must be >= 1, got {k}")
        if not self.knows(category):
            return self.config.unseen_probability
        top = self._max_count(category)
        if k > top + 1:  # no scene had k-1 of them: no more plausible than the first count never seen
            k = top + 1
        key = ("inst", scene, category, k)
        if key not in self._cache:
            u = self.config.unseen_probability
            x, n = self._at_least(None, category, k)
            g = self._backoff(x, n, u)
            x, n = self._at_least(scene, category, k)
            p = self._backoff(x, n, g)
            self._cache[key] = max(p, self.config.min_instance_probability) if k >= 2 else p
        return self._cache[key]

    def _attr(self, scene: str | None, category: str | None, key: str) -> tuple[dict[str, int], int]:
        ckey = ("attr_counts", scene, category, key)
        if ckey not in self._cache:
            self._cache[ckey] = self._attr_counts(scene, category, key)
        return self._cache[ckey]

    def _attr_counts(self, scene: str | None, category: str | None, key: str) -> tuple[dict[str, int], int]:
        scenes = SCENE_TYPES if scene is None else (scene,)
        counts: dict[str, int] = defaultdict(int)
        for s in scenes:
            for c, per_key in self.attribute_counts[s].items():
                if category is None or c == category:
                    for v, n in per_key.get(key, {}).items():
                        counts[v] += n
        return counts, sum(counts.values())

    def attribute_probability(self, scene: str | None, category: str | None, key: str, value: Any) -> float:
        """P(value | category, scene) of attribute ``key``, backed off scene -> category -> all objects ->
        uniform over the values seen (+1 for an unseen value). ``scene``/``category`` None: marginal."""
        v = _attr_value(value)
        ckey = ("attr", scene, category, key, v)
        if ckey in self._cache:
            return self._cache[ckey]
        all_counts, all_n = self._attr(None, None, key)
        p = 1.0 / (len(all_counts) + 1)
        p = self._backoff(all_counts.get(v, 0), all_n, p)
        if category is not None:
            c_counts, c_n = self._attr(None, category, key)
            p = self._backoff(c_counts.get(v, 0), c_n, p)
            if scene is not None:
                s_counts, s_n = self._attr(scene, category, key)
                p = self._backoff(s_counts.get(v, 0), s_n, p)
        self._cache[ckey] = p
        return p

    def attribute_ratio(self, scene: str, category: str, attributes: dict[str, Any]) -> float:
        """Likelihood ratio of an object's attributes if it is a real ``category`` in a ``scene`` room vs a
        fake (attribute values drawn like any object's): prod_k P(v_k | c, s) / P(v_k). Keys the priors never
        saw contribute 1."""
        ratio = 1.0
        for key, value in attributes.items():
            v = _attr_value(value)
            if v is None or not self._attr(None, None, str(key))[1]:
                continue
            ratio *= (self.attribute_probability(scene, category, str(key), v)
                      / self.attribute_probability(None, None, str(key), v))
        return ratio

    def _relations(self, scene: str | None, subject: str, type: str, obj: str) -> tuple[int, int]:
        """(subjects with a ``type`` relation to an ``obj``, all subjects) in ``scene`` rooms (None: all)."""
        scenes = SCENE_TYPES if scene is None else (scene,)
        x = n = 0
        for s in scenes:
            x += self.relation_counts[s].get(subject, {}).get(type, {}).get(obj, 0)
            n += sum(k * m for k, m in self.instance_counts[s].get(subject, {}).items())
        return x, n

    def relation_counts_of(self, subject: str, type: str, obj: str) -> tuple[int, int]:
        """(``subject`` instances with a ``type`` relation to an ``obj``-object, all ``subject`` instances) over
        the labelled scenes of every scene type: the raw counts behind :meth:`relation_probability`."""
        if type not in RELATION_TYPES:
            raise ValueError(f"type: expected one of {list(RELATION_TYPES)}, got {type!r}")
        return self._relations(None, subject, type, obj)

    def supported_fraction(self, category: str) -> float | None:
        """Share of the ``category`` instances of all labelled scenes that rest on another object (a support
        relation; each object has at most one supporter), None for a category the priors never saw. Near 0:
        the category stands on the floor (furniture)."""
        if not self.knows(category):
            return None
        key = ("supported", category)
        if key not in self._cache:
            x = sum(sum(self.relation_counts[s].get(category, {}).get("support", {}).values()) for s in SCENE_TYPES)
            n = sum(k * m for s in SCENE_TYPES for k, m in self.instance_counts[s].get(category, {}).items())
            self._cache[key] = min(x / n, 1.0) if n else None
        return self._cache[key]

    def relation_probability(self, scene: str, subject: str, type: str, obj: str) -> float:
        """Prior that a ``subject``-object in a ``scene`` room has a ``type`` relation to an ``obj``-object,
        backed off to all scene types, then to ``unseen_probability`` (also for a category never seen)."""
        if type not in RELATION_TYPES:
            raise ValueError(f"type: expected one of {list(RELATION_TYPES)}, got {type!r}")
        u = self.config.unseen_probability
        if not (self.knows(subject) and self.knows(obj)):
            return u
        key = ("rel", scene, subject, type, obj)
        if key not in self._cache:
            g = self._backoff(*self._relations(None, subject, type, obj), u)
            self._cache[key] = self._backoff(*self._relations(scene, subject, type, obj), g)
        return self._cache[key]

    def has_sizes(self, category: str) -> bool:
        """Whether labelled sizes of ``category`` were counted."""
        return bool(self.size_counts.get(category))

    def size_quantile(self, category: str, extent: str, q: float) -> float | None:
        """The ``q`` quantile (0..1) of a category's labelled ``extent`` (``long``, ``short``: sorted horizontal
        sides; ``height``) in metres, None when no size of it was counted (lower value of the 1 cm bins)."""
        if extent not in SIZE_EXTENTS:
            raise ValueError(f"extent: expected one of {list(SIZE_EXTENTS)}, got {extent!r}")
        if not 0.0 <= q <= 1.0:
            raise ValueError(f"q: expected a quantile in [0, 1], got {q!r}")
        h = self.size_counts.get(category, {}).get(extent)
        if not h:
            return None
        keys = sorted(h)
        cum = np.cumsum([h[k] for k in keys])
        i = int(np.searchsorted(cum, q * cum[-1], side="left"))
        return keys[min(i, len(keys) - 1)] / 100.0

    # ---- JSON -----------------------------------------------------------------------------------
    def to_dict(self) -> dict:
        """The priors as the versioned JSON document."""
        return {"format": PRIORS_FORMAT, "version": PRIORS_VERSION, "config": self.config.to_dict(),
                "source": self.source, "scene_counts": dict(self.scene_counts),
                "instance_counts": {s: {c: {str(k): n for k, n in sorted(h.items())} for c, h in sorted(d.items())}
                                    for s, d in self.instance_counts.items()},
                "attribute_counts": self.attribute_counts, "relation_counts": self.relation_counts,
                "size_counts": {c: {e: {str(k): n for k, n in sorted(h.items())} for e, h in per.items()}
                                for c, per in sorted(self.size_counts.items())}}

    @classmethod
    def from_dict(cls, doc: Any) -> "ScenePriors":
        """Priors from ``to_dict``'s form; ValueError naming the field."""
        if not isinstance(doc, dict):
            raise ValueError(f"document: expected an object, got {type(doc).__name__}")
        if doc.get("format") != PRIORS_FORMAT:
            raise ValueError(f"format: expected {PRIORS_FORMAT!r}, got {doc.get('format')!r}")
        if doc.get("version") != PRIORS_VERSION:
            raise ValueError(f"version: {doc.get('version')!r} is not supported "
                             f"(this reader reads version {PRIORS_VERSION})")
        p = cls(PriorsConfig.from_dict(doc.get("config", {})), doc.get("source", {}))
        for name in ("scene_counts", "instance_counts", "attribute_counts", "relation_counts"):
            part = doc.get(name, {})
            if not isinstance(part, dict) or set(part) - set(SCENE_TYPES):
                raise ValueError(f"{name}: expected an object keyed by scene types {list(SCENE_TYPES)}, "
                                 f"got {sorted(part) if isinstance(part, dict) else type(part).__name__}")
        for s, n in doc.get("scene_counts", {}).items():
            p.scene_counts[s] = _count(n, f"scene_counts.{s}")
        for s, d in doc.get("instance_counts", {}).items():
            w = f"instance_counts.{s}"
            p.instance_counts[s] = {c: {_instances(k, f"{w}.{c}"): _count(n, f"{w}.{c}.{k}") for k, n in h.items()}
                                    for c, h in d.items()}
            for c, h in p.instance_counts[s].items():  # more scenes holding c than scenes of s: probabilities > 1
                if sum(h.values()) > p.scene_counts[s]:
                    raise ValueError(f"{w}.{c}: counts {sum(h.values())} scenes, more than scene_counts.{s} "
                                     f"= {p.scene_counts[s]}")
        for name in ("attribute_counts", "relation_counts"):
            for s, d in doc.get(name, {}).items():
                getattr(p, name)[s] = {c: {k: {v: _count(n, f"{name}.{s}.{c}.{k}.{v}") for v, n in vals.items()}
                                           for k, vals in per.items()} for c, per in d.items()}
        for s, per_subject in p.relation_counts.items():  # a (type, object) counted by more subjects than exist
            for c, per_type in per_subject.items():
                n = sum(k * m for k, m in p.instance_counts[s].get(c, {}).items())
                for t, objs in per_type.items():
                    for o, x in objs.items():
                        if x > n:
                            raise ValueError(f"relation_counts.{s}.{c}.{t}.{o}: {x} subjects, more than the {n} "
                                             f"instances of {c!r} in instance_counts.{s}")
        sizes = doc.get("size_counts", {})  # optional: files written before sizes were learned have none
        if not isinstance(sizes, dict):
            raise ValueError(f"size_counts: expected an object keyed by category, got {type(sizes).__name__}")
        for c, per in sizes.items():
            w = f"size_counts.{c}"
            if not isinstance(per, dict) or set(per) - set(SIZE_EXTENTS):
                raise ValueError(f"{w}: expected an object keyed by {list(SIZE_EXTENTS)}, got {per!r}")
            for e, h in per.items():
                if not isinstance(h, dict):
                    raise ValueError(f"{w}.{e}: expected an object {{centimetres: count}}, got {h!r}")
            p.size_counts[c] = {e: {_instances(k, f"{w}.{e}", "centimetres"): _count(n, f"{w}.{e}.{k}")
                                    for k, n in h.items()} for e, h in per.items()}
        return p

    def save(self, path: str | os.PathLike) -> None:
        """Write the priors as versioned JSON, atomically."""
        with atomic_write(path, "w") as f:
            json.dump(self.to_dict(), f, indent=1, sort_keys=True)
            f.write("\n")

    @classmethod
    def load(cls, path: str | os.PathLike) -> "ScenePriors":
        """Priors from ``path`` (OSError if unreadable; ValueError naming the path and key if invalid)."""
        doc = read_json(path, "priors")
        try:
            return cls.from_dict(doc)
        except (ValueError, AttributeError, TypeError) as e:
            raise ValueError(f"{path}: {e}") from None


def _count(n: Any, where: str) -> int:
    if isinstance(n, bool) or not isinstance(n, int) or n < 0:
        raise ValueError(f"{where}: expected a count (integer >= 0), got {n!r}")
    return n


def _instances(key: Any, where: str, what: str = "instance counts") -> int:
    if not str(key).isdigit() or int(key) < 1:
        raise ValueError(f"{where}: expected {what} (integers >= 1) as keys, got {key!r}")
    return int(key)


def _attr_value(value: Any) -> str | None:
    """Attribute values the priors count: strings (lower case), booleans and integers as text."""
    if isinstance(value, str):
        return value.strip().lower() or None
    if isinstance(value, (bool, int)):
        return str(value).lower()
    return None


def learn_priors(scenes: Iterable[LabelledScene], config: PriorsConfig | None = None,
                 source: dict | None = None) -> ScenePriors:
    """Count ``scenes`` into new priors."""
    priors = ScenePriors(config, source)
    for s in scenes:
        priors.add_scene(s)
    return priors


@lru_cache(maxsize=1)
def _default() -> ScenePriors:
    ref = resources.files(__package__).joinpath(DEFAULT_PRIORS_FILE)
    with resources.as_file(ref) as path:
        return ScenePriors.load(path)


def default_priors() -> ScenePriors:
    """The priors shipped in the package, learned by ``holoscene learn-priors`` on simulator scenes (command and
    seeds: docs/labelled_scenes.md). A fresh copy each call (callers may add scenes)."""
    return ScenePriors.from_dict(_default().to_dict())
