"""Tracking benchmark (issue 17): holoscene's tracker against norfair, same detections, same run.

1. Quality on street seeds not used in development: ``holoscene sim street`` sequences rendered here (seeds
   ``--seeds``), then ``holoscene.pipelines.eval_track.run_eval_track`` (MOTA, IDF1, HOTA, ID switches, velocity
   error of tracks older than 1 s; norfair fed the same detections).
2. Speed: 50 cars moving on the ground plane in front of the street camera, their boxes projected with noise
   (5 % missed) and lifted; the time of ``MultiObjectTracker.update`` per frame (image-overlap term included)
   against norfair's ``Tracker.update`` on the same boxes (median of ``--repeats`` runs of 100 frames).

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


def _box(cam, T_cw, foot, height=1.5, width=1.8):
    pts = []
    for dy in (-width / 2, width / 2):
        for z in (0.0, height):
            p = T_cw[:3, :3] @ np.array([foot[0], foot[1] + dy, z]) + T_cw[:3, 3]
            pts.append((cam.K @ (p / p[2]))[:2])
    pts = np.array(pts) + 0.5
    return (pts[:, 0].min(), pts[:, 1].min(), pts[:, 0].max(), pts[:, 1].max())


def speed(n_objects: int, frames: int, repeats: int, seed: int = 0, config=None) -> dict:
    """Tracker time per frame for ``n_objects`` cars in front of the street camera (their boxes projected,
    lifted by the ground plane; 5 % missed, 0.3 px box noise), the image-overlap term included; norfair on
    the same boxes with its IoU distance."""
    import norfair

    from holoscene.detect.detection import Detection
    from holoscene.sim.street.config import StereoRig
    from holoscene.track import CameraGeometry, MultiObjectTracker, lift_detections
    from holoscene.track.project import BoxPredictor

    rig = StereoRig()
    cam = CameraGeometry(rig.K(), rig.baseline, rig.T_base_left(), (rig.width, rig.height))
    T = np.eye(4)
    T_cw = np.linalg.inv(T @ cam.T_base_cam)
    rng = np.random.default_rng(seed)
    p0 = np.c_[rng.uniform(10, 70, n_objects), rng.uniform(-12, 12, n_objects)]
    v = rng.normal(0, 1.0, (n_objects, 2))
    frames_in = []
    for k in range(frames):
        p = p0 + 0.1 * k * v
        keep = rng.uniform(size=n_objects) > 0.05
        dets = [Detection("car", 0.9, tuple(np.array(_box(cam, T_cw, p[i])) + rng.normal(0, 0.3, 4)))
                for i in np.flatnonzero(keep)]
        frames_in.append((lift_detections(dets, cam, T), dets))
    ours, peer, cpu = [], [], []
    for _ in range(repeats):
        tr = MultiObjectTracker(config)
        pred = BoxPredictor(cam, T)
        t0, c0 = time.perf_counter(), time.process_time()
        for k, (lifted, _) in enumerate(frames_in):
            tr.update(lifted, 0.1 * k, pred)
        ours.append((time.perf_counter() - t0) / frames * 1000)
        cpu.append((time.process_time() - c0) / frames * 1000)
        nf = norfair.Tracker(distance_function="iou", distance_threshold=0.7, hit_counter_max=6,
                             initialization_delay=2)
        t0 = time.perf_counter()
        for _, dets in frames_in:
            nf.update([norfair.Detection(np.array([[d.box[0], d.box[1]], [d.box[2], d.box[3]]])) for d in dets])
        peer.append((time.perf_counter() - t0) / frames * 1000)
    return {"objects": n_objects, "tracks_last_frame": len(tr.update(frames_in[-1][0], 0.1 * frames, pred).tracks),
            "ms_per_frame": round(float(np.median(ours)), 4), "cpu_ms_per_frame": round(float(np.median(cpu)), 4),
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
    from holoscene.track import TrackerConfig

    out = {"speed": speed(50, 100, args.repeats), "speed_cv_only": speed(50, 100, args.repeats,
                                                                         config=TrackerConfig(static_model=False)),
           "seeds": {}}
    s, cv = out["speed"], out["speed_cv_only"]
    print(f"speed, 50 objects: holoscene {s['ms_per_frame']:.3f} ms/frame (CPU {s['cpu_ms_per_frame']:.3f} ms), "
          f"norfair {s['norfair_ms_per_frame']:.3f} ms/frame ({s['speedup']:.1f}x); constant-velocity filter "
          f"only (static_model off) {cv['ms_per_frame']:.3f} ms/frame (CPU {cv['cpu_ms_per_frame']:.3f} ms)")
    with tempfile.TemporaryDirectory() as tmp:
        for seed in (int(v) for v in args.seeds.split(",") if v.strip()):   # --seeds "": speed only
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
            print(f"seed {seed} velocity error (age > 1 s): mean {v['mean']} median {v['median']} m/s, n={v['count']}; "
                  f"within 30 m {v['within_30m']}; beyond {v['beyond_30m']}; moving {v['moving']}; static {v['static']}")
            print(f"seed {seed} DATMO {m['datmo']}; track support AP {m['track_support']}")
            sys.stdout.flush()
    keys = ("mota", "idf1", "hota", "motp")
    for name in ("holoscene", "norfair", "norfair_detected") if out["seeds"] else ():
        mean = {k: round(float(np.mean([out["seeds"][s][name][k] for s in out["seeds"]])), 4) for k in keys}
        out[f"mean_{name}"] = mean
        print(f"mean {name:<17} " + " ".join(f"{k.upper()} {v:.3f}" for k, v in mean.items()))
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
