#!/usr/bin/env python3
"""Pedestrian detection on simulated streets: stereo hypotheses (SGM -> ground -> stixels -> HOG around the
hypotheses, re-scored by their stereo geometry) against HOG over the full image, both at the same raw
hit threshold (the stereo mode also keeps boxes down to its ``low_threshold`` that its geometry supports), and vehicle hypotheses verified by the shipped bag-of-visual-words model; AP at IoU 0.5 (VOC
all-point) and ms per frame (wall and process CPU), in one run (``holoscene eval detect`` on each sequence).

    python3 benchmarks/detect_street.py [--seeds 11 12 13] [--frames 20] [--threads 2] [--ablations]

``--ablations`` adds rows per sequence with one part of the stereo pedestrian mode turned off (geometry
re-scoring, stixel-seeded windows, the finer scale step, the 8 stixel candidates, the ground-plane person boxes,
the geometry-gated lower threshold; merge_scale 1), on the same frames.
"""
from __future__ import annotations

import argparse
import dataclasses
import tempfile
from pathlib import Path

import holoscene
from holoscene.detect.pedestrians import PedestrianGeometryConfig, StereoPedestrianConfig
from holoscene.detect.stixels import ObstacleConfig, StixelConfig
from holoscene.pipelines.eval_detect import EvalDetectConfig, run_eval_detect
from holoscene.sim.street import StreetConfig, generate_street


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[11, 12, 13])
    ap.add_argument("--frames", type=int, default=20)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--ablations", action="store_true")
    args = ap.parse_args()
    holoscene.set_num_threads(args.threads)
    print(f"# street sequences with 40 pedestrians and parking fill 0.3, {args.frames} frames each, "
          f"{args.threads} threads")
    print("seed | ped GT | ped AP hyp | ped AP full | recall hyp | recall full | veh GT | veh AP | ms hyp | ms full | "
          "speed-up | CPU ms hyp | CPU ms full | CPU speed-up | ms SGM | ms ground")
    with tempfile.TemporaryDirectory() as tmp:
        for seed in args.seeds:
            out = Path(tmp) / f"s{seed}"
            generate_street(out, StreetConfig(frames=args.frames, seed=seed, n_pedestrians=40, n_parked_fill=0.3),
                            progress=False)
            report(str(seed), run_eval_detect(out))
            if args.ablations:
                for name, cfg in ablations().items():
                    report(f"{seed} {name}", run_eval_detect(out, config=cfg))


def ablations() -> dict[str, EvalDetectConfig]:
    """The default config with one part of the stereo pedestrian mode off."""
    ped = StereoPedestrianConfig()
    return {"no geometry": EvalDetectConfig(pedestrians=dataclasses.replace(
                ped, geometry=PedestrianGeometryConfig(enabled=False))),
            "no seeds": EvalDetectConfig(obstacles=ObstacleConfig(seed_pedestrians=False)),
            "4 stixel candidates": EvalDetectConfig(stixels=StixelConfig(max_candidates=4)),
            "scale step 1.05": EvalDetectConfig(pedestrians=dataclasses.replace(ped, scale_step=1.05)),
            "merge_scale 1": EvalDetectConfig(pedestrians=dataclasses.replace(ped, merge_scale=1.0)),
            "no ground boxes": EvalDetectConfig(pedestrians=dataclasses.replace(ped, ground_boxes=False)),
            "no low threshold": EvalDetectConfig(pedestrians=dataclasses.replace(ped, low_threshold=None))}


def report(label: str, m: dict) -> None:
    h, f = m["classes"]["pedestrian"], m["sliding_window"]["pedestrian"]
    ms, cpu = m["ms_per_frame"], m["cpu_ms_per_frame"]
    v = m["classes"]["vehicle"]
    print(f"{label} | {h['num_gt']} | {h['ap']:.3f} | {f['ap']:.3f} | {h['recall']:.3f} | {f['recall']:.3f} | "
          f"{v['num_gt']} | {v['ap']:.3f} | "
          f"{ms['hypotheses']:.1f} | {ms['sliding_window']:.1f} | {m['speedup']:.1f}x | {cpu['hypotheses']:.1f} | "
          f"{cpu['sliding_window']:.1f} | {m['cpu_speedup']:.1f}x | {ms['sgm']:.1f} | "
          f"{ms['ground']:.1f}", flush=True)


if __name__ == "__main__":
    main()
