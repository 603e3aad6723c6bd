"""Cost of the context model's two added-box steps: split hypotheses and proposals (issue 10's 5 ms budget).

Fits the context model on TRAIN as ``holoscene eval context`` does with its defaults (box refinement,
calibration, then the split hypotheses and the proposals, each on TRAIN's own detections of ``--detector``),
then times ``ContextModel.infer`` per TEST frame with neither step, each alone and both (median of 3 calls per
frame, wall and CPU). ``--pad N`` brings every frame to N detections by appending the next frames' detections
(the issue's case is about 50 per frame; the simulated streets have 13-20).

    PYTHONPATH=python python3 benchmarks/context_added.py --train T --test A [--detector real --real-cache C]
"""
from __future__ import annotations

import argparse
import copy
import dataclasses
import json
import os
import time

import numpy as np

from holoscene.context import ContextModel, scenes_from_street
from holoscene.pipelines.context_fit import fit_to_detector
from holoscene.pipelines.eval_context import EvalContextConfig, simulated_frames

from context_nbp import _timed  # median wall / CPU ms of repeated calls (benchmarks/ is on the path)

VARIANTS = {"neither": (False, False), "splits": (True, False), "proposals": (False, True), "both": (True, True)}


def _padded(frames, n):
    """Each frame's detections, then the next frames' until there are ``n`` (fewer if the sequence has fewer)."""
    out = []
    for k in range(len(frames)):
        dets = list(frames[k])
        j = k + 1
        while len(dets) < n and j < k + len(frames):
            dets += frames[j % len(frames)][:n - len(dets)]
            j += 1
        out.append(dets)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--train", required=True)
    ap.add_argument("--test", required=True)
    ap.add_argument("--detector", choices=("simulated", "real"), default="simulated")
    ap.add_argument("--real-cache", default=None)
    ap.add_argument("--pad", type=int, default=50, help="detections per frame (0: as detected)")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    if args.detector == "real" and not args.real_cache:
        ap.error("--detector real needs --real-cache")
    cfg = EvalContextConfig()
    real = None
    if args.detector == "real":
        cfg.real.cache = os.fspath(args.real_cache)
        real = cfg.real
    scenes = scenes_from_street(args.train)
    tr = simulated_frames(args.train, cfg.detector, real=real)
    te = simulated_frames(args.test, cfg.detector, real=real)
    t0 = time.perf_counter()
    model = fit_to_detector(ContextModel.fit(scenes, cfg.context), scenes, [f[0] for f in tr], [f[1] for f in tr],
                            tr[0][2], seed=cfg.context.seed, splits=True, proposals=True)
    fit_s = time.perf_counter() - t0
    frames = _padded([f[0] for f in te], args.pad) if args.pad > 0 else [list(f[0]) for f in te]
    size = te[0][2]
    models = {}
    for name, (split, prop) in VARIANTS.items():
        m = copy.copy(model)
        m.config = dataclasses.replace(model.config, split_boxes=split, propose=prop)
        models[name] = m
    t = {k: ([], []) for k in VARIANTS}
    added = {k: [] for k in VARIANTS}
    for k, dets in enumerate(frames):
        for name, m in models.items():  # interleaved, so that load changes hit every variant alike
            w, c = _timed(lambda: m.infer(dets, size, seed=k), 3)
            t[name][0].append(w)
            t[name][1].append(c)
            added[name].append(len(m.infer(dets, size, seed=k).detections) - len(dets))
    res = {"detector": args.detector, "frames": len(frames), "fit_seconds": round(fit_s, 1),
           "detections_per_frame": round(float(np.mean([len(d) for d in frames])), 2),
           "split_classes": sorted(model.split_model.classes) if model.split_model else [],
           "proposal_classes": list(model.proposal_model.classes) if model.proposal_model else [],
           "added_per_frame": {k: round(float(np.mean(v)), 2) for k, v in added.items()},
           "ms_median_wall_cpu": {k: (round(float(np.median(v[0])), 3), round(float(np.median(v[1])), 3))
                                  for k, v in t.items()},
           "ms_p90_cpu": {k: round(float(np.percentile(v[1], 90)), 3) for k, v in t.items()},
           "load_average": os.getloadavg()}
    print(json.dumps(res, indent=1))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(res, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
