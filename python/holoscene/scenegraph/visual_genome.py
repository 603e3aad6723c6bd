"""Labelled scenes from Visual Genome's JSON layout (``objects.json``, ``relationships.json`` and optionally
``attributes.json``: lists of ``{"image_id", "objects" | "relationships" | "attributes": [...]}``).

* Categories: an object's first name (``names[0]`` or ``name``), lower case, synonyms resolved
  (:func:`.attributes.canonical_category`).
* Attributes: colour words -> ``color``, size words -> ``size``; other attribute words are not used.
* Relations: a predicate is kept when it is one of Table I's specific words (``model.RELATION_WORDS``, the
  words of docs/scene_graph_schema.md), mapped to its abstract type; words that read against the edge
  direction (``under``, ``has``, ``with``) swap subject and object and take the type's default word. Other
  predicates are counted in the summary and not used.
* Scene type: from ``scene_types`` (image id -> scene type) when given, else inferred from anchor categories
  (:data:`SCENE_ANCHORS`: the scene type with most anchor objects in the image); images with no anchor or a tie
  are skipped and counted.
"""
from __future__ import annotations

import os
from collections import Counter
from typing import Any

from ..io.jsonfile import read_json
from .attributes import REVERSED_WORDS, attribute_of_word, canonical_category
from .model import RELATION_WORDS, SCENE_TYPES
from .scenes import LabelledObject, LabelledRelation, LabelledScene

__all__ = ["SCENE_ANCHORS", "infer_scene_type", "import_visual_genome"]

#: Categories (canonical) that identify a scene type when they appear in an image.
SCENE_ANCHORS: dict[str, tuple[str, ...]] = {
    "bathroom": ("toilet", "bathtub", "shower", "sink"),
    "bedroom": ("bed", "nightstand", "pillow", "blanket"),
    "kitchen": ("refrigerator", "stove", "oven", "microwave", "counter"),
    "living_room": ("sofa", "coffee_table", "fireplace"),
    "office": ("desk", "monitor", "keyboard", "mouse"),
    "dining_room": ("dining_table", "placemat", "chandelier"),
    "conference_room": ("whiteboard", "projector", "conference_table"),
}
_DEFAULT_WORD = {"support": "on", "parent": "inside", "adjacency": "beside"}


def infer_scene_type(names: list[str]) -> str | None:
    """The scene type with the most anchor objects among ``names`` (raw or canonical); None if none or a tie."""
    hits: Counter = Counter()
    for n in names:
        forms = {canonical_category(n), "_".join(str(n).strip().lower().split())}
        for s, anchors in SCENE_ANCHORS.items():
            if forms & set(anchors):
                hits[s] += 1
    if not hits:
        return None
    ranked = hits.most_common(2)
    return None if len(ranked) > 1 and ranked[0][1] == ranked[1][1] else ranked[0][0]


def _load_list(path: str | os.PathLike, key: str) -> list:
    doc = read_json(path, "Visual Genome file")
    if not isinstance(doc, list) or not all(isinstance(d, dict) and "image_id" in d and isinstance(d.get(key, []), list)
                                            for d in doc):
        raise ValueError(f"{path}: expected Visual Genome's layout, a list of {{'image_id', '{key}': [...]}}")
    return doc


def _name(obj: Any, where: str) -> str:
    if not isinstance(obj, dict):
        raise ValueError(f"{where}: expected an object, got {obj!r}")
    names = obj.get("names") or ([obj["name"]] if obj.get("name") else [])
    if not isinstance(names, list) or not names or not isinstance(names[0], str):
        raise ValueError(f"{where}: has no 'names' or 'name'")
    return names[0]


def import_visual_genome(objects_path: str | os.PathLike, relationships_path: str | os.PathLike,
                         attributes_path: str | os.PathLike | None = None,
                         scene_types: dict[Any, str] | None = None) -> tuple[list[LabelledScene], dict]:
    """Labelled scenes (one per image with a scene type) and a summary of what was used and skipped."""
    try:
        return _import(objects_path, relationships_path, attributes_path, scene_types)
    except (TypeError, AttributeError, KeyError) as e:  # a field of the wrong JSON type (e.g. "attributes": 5)
        files = ", ".join(str(p) for p in (objects_path, relationships_path, attributes_path) if p is not None)
        raise ValueError(f"Visual Genome files {files}: malformed record ({type(e).__name__}: {e})") from None


