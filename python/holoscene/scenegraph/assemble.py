"""From extracted objects to a :class:`SceneGraph`: relations, MAP parse per room, rooms and doors.

:func:`parse_objects` recomputes the geometric relations of a set of objects and, with priors, keeps the
objects and relations of the MAP parse graph (:func:`.parse.map_parse_graph`, thresholds 0.05) - the step the
keyframe group filter runs on every group and the final graph runs per room. :func:`assemble_graph` adds rooms
(:mod:`.rooms`), colour/size attributes and writes the nodes and edges of the schema.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from .attributes import color_name
from .extraction import ExtractedObject
from .model import SCENE_TYPES, Box3D, ObjectNode, Relation, RoomNode, SceneGraph
from .relations import GeometricRelation, RelationConfig, adjacency_relations, category_prior, compute_relations

__all__ = ["ParsedObjects", "size_word", "parse_objects", "assemble_graph", "rooms_following_support",
           "ground_standing", "carriers_of_floating"]


def size_word(size: Sequence[float]) -> str:
    """Size attribute from the box volume: small (< 0.01 m^3), medium (< 0.25 m^3) or large."""
    v = float(np.prod(size))
    return "small" if v < 0.01 else "medium" if v < 0.25 else "large"


def attributes_of(ob: ExtractedObject) -> dict[str, Any]:
    attrs: dict[str, Any] = {"size": size_word(ob.box.size)}
    if ob.color is not None:
        attrs["color"] = color_name(ob.color)
    return attrs


def ground_standing(objects: Sequence[ExtractedObject], priors, max_supported: float) -> list[ExtractedObject]:
    """``objects`` with the box of every floor-standing object reaching down to the floor (z = 0). A category is
    floor-standing when the priors see less than ``max_supported`` of its instances resting on another object
    (:meth:`.priors.ScenePriors.supported_fraction`; furniture). The depth seen of such an object is often
    only its upper part (a chair's back above a table, a counter's top behind what stands in front), and a box
    floating above the floor puts it on the wrong level for adjacency and its centre too high."""
    if priors is None or max_supported <= 0:
        return list(objects)
    out = []
    for ob in objects:
        f = priors.supported_fraction(ob.category)
        b = ob.box
        if f is not None and f < max_supported and b.bottom > 0.0 and b.top > 0.0:
            ob = dataclasses.replace(ob, box=Box3D((b.center[0], b.center[1], 0.5 * b.top), (b.size[0], b.size[1],
                                                                                             b.top), b.yaw))
        out.append(ob)
    return out


def grow_supporters(objects: Sequence[ExtractedObject], relation_config: RelationConfig | None = None,
                    priors=None) -> list[ExtractedObject]:
    """``objects`` with each supporter's footprint grown (never shrunk) to hold what rests on its top: a top
    reaches under everything it carries, and a partial fit (a counter seen from the front) is thereby completed
    towards the wall. Growth per side is at most ``relation_config.support_reach``; contents (parent) do not
    grow their container. ``priors``: the S-AOG priors for the support choice (:func:`.relations.category_prior`)."""
    cfg = relation_config or RelationConfig()
    objs = list(objects)
    rels = compute_relations([o.box for o in objs], cfg, relation_prior=category_prior([o.category for o in objs], priors))
    inside = {(r.subject, r.object) for r in rels if r.type == "parent"}
    lo_hi: dict[int, list[float]] = {}
    for r in rels:
        if r.type != "support" or (r.subject, r.object) in inside:
            continue
        sup, up = objs[r.object].box, objs[r.subject].box
        c, s_ = math.cos(sup.yaw), math.sin(sup.yaw)
        dx, dy = up.center[0] - sup.center[0], up.center[1] - sup.center[1]
        u, v = c * dx + s_ * dy, -s_ * dx + c * dy  # the carried centre in the supporter's frame
        hx, hy = 0.5 * sup.size[0], 0.5 * sup.size[1]
        e = lo_hi.setdefault(r.object, [-hx, hx, -hy, hy])
        reach = cfg.support_reach
        e[0], e[1] = min(e[0], max(u, -hx - reach)), max(e[1], min(u, hx + reach))
        e[2], e[3] = min(e[2], max(v, -hy - reach)), max(e[3], min(v, hy + reach))
    for j, (x0, x1, y0, y1) in lo_hi.items():
        b = objs[j].box
        c, s_ = math.cos(b.yaw), math.sin(b.yaw)
        mu, mv = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
        centre = (b.center[0] + c * mu - s_ * mv, b.center[1] + s_ * mu + c * mv, b.center[2])
        objs[j] = dataclasses.replace(objs[j], box=Box3D(centre, (x1 - x0, y1 - y0, b.size[2]), b.yaw))
    return objs


def carriers_of_floating(kept: Sequence[ExtractedObject], candidates: Sequence[ExtractedObject],
                         relation_config: RelationConfig | None = None, priors=None) -> list[int]:
    """Indices into ``candidates`` of those that carry an object of ``kept`` which nothing in ``kept`` carries:
    an object above the floor (bottom >= ``floor_height``) with no supporter among ``kept`` rests on something,
    and when the support rules (with the priors, :func:`.relations.category_prior`) choose one of the
    candidates for it, that candidate is real - unless the priors know both categories and never saw the one
    rest on the other (a lamp's box fitted twice, the lower one under the upper). Meant for the nodes a
    frame-count fake rule would remove: a shelf against a wall is counted "in view" from the next room through
    the wall and removed, while the books on its boards, seen often enough, stay in the air. A duplicate of a
    kept supporter rescues nothing (what rests on it is carried already)."""
    cfg = relation_config or RelationConfig()
    kept, candidates = list(kept), list(candidates)
    if not kept or not candidates:
        return []

    def supporters(objs: list[ExtractedObject]) -> dict[int, int]:
        rels = compute_relations([o.box for o in objs], cfg,
                                 relation_prior=category_prior([o.category for o in objs], priors))
        return {r.subject: r.object for r in rels if r.type == "support"}

    carried = supporters(kept)
    floating = [i for i, o in enumerate(kept) if i not in carried and o.box.bottom >= cfg.floor_height]
    if not floating:
        return []
    def seen_resting(a: str, b: str) -> bool:
        known = priors is not None and priors.knows(a) and priors.knows(b)
        return not known or priors.relation_counts_of(a, "support", b)[0] > 0

    objs = kept + candidates
    sup = supporters(objs)
    return sorted({sup[i] - len(kept) for i in floating if sup.get(i, -1) >= len(kept)
                   and seen_resting(objs[i].category, objs[sup[i]].category)})


def rooms_following_support(objects: Sequence[ExtractedObject], object_room: Sequence[int],
                            relation_config: RelationConfig | None = None, priors=None) -> list[int]:
    """``object_room`` with every object moved to the room of the object at the bottom of its support chain.
    Support is physical contact, blind to rooms; the room tracker places an object where the camera saw it most,
    which can part a cup from its desk when the desk was mostly seen through a doorway. ``priors`` as in
    :func:`grow_supporters`."""
    rels = compute_relations([o.box for o in objects], relation_config,
                             relation_prior=category_prior([o.category for o in objects], priors))
    sup = {r.subject: r.object for r in rels if r.type == "support"}
    out = []
    for i in range(len(object_room)):
        k, seen = i, {i}
        while k in sup and sup[k] not in seen:  # chains are acyclic; the guard only bounds the walk
            k = sup[k]
            seen.add(k)
        out.append(int(object_room[k]))
    return out


def evidence_frames(objects: Sequence[ExtractedObject], overlap: float = 0.3) -> list[int]:
    """Frames each object's detections count for in MAP (``frame_evidence``): its frame count, but 1 when its box
    overlaps (3D IoU >= ``overlap``) an object of another category seen in more frames - then it is most likely
    that object under a confused label (a TV read as a monitor in 9 of 79 looks), and its repeats are no evidence."""
    from .merge import box_iou

    n = [max(o.n_frames, 1) for o in objects]
    out = list(n)
    for i, a in enumerate(objects):
        for j, b in enumerate(objects):
            if b.category != a.category and n[j] > n[i] and box_iou(a.box, b.box) >= overlap:
                out[i] = 1
                break
    return out


@dataclass
class ParsedObjects:
    """Kept objects (their posteriors), the relations among them (indices into ``objects``), the scene type."""

    objects: list[ExtractedObject]
    posteriors: list[float | None]
    relations: list[GeometricRelation]
    scene_type: str | None = None
    scene_posterior: dict[str, float] = field(default_factory=dict)


def parse_objects(objects: Sequence[ExtractedObject], priors, use_map: bool = True,
                  relation_config: RelationConfig | None = None, object_threshold: float = 0.05,
                  relation_threshold: float = 0.05, rooms: Sequence[object] | None = None,
                  map_attributes: bool = False, scene_type: str | None = None,
                  frame_evidence: bool = False) -> ParsedObjects:
    """Relations of ``objects``, then (``use_map`` and priors given) the MAP parse graph's objects and
    relations. Without MAP every object and relation is kept; the scene type is still the priors' posterior
    mode when priors are given. ``map_attributes``: pass the observed colour to MAP (off by default: the mean
    colour of a shaded surface is often not its albedo's name - a white shelf seen grey - and the attribute
    likelihood then vetoes a real object). ``scene_type`` fixes the room's scene type (from the room tracker)."""
    objs = list(objects)
    cfg = relation_config or RelationConfig()
    cats = [o.category for o in objs]
    rels = compute_relations([o.box for o in objs], cfg, rooms, category_prior(cats, priors), cats)
    if priors is None or not objs:
        return ParsedObjects(objs, [None] * len(objs), rels)
    from .parse import CandidateObject, CandidateRelation, map_parse_graph

    looks = evidence_frames(objs) if frame_evidence else [1] * len(objs)
    cands = [CandidateObject(o.category, float(o.score),
                             {k: v for k, v in attributes_of(o).items() if k == "color"} if map_attributes else {},
                             n)
             for o, n in zip(objs, looks)]
    crels = [CandidateRelation(r.subject, r.object, r.type, float(r.probability)) for r in rels]
    res = map_parse_graph(cands, crels, priors, object_threshold, relation_threshold, scene_type=scene_type,
                          frame_evidence=frame_evidence)
    if not use_map:
        return ParsedObjects(objs, [None] * len(objs), rels, res.scene_type, dict(res.scene_posterior))
    keep = sorted(res.objects)
    new_index = {old: k for k, old in enumerate(keep)}
    kept_rels = []
    for ri in sorted(res.relations):
        r = rels[ri]
        if r.subject in new_index and r.object in new_index:
            kept_rels.append(GeometricRelation(new_index[r.subject], new_index[r.object], r.type,
                                               float(res.relation_posterior[ri]), r.specific))
    if cfg.adjacency_after_map:
        kept_cands = [cands[i] for i in keep]
        kept_rels = [r for r in kept_rels if r.type != "adjacency"] + _adjacency_after_map(
            [objs[i] for i in keep], kept_cands, kept_rels, cfg, priors, res.scene_type, relation_threshold,
            frame_evidence, [rooms[i] for i in keep] if rooms is not None else None)
    return ParsedObjects([objs[i] for i in keep], [float(res.object_posterior[i]) for i in keep], kept_rels,
                         res.scene_type, dict(res.scene_posterior))


def _adjacency_after_map(objs, cands, kept_rels, cfg: RelationConfig, priors, scene_type: str,
                         relation_threshold: float, frame_evidence: bool, rooms) -> list[GeometricRelation]:
    """Adjacency among the objects MAP kept (levels and support pairs from its kept support relations), kept
    where MAP under the chosen scene type keeps them (object posteriors do not change with the scene type
    fixed, so every kept object stays)."""
    from .parse import CandidateRelation, map_parse_graph

    supporter = {r.subject: r.object for r in kept_rels if r.type == "support"}
    adj = adjacency_relations([o.box for o in objs], supporter, cfg, rooms, [o.category for o in objs])
    if not adj:
        return []
    res = map_parse_graph(cands, [CandidateRelation(r.subject, r.object, r.type, float(r.probability)) for r in adj],
                          priors, 0.0, relation_threshold, scene_type=scene_type, frame_evidence=frame_evidence)
    return [GeometricRelation(adj[k].subject, adj[k].object, "adjacency", float(res.relation_posterior[k]),
                              adj[k].specific) for k in res.relations]


def assemble_graph(objects: Sequence[ExtractedObject], object_room: Sequence[int], priors, use_map: bool,
                   relation_config: RelationConfig | None = None, attributes: dict | None = None,
                   posteriors: Sequence[float | None] | None = None, map_attributes: bool = False,
                   object_threshold: float = 0.05, relation_threshold: float = 0.05,
                   room_types: Sequence[str] | None = None, frame_evidence: bool = False) -> SceneGraph:
    """The scene graph of ``objects`` with ``object_room[i]`` the room index of object i: per room the
    relations and (``use_map``) the MAP parse, whose scene type names the room (an object supported by one of
    another room joins that room: :func:`rooms_following_support`); ``posteriors`` (per object)
    become the scores where MAP does not run; ``room_types`` (per room) fix the scene types MAP uses;
    ``frame_evidence``: see :func:`parse_objects`."""
    objs = grow_supporters(objects, relation_config, priors)
    n_rooms = max(object_room, default=-1) + 1
    object_room = rooms_following_support(objs, object_room, relation_config, priors)
    g = SceneGraph(attributes=dict(attributes or {}))
    room_ids = [f"room_{r}" for r in range(n_rooms)]
    kept: list[tuple[int, ExtractedObject, float | None]] = []  # (room, object, score)
    room_rel: list[tuple[int, GeometricRelation]] = []
    offsets = []
    for r in range(n_rooms):
        members = [i for i in range(len(objs)) if object_room[i] == r]
        parsed = parse_objects([objs[i] for i in members], priors, use_map, relation_config, object_threshold,
                               relation_threshold, map_attributes=map_attributes,
                               scene_type=room_types[r] if room_types is not None else None,
                               frame_evidence=frame_evidence)
        offsets.append(len(kept))
        member_of = {id(objs[i]): i for i in members}
        for ob, p in zip(parsed.objects, parsed.posteriors):
            prior_score = posteriors[member_of[id(ob)]] if posteriors is not None else None
            kept.append((r, ob, p if p is not None else prior_score if prior_score is not None else ob.score))
        room_rel += [(r, rel) for rel in parsed.relations]
        scene = parsed.scene_type if parsed.scene_type in SCENE_TYPES else SCENE_TYPES[0]
        g.add_room(RoomNode(room_ids[r], scene, None,
                            {"scene_posterior": {k: round(v, 4) for k, v in parsed.scene_posterior.items()}}
                            if parsed.scene_posterior else {}))
    ids = []
    for k, (r, ob, score) in enumerate(kept):
        oid = f"obj_{k}"
        ids.append(oid)
        attrs = attributes_of(ob)
        attrs["frames"] = ob.n_frames
        if ob.tag_ids:
            attrs["apriltags"] = ob.tag_ids
        g.add_object(ObjectNode(oid, ob.category, ob.box, room=room_ids[r], color=ob.color, attributes=attrs,
                                score=None if score is None else float(min(max(score, 0.0), 1.0))))
    for r, rel in room_rel:
        a, b = ids[offsets[r] + rel.subject], ids[offsets[r] + rel.object]
        try:
            g.add_relation(Relation(a, b, rel.type, rel.specific, float(min(max(rel.probability, 0.0), 1.0))))
        except ValueError:
            continue  # a duplicate/contradicting pair: the first (more probable supporter) stays
    g.validate()
    return g
