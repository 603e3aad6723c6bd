"""S-AOG priors + MAP parse graph (issue 11) on simulated rooms of seeds not used for learning the priors.

Two inputs, both from the indoor simulator with world seeds disjoint from the default priors' (100000-100299):

1. **GT rooms, synthetic candidates** (``--worlds`` worlds from ``--first-seed``, 3 rooms each): every GT object
   is a candidate with probability 0.8 and score ~ Beta(6, 2); each room gets Poisson(2) fake candidates of a
   category drawn uniformly from the simulator's vocabulary, score ~ Beta(2, 5). Every GT relation between two
   candidates is a candidate relation with probability ~ Beta(6, 2), plus Poisson(2) fake relations between
   random candidates (random type, probability ~ Beta(2, 5)).
2. **Simulated detector, per frame** (``--sequences`` rendered sequences of ``--frames`` frames): the raw
   detections of one frame (``detections/<t>.json``: the simulator's detector with its misses, duplicates,
   confusions and false positives, some out of context) are the candidates; the frame's room type
   (``gt/frames.json``) is the truth. Also per room: the frames' detections of a room merged per GT object
   (max score) in the room of that object (the oracle merge stands in for the 3D extraction; a frame also sees
   objects of other rooms through doorways), false positives kept one by one in the camera's room.

Scene type: MAP with the shipped default priors, MAP with priors learned on only 30 other worlds, the anchor
rule of the Visual Genome importer (scene type with most anchor objects among candidates scored >= 0.5), and the
majority class. Objects (input 1): precision/recall of the kept set against real candidates, before MAP (all
kept) and after. Input 2: fraction of true detections kept and of false ones (fp, fp_context, confusion) dropped.

    PYTHONPATH=python python3 benchmarks/scenegraph_priors.py [--worlds 200] [--sequences 4] [--frames 24]
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np


from holoscene.pipelines.learn_priors import sim_world_rooms, simulated_scenes  # noqa: E402
from holoscene.scenegraph.parse import CandidateObject, CandidateRelation, map_parse_graph  # noqa: E402
from holoscene.scenegraph.priors import default_priors, learn_priors  # noqa: E402
from holoscene.scenegraph.visual_genome import infer_scene_type  # noqa: E402


def anchor_rule(objects) -> str | None:
    return infer_scene_type([o.category for o in objects if o.score >= 0.5])


def synthetic_candidates(scene, vocab, rng):
    """(objects, relations, is_real objects, is_real relations) of one labelled scene."""
    keep = [i for i in range(len(scene.objects)) if rng.random() < 0.8]
    index = {i: n for n, i in enumerate(keep)}
    objs = [CandidateObject(scene.objects[i].category, float(rng.beta(6, 2)), dict(scene.objects[i].attributes))
            for i in keep]
    real = [True] * len(objs)
    for _ in range(rng.poisson(2.0)):
        objs.append(CandidateObject(vocab[int(rng.integers(len(vocab)))], float(rng.beta(2, 5))))
        real.append(False)
    rels, rel_real = [], []
    for r in scene.relations:
        if r.subject in index and r.object in index:
            rels.append(CandidateRelation(index[r.subject], index[r.object], r.type, float(rng.beta(6, 2))))
            rel_real.append(True)
    if len(objs) >= 2:
        for _ in range(rng.poisson(2.0)):
            a, b = rng.choice(len(objs), size=2, replace=False)
            t = ("support", "parent", "adjacency")[int(rng.integers(3))]
            rels.append(CandidateRelation(int(a), int(b), t, float(rng.beta(2, 5))))
            rel_real.append(False)
    return objs, rels, real, rel_real


def prf(tp: int, n_pred: int, n_true: int) -> dict:
    p = tp / n_pred if n_pred else 0.0
    r = tp / n_true if n_true else 0.0
    return {"precision": round(p, 4), "recall": round(r, 4), "f1": round(2 * p * r / (p + r), 4) if p + r else 0.0}


def bench_synthetic(args, methods) -> dict:
    rng = np.random.default_rng(args.seed)
    scenes = simulated_scenes(range(args.first_seed, args.first_seed + args.worlds))
    vocab = sorted(default_priors().categories)
    correct = Counter()
    counts = defaultdict(Counter)
    ms = []
    for scene in scenes:
        objs, rels, real, rel_real = synthetic_candidates(scene, vocab, rng)
        for name, fn in methods.items():
            if name.startswith("MAP"):
                t0 = time.perf_counter()
                res = fn(objs, rels)
                ms.append(1000 * (time.perf_counter() - t0))
                pred = res.scene_type
                if name == "MAP, default priors":
                    c = counts["objects"]
                    c["true"] += sum(real)
                    c["base_pred"] += len(objs)
                    c["base_tp"] += sum(real)
                    c["map_pred"] += len(res.objects)
                    c["map_tp"] += sum(real[i] for i in res.objects)
                    c = counts["relations"]
                    c["true"] += sum(rel_real)
                    c["base_pred"] += len(rels)
                    c["base_tp"] += sum(rel_real)
                    c["map_pred"] += len(res.relations)
                    c["map_tp"] += sum(rel_real[i] for i in res.relations)
            else:
                pred = fn(objs)
            correct[name] += pred == scene.scene_type
    out = {"rooms": len(scenes), "scene_accuracy": {k: round(v / len(scenes), 4) for k, v in correct.items()},
           "ms_per_room_median": round(float(np.median(ms)), 3)}
    for kind, c in counts.items():
        out[kind] = {"base": prf(c["base_tp"], c["base_pred"], c["true"]),
                     "map": prf(c["map_tp"], c["map_pred"], c["true"])}
    return out


def bench_detector(args, methods) -> dict:
    from holoscene.sim.indoor import generate_indoor

    frame_correct, room_correct = Counter(), Counter()
    n_frames = n_rooms = 0
    kept = Counter()
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.sequences):
            seed = args.first_seed + k
            d = Path(tmp) / f"seq{seed}"
            generate_indoor(d, sim_world_rooms(seed, 3), args.frames, seed, progress=False)
            frames = json.loads((d / "gt" / "frames.json").read_text())
            graph = json.loads((d / "gt_graph.json").read_text())
            room_of = {o["id"]: o["room"] for o in graph["objects"]}
            room_type = {r["id"]: r["scene_type"] for r in graph["rooms"]}
            per_room: dict[str, dict] = defaultdict(lambda: {"merged": {}, "fakes": [], "type": None})
            for f in frames:
                dets = json.loads((d / "detections" / f"{f['timestamp']}.json").read_text())
                recs = json.loads((d / "gt" / "detections_eval" / f"{f['timestamp']}.json").read_text())["detections"]
                objs = [CandidateObject(x["category"], float(x["score"])) for x in dets]
                n_frames += 1
                for name, fn in methods.items():
                    pred = fn(objs, []).scene_type if name.startswith("MAP") else fn(objs)
                    frame_correct[name] += pred == f["scene_type"]
                res = methods["MAP, default priors"](objs, [])
                keep = set(res.objects)
                for i, rec in enumerate(recs):
                    cls = "true" if rec["kind"] == "tp" else ("duplicate" if rec["kind"] == "duplicate" else "false")
                    kept[cls + "_n"] += 1
                    kept[cls + "_kept"] += i in keep
                for o, rec in zip(objs, recs):
                    if rec["kind"] in ("tp", "duplicate", "confusion"):  # in the room of its GT object
                        merged = per_room[room_of[rec["gt_id"]]]["merged"]
                        key = (rec["gt_id"], o.category)
                        merged[key] = max(merged.get(key, 0.0), o.score)
                    else:  # a false positive: in the camera's room
                        per_room[f["room"]]["fakes"].append(o)
            for room_id, room in per_room.items():
                room["type"] = room_type[room_id]
                objs = [CandidateObject(c, s) for (_, c), s in room["merged"].items()] + room["fakes"]
                n_rooms += 1
                for name, fn in methods.items():
                    pred = fn(objs, []).scene_type if name.startswith("MAP") else fn(objs)
                    room_correct[name] += pred == room["type"]
    return {"frames": n_frames, "rooms": n_rooms,
            "frame_scene_accuracy": {k: round(v / n_frames, 4) for k, v in frame_correct.items()},
            "room_scene_accuracy": {k: round(v / n_rooms, 4) for k, v in room_correct.items()},
            "true_detections_kept": round(kept["true_kept"] / max(kept["true_n"], 1), 4),
            "false_detections_dropped": round(1 - kept["false_kept"] / max(kept["false_n"], 1), 4),
            "detections": {"true": kept["true_n"], "false": kept["false_n"], "duplicate": kept["duplicate_n"]}}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--first-seed", type=int, default=20000, help="first evaluation world seed")
    ap.add_argument("--worlds", type=int, default=200)
    ap.add_argument("--sequences", type=int, default=4)
    ap.add_argument("--frames", type=int, default=24)
    ap.add_argument("--seed", type=int, default=0, help="seed of the synthetic candidates")
    args = ap.parse_args()
    full = default_priors()
    small = learn_priors(simulated_scenes(range(30000, 30030)))
    majority = max(full.scene_prior(), key=full.scene_prior().get)
    methods = {
        "MAP, default priors": lambda o, r: map_parse_graph(o, r, full),
        "MAP, priors from 30 worlds": lambda o, r: map_parse_graph(o, r, small),
        "anchor rule": anchor_rule,
        "majority class": lambda o: majority,
    }
    report = {"synthetic": bench_synthetic(args, methods)}
    if args.sequences:
        report["detector"] = bench_detector(args, methods)
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
