"""Cost of the context model's split hypotheses (holoscene.context.splits), real detectors.

Fits the context model on TRAIN as ``holoscene eval context --detector real --split-boxes`` does (calibration,
box refinement, then the split hypotheses, on TRAIN's real detections), then per TEST frame times
``ContextModel.infer`` with and without the hypotheses (median of 3 calls per frame, wall and CPU), the split
step alone (``with_splits``, median of 20 calls), and a worst case: 50 detections of the split classes
(the frame's split-class boxes repeated and jittered), each giving its hypotheses.

    PYTHONPATH=python python3 benchmarks/context_splits.py --train T --test A --real-cache CACHE
"""
from __future__ import annotations

import argparse
import copy
import dataclasses
import json

import numpy as np

from holoscene.context import ContextModel, scenes_from_street
from holoscene.context.splits import with_splits
from holoscene.detect.detection import Detection
from holoscene.pipelines.context_fit import fit_to_detector
from holoscene.pipelines.eval_context import EvalContextConfig, simulated_frames

from context_nbp import _timed  # median wall / CPU ms of repeated calls (benchmarks/ is on the path)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--train", required=True)
    ap.add_argument("--test", required=True)
    ap.add_argument("--real-cache", required=True)
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    cfg = EvalContextConfig()
    cfg.real.cache = args.real_cache
    cfg.context.split_boxes = True
    scenes = scenes_from_street(args.train)
    tr = simulated_frames(args.train, cfg.detector, real=cfg.real)
    te = simulated_frames(args.test, cfg.detector, real=cfg.real)
    model = fit_to_detector(ContextModel.fit(scenes, cfg.context), scenes, [f[0] for f in tr], [f[1] for f in tr],
                            tr[0][2], seed=cfg.context.seed, splits=True)
    off = copy.copy(model)
    off.config = dataclasses.replace(model.config, split_boxes=False)
    split_classes = sorted(model.split_model.classes)
    rng = np.random.default_rng(0)
    t = {k: ([], []) for k in ("with", "without", "step", "step50")}
    added, added50 = [], []
    for k, (dets, _, size, _) in enumerate(te):
        for key, m in (("with", model), ("without", off)):
            w, c = _timed(lambda: m.infer(dets, size, seed=k), 3)
            t[key][0].append(w)
            t[key][1].append(c)
        out = off.infer(dets, size, seed=k).detections
        boxes = [d.box for d in dets]
        w, c = _timed(lambda: with_splits(model.split_model, out, boxes, size), 20)
        t["step"][0].append(w)
        t["step"][1].append(c)
        added.append(len(with_splits(model.split_model, out, boxes, size)) - len(out))
        src = [d for d in out if d.category in split_classes]
        if src:
            many = []
            for d in (src * 50)[:50]:
                b = np.clip(np.array(d.box) + rng.normal(0, 2, 4), 0, [size[0], size[1]] * 2)
                b = (min(b[0], b[2]), min(b[1], b[3]), max(b[0], b[2], min(b[0], b[2]) + 1), max(b[1], b[3], min(b[1], b[3]) + 1))
                many.append(Detection(d.category, d.score, b))
            mb = [d.box for d in many]
            w, c = _timed(lambda: with_splits(model.split_model, many, mb, size), 20)
            t["step50"][0].append(w)
            t["step50"][1].append(c)
            added50.append(len(with_splits(model.split_model, many, mb, size)) - len(many))
    med = {k: (round(float(np.median(v[0])), 3), round(float(np.median(v[1])), 3)) for k, v in t.items() if v[0]}
    res = {"split_classes": split_classes, "frames": len(te),
           "detections_per_frame": round(float(np.mean([len(f[0]) for f in te])), 2),
           "hypotheses_per_frame": round(float(np.mean(added)), 2),
           "hypotheses_per_50": round(float(np.mean(added50)), 2) if added50 else 0.0,
           "ms_median_wall_cpu": med}
    print(json.dumps(res, indent=1))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(res, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
