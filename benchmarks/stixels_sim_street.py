"""Stixels and obstacle hypotheses on the street simulator, against its ground truth boxes.

For GT disparity (disp_gt) and holoscene SGM disparity, per frame: the ground line (estimate_ground on that
disparity), stixels, obstacle blobs and pedestrian / vehicle hypotheses. Reported:

* column rate: of the stixel bands covered by a GT car/van/truck/pedestrian box (band centre inside the box,
  object closer than --max-depth m, occluded < 5 %, not truncated; with SGM only columns >= max_disp, where
  SGM can match), the fraction holding a stixel whose base row is within max(3 px, 15 % of the box height) of
  the box bottom and whose depth is within 10 % + 0.5 m + half the object's footprint diagonal of the GT depth;
* road-only bands (no GT obstacle pixel closer than --max-depth m: GT disparity above the true road line by
  > 0.5 px) holding a stixel (with max_depth = --max-depth);
* hypotheses: GT pedestrians (and vehicles) closer than --max-depth m, occluded < 20 %, not truncated, whose
  best hypothesis of their kind has IoU >= 0.5;
* ms per frame of stixels() and of obstacles() + both hypotheses() (median).

Usage: PYTHONPATH=python python3 benchmarks/stixels_sim_street.py --frames 6 --seed 3
"""
from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np

import cv2  # noqa: E402

from holoscene.detect.stixels import StixelConfig, obstacles, stixels  # noqa: E402
from holoscene.detect.stixels_eval import StixelMatch, match_stixels, road_only_bands  # noqa: E402
from holoscene.io.disparity import read_disparity  # noqa: E402
from holoscene.sim.street import StreetConfig, generate_street  # noqa: E402
from holoscene.stereo import SGM, estimate_ground  # noqa: E402



def evaluate(disp, labels, focal, baseline, cy, max_depth, min_col=0, sw=5):
    """One frame: the GT match (holoscene.detect.stixels_eval), the stixels, the near stixels (max_depth) and
    the two timings (ms)."""
    g = estimate_ground(disp, focal, baseline, cy)
    t0 = time.perf_counter()
    st = stixels(disp, g, focal, baseline, cy, StixelConfig(stixel_width=sw))
    t1 = time.perf_counter()
    obs = obstacles(st)
    hyp = {"pedestrian": obs.hypotheses("pedestrian"), "vehicle": obs.hypotheses("vehicle")}
    t2 = time.perf_counter()
    st_near = stixels(disp, g, focal, baseline, cy, StixelConfig(stixel_width=sw, max_depth=max_depth))
    return match_stixels(st, labels, hyp, max_depth, min_col), st, st_near, (1e3 * (t1 - t0), 1e3 * (t2 - t1))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=6)
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--max-depth", type=float, default=30.0)
    ap.add_argument("--max-disp", type=int, default=64)
    ap.add_argument("--pedestrians", type=int, default=30, help="StreetConfig.n_pedestrians")
    ap.add_argument("--out", type=str, default=None, help="keep the generated sequence here")
    args = ap.parse_args()
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="holoscene-stixels-"))
    cfg = StreetConfig(frames=args.frames, seed=args.seed, n_pedestrians=args.pedestrians)
    if not (out / "labels").is_dir():
        generate_street(out, cfg, progress=False)
    calib = {k.rstrip(":"): v for k, *v in (line.split() for line in (out / "calib.txt").read_text().splitlines())}
    focal, baseline = float(calib["focal"][0]), float(calib["baseline"][0])
    cy = float(calib["P2"][6])
    sgm = SGM(max_disparity=args.max_disp)
    totals = {"GT disparity": [], f"SGM (max_disparity {args.max_disp})": []}
    for k in range(args.frames):
        labels = json.loads((out / "labels" / f"{k:06d}.json").read_text())
        gt = read_disparity(out / "disp_gt" / f"{k:06d}.png")
        left = cv2.imread(str(out / "image_2" / f"{k:06d}.png"), cv2.IMREAD_GRAYSCALE)
        right = cv2.imread(str(out / "image_3" / f"{k:06d}.png"), cv2.IMREAD_GRAYSCALE)
        road_bands = road_only_bands(gt, focal, baseline, cy, cfg.camera.mount_height, args.max_depth)
        for (name, disp), min_col in zip(((n, d) for n, d in zip(totals, (gt, sgm.compute(left, right)))),
                                         (0, args.max_disp)):
            m, st, st_near, ms = evaluate(disp, labels, focal, baseline, cy, args.max_depth, min_col)
            sel = road_bands & (st.u0 >= min_col)
            totals[name].append((m, int(sel.sum()), int((sel & st_near.valid).sum()), ms))
    print(f"street simulator, {args.frames} frames 640x360 (seed {args.seed}, {args.pedestrians} pedestrians), objects within {args.max_depth:g} m, "
          f"stixel width 5 px, 1 thread of numpy")
    print("| disparity | covered GT columns with a matching stixel | road-only columns with a stixel | "
          "pedestrians with a hypothesis IoU >= 0.5 | vehicles with a hypothesis IoU >= 0.5 | "
          "median base error (px) | median depth error (m) | stixels ms/frame | obstacles + hypotheses ms/frame |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for name, rs in totals.items():
        m = sum((r[0] for r in rs), StixelMatch())
        road, road_fp = sum(r[1] for r in rs), sum(r[2] for r in rs)
        be, de = np.abs(np.array(m.base_errors, float)), np.abs(np.array(m.depth_errors, float))
        ms1, ms2 = np.median([r[3][0] for r in rs]), np.median([r[3][1] for r in rs])

        def frac(a, b):
            return f"{a / max(b, 1):.3f} ({a}/{b})"

        (pg, pf), (vg, vf) = m.objects["pedestrian"], m.objects["vehicle"]
        print(f"| {name} | {frac(m.correct, m.covered)} | {frac(road_fp, road)} | {frac(pf, pg)} | {frac(vf, vg)} | "
              f"{np.median(be) if be.size else float('nan'):.1f} | {np.median(de) if de.size else float('nan'):.2f} | "
              f"{ms1:.1f} | {ms2:.1f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
