#!/usr/bin/env python3
"""Pedestrian detection on simulated streets: stereo hypotheses (SGM -> ground -> stixels -> HOG around the
hypotheses) against HOG over the full image, both at the same raw threshold, and vehicle hypotheses verified by
the shipped bag-of-visual-words model; AP at IoU 0.5 (VOC all-point)
and ms per frame, in one run (``holoscene eval detect`` on each sequence).

    python3 benchmarks/detect_street.py [--seeds 11 12 13] [--frames 20] [--threads 2] [--with-seeds]

``--with-seeds`` adds a row per sequence with the stixel-seeded pedestrian windows turned on
(``ObstacleConfig(seed_pedestrians=True)``), on the same frames, for comparison.
"""
from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import holoscene
from holoscene.detect.stixels import ObstacleConfig
from holoscene.pipelines.eval_detect import EvalDetectConfig, run_eval_detect
from holoscene.sim.street import StreetConfig, generate_street


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[11, 12, 13])
    ap.add_argument("--frames", type=int, default=20)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--with-seeds", action="store_true")
    args = ap.parse_args()
    holoscene.set_num_threads(args.threads)
    print(f"# street sequences with 40 pedestrians and parking fill 0.3, {args.frames} frames each, "
          f"{args.threads} threads")
    print("seed | ped GT | ped AP hyp | ped AP full | recall hyp | recall full | veh GT | veh AP | ms hyp | ms full | "
          "speed-up | ms SGM | ms ground")
    with tempfile.TemporaryDirectory() as tmp:
        for seed in args.seeds:
            out = Path(tmp) / f"s{seed}"
            generate_street(out, StreetConfig(frames=args.frames, seed=seed, n_pedestrians=40, n_parked_fill=0.3),
                            progress=False)
            report(str(seed), run_eval_detect(out))
            if args.with_seeds:
                on = EvalDetectConfig(obstacles=ObstacleConfig(seed_pedestrians=True))
                report(f"{seed} seeded", run_eval_detect(out, config=on))


def report(label: str, m: dict) -> None:
    h, f, ms = m["classes"]["pedestrian"], m["sliding_window"]["pedestrian"], m["ms_per_frame"]
    v = m["classes"]["vehicle"]
    print(f"{label} | {h['num_gt']} | {h['ap']:.3f} | {f['ap']:.3f} | {h['recall']:.3f} | {f['recall']:.3f} | "
          f"{v['num_gt']} | {v['ap']:.3f} | "
          f"{ms['hypotheses']:.1f} | {ms['sliding_window']:.1f} | {m['speedup']:.1f}x | {ms['sgm']:.1f} | "
          f"{ms['ground']:.1f}", flush=True)


if __name__ == "__main__":
    main()
