"""Tracking benchmark (issue 17): holoscene's tracker against norfair, same detections, same run.

1. Quality on street seeds not used in development: ``holoscene sim street`` sequences rendered here (seeds
   ``--seeds``), then ``holoscene.pipelines.eval_track.run_eval_track`` (MOTA, IDF1, HOTA, ID switches, velocity
   error of tracks older than 1 s; norfair fed the same detections).
2. Speed: 50 objects moving on the ground plane with noisy detections (5 % missed), the time of
   ``MultiObjectTracker.update`` per frame against norfair's ``Tracker.update`` (median of ``--repeats`` runs of
   ``--frames`` frames, one thread).

    PYTHONPATH=python python3 benchmarks/track_street.py --seeds 7,23,1234 --frames 60
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def speed(n_objects: int, frames: int, repeats: int, seed: int = 0) -> dict:
    import norfair

    from holoscene.detect.detection import Detection
    from holoscene.track import LiftedDetections, MultiObjectTracker

    rng = np.random.default_rng(seed)
    p0 = rng.uniform([0, -20], [100, 20], (n_objects, 2))
    v = rng.normal(0, 2, (n_objects, 2))
    frames_in = []
    for k in range(frames):
        p = p0 + 0.1 * k * v
        keep = rng.uniform(size=n_objects) > 0.05
        z = p[keep] + rng.normal(0, 0.2, (int(keep.sum()), 2))
        dets = [Detection("car", 0.9, (10.0 * i, 10.0, 10.0 * i + 8, 18.0)) for i in np.flatnonzero(keep)]
        frames_in.append((LiftedDetections.from_positions(dets, z, np.eye(2) * 0.04), z))
    ours, peer = [], []
    for _ in range(repeats):
        tr = MultiObjectTracker()
        t0 = time.perf_counter()
        for k, (lifted, _) in enumerate(frames_in):
            tr.update(lifted, 0.1 * k)
        ours.append((time.perf_counter() - t0) / frames * 1000)
        nf = norfair.Tracker(distance_function="euclidean", distance_threshold=1.0, hit_counter_max=6,
                             initialization_delay=2)
        t0 = time.perf_counter()
        for _, z in frames_in:
            nf.update([norfair.Detection(zi[None, :]) for zi in z])
        peer.append((time.perf_counter() - t0) / frames * 1000)
    return {"objects": n_objects, "ms_per_frame": round(float(np.median(ours)), 4),
            "norfair_ms_per_frame": round(float(np.median(peer)), 4),
            "speedup": round(float(np.median(peer) / np.median(ours)), 2)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="7,23,1234", help="street seeds (not used in development)")
    ap.add_argument("--frames", type=int, default=60)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--depth", default="sgm", choices=["sgm", "disp_gt", "ground"])
    ap.add_argument("--ego", default="odometry", choices=["odometry", "icp", "gt"])
    ap.add_argument("--json", default=None, help="write all results here")
    args = ap.parse_args()

    import holoscene
    from holoscene.pipelines.eval_track import EvalTrackConfig, run_eval_track
    from holoscene.sim.street import generate_street
    from holoscene.sim.street.config import StreetConfig

    holoscene.set_num_threads(1)
    out = {"speed": speed(50, 100, args.repeats), "seeds": {}}
    s = out["speed"]
    print(f"speed, 50 objects: holoscene {s['ms_per_frame']:.3f} ms/frame, norfair {s['norfair_ms_per_frame']:.3f} "
          f"ms/frame ({s['speedup']:.1f}x)")
    with tempfile.TemporaryDirectory() as tmp:
        for seed in (int(v) for v in args.seeds.split(",")):
            seq = Path(tmp) / f"street_{seed}"
            generate_street(seq, StreetConfig(frames=args.frames, seed=seed, shadows=False), progress=False)
            cfg = EvalTrackConfig.from_dict({"track": {"depth": args.depth, "ego": args.ego}})
            m = run_eval_track(seq, None, cfg)
            m.pop("config")
            out["seeds"][seed] = m
            for name in ("holoscene", "norfair", "norfair_detected"):
                r = m[name]
                print(f"seed {seed} {name:<17} MOTA {r['mota']:.3f} IDF1 {r['idf1']:.3f} HOTA {r['hota']:.3f} "
                      f"MOTP {r['motp']:.3f} IDsw {r['id_switches']}")
            v = m["velocity_error"]
            print(f"seed {seed} velocity error (age > 1 s): mean {v['mean']} median {v['median']} m/s, n={v['count']}")
            sys.stdout.flush()
    keys = ("mota", "idf1", "hota", "motp")
    for name in ("holoscene", "norfair", "norfair_detected"):
        mean = {k: round(float(np.mean([out["seeds"][s][name][k] for s in out["seeds"]])), 4) for k in keys}
        out[f"mean_{name}"] = mean
        print(f"mean {name:<17} " + " ".join(f"{k.upper()} {v:.3f}" for k, v in mean.items()))
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