def _import(objects_path, relationships_path, attributes_path, scene_types) -> tuple[list[LabelledScene], dict]:
    stats: Counter = Counter()
    unmapped: Counter = Counter()
    types = {str(k): v for k, v in (scene_types or {}).items()}
    for k, v in types.items():
        if v not in SCENE_TYPES:
            raise ValueError(f"scene_types[{k}]: expected one of {list(SCENE_TYPES)}, got {v!r}")
    images: dict[str, dict] = {}
    for i, img in enumerate(_load_list(objects_path, "objects")):
        objs = images.setdefault(str(img["image_id"]), {"objects": {}, "relationships": []})["objects"]
        for j, o in enumerate(img.get("objects", [])):
            objs[o.get("object_id", f"{i}.{j}")] = {"name": _name(o, f"{objects_path}[{i}].objects[{j}]"),
                                                     "attributes": list(o.get("attributes", []) or [])}
    if attributes_path is not None:
        for i, img in enumerate(_load_list(attributes_path, "attributes")):
            objs = images.setdefault(str(img["image_id"]), {"objects": {}, "relationships": []})["objects"]
            for j, a in enumerate(img.get("attributes", [])):
                rec = objs.setdefault(a.get("object_id", f"a{i}.{j}"),
                                      {"name": _name(a, f"{attributes_path}[{i}].attributes[{j}]"), "attributes": []})
                rec["attributes"].extend(a.get("attributes", []) or [])
    for i, img in enumerate(_load_list(relationships_path, "relationships")):
        rec = images.setdefault(str(img["image_id"]), {"objects": {}, "relationships": []})
        for j, r in enumerate(img.get("relationships", [])):
            where = f"{relationships_path}[{i}].relationships[{j}]"
            ends = []
            for end in ("subject", "object"):
                o = r.get(end)
                name = _name(o, f"{where}.{end}")
                oid = o.get("object_id", f"{where}.{end}")
                rec["objects"].setdefault(oid, {"name": name, "attributes": list(o.get("attributes", []) or [])})
                ends.append(oid)
            rec["relationships"].append((str(r.get("predicate", "")), ends[0], ends[1]))
    scenes = []
    for image_id, rec in images.items():
        stats["images"] += 1
        ids = list(rec["objects"])
        names = [rec["objects"][k]["name"] for k in ids]
        scene_type = types.get(image_id) or infer_scene_type(names)
        if scene_type is None:
            stats["images_without_scene_type"] += 1
            continue
        index = {k: n for n, k in enumerate(ids)}
        objects = []
        for k in ids:
            attrs: dict[str, str] = {}
            for word in rec["objects"][k]["attributes"]:
                kv = attribute_of_word(word) if isinstance(word, str) else None
                if kv:
                    attrs.setdefault(*kv)
                else:
                    stats["attribute_words_unused"] += 1
            objects.append(LabelledObject(canonical_category(rec["objects"][k]["name"]), attrs))
        relations = []
        for predicate, a, b in rec["relationships"]:
            word = " ".join(predicate.lower().split())
            if word not in RELATION_WORDS or a == b:
                unmapped[word] += 1
                continue
            t = RELATION_WORDS[word]
            if word in REVERSED_WORDS:
                a, b, word = b, a, _DEFAULT_WORD[t]
            relations.append(LabelledRelation(index[a], index[b], t, word))
        stats["objects"] += len(objects)
        stats["relations"] += len(relations)
        scenes.append(LabelledScene(f"vg/{image_id}", scene_type, objects, relations))
    summary = {**{k: stats[k] for k in ("images", "images_without_scene_type", "objects", "relations",
                                        "attribute_words_unused")},
               "scenes": len(scenes), "predicates_unmapped": sum(unmapped.values()),
               "top_unmapped_predicates": unmapped.most_common(10)}
    return scenes, summary
