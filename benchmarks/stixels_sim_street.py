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
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "python"))

import cv2  # noqa: E402

from holoscene.detect.stixels import StixelConfig, obstacles, stixels  # noqa: E402
from holoscene.io.disparity import read_disparity  # noqa: E402
from holoscene.sim.street import StreetConfig, generate_street  # noqa: E402
from holoscene.stereo import SGM, estimate_ground  # noqa: E402

OBJECTS = ("car", "van", "truck", "pedestrian")
VEHICLES = ("car", "van", "truck")


def iou(a, b) -> float:
    ix = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    iy = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = ix * iy
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return inter / union if union > 0 else 0.0


def evaluate(disp, labels, focal, baseline, cy, cam_height, max_depth, min_col=0, sw=5):
    """Counts of one frame: covered bands, their hits, road-only bands, their false stixels, pedestrians /
    vehicles and their hits, and the two timings (ms)."""
    g = estimate_ground(disp, focal, baseline, cy)
    t0 = time.perf_counter()
    st = stixels(disp, g, focal, baseline, cy, StixelConfig(stixel_width=sw))
    t1 = time.perf_counter()
    obs = obstacles(st)
    hyp = {"pedestrian": obs.hypotheses("pedestrian"), "vehicle": obs.hypotheses("vehicle")}
    t2 = time.perf_counter()
    st_near = stixels(disp, g, focal, baseline, cy, StixelConfig(stixel_width=sw, max_depth=max_depth))
    h, w = disp.shape
    r = dict(cov=0, cov_hit=0, road=0, road_fp=0, ped=0, ped_hit=0, veh=0, veh_hit=0,
             ms_stixels=1e3 * (t1 - t0), ms_hyp=1e3 * (t2 - t1), base_err=[], depth_err=[])
    centres = st.u0 + 0.5 * (st.u1 - st.u0)
    for o in labels["objects"]:
        if o["class"] not in OBJECTS:
            continue
        z = o["location_cam"][2]
        if z > max_depth or o["truncated"] > 0:
            continue
        x0, y0, x1, y1 = o["box"]
        hh, ww_, ll = o["dimensions_hwl"]
        if o["occluded"] < 0.05:
            for k in np.flatnonzero((centres >= max(x0, min_col)) & (centres < x1)):
                r["cov"] += 1
                if not st.valid[k]:
                    continue
                tol_z = 0.1 * z + 0.5 + 0.5 * float(np.hypot(ww_, ll))
                be = int(st.base_row[k]) + 1 - y1
                r["base_err"].append(be)
                r["depth_err"].append(float(st.depth[k]) - z)
                if abs(be) <= max(3.0, 0.15 * (y1 - y0)) and abs(float(st.depth[k]) - z) <= tol_z:
                    r["cov_hit"] += 1
        if o["occluded"] < 0.2 and x0 >= min_col:
            kind = "pedestrian" if o["class"] == "pedestrian" else "vehicle"
            best = max((iou(o["box"], b) for b in hyp[kind]), default=0.0)
            key = "ped" if kind == "pedestrian" else "veh"
            r[key] += 1
            r[key + "_hit"] += best >= 0.5
    # road-only bands: no GT obstacle pixel nearer than max_depth
    return r, st, st_near, g


def road_only_bands(gt, focal, baseline, cy, cam_height, max_depth, sw=5):
    h, w = gt.shape
    v = np.arange(h, dtype=np.float64)[:, None]
    road = baseline / cam_height * (v - cy)
    with np.errstate(invalid="ignore"):
        obst = (gt > road + 0.5) & (gt >= focal * baseline / max_depth)
    nb = -(-w // sw)
    pad = np.zeros((h, nb * sw), bool)
    pad[:, :w] = obst
    return ~pad.reshape(h, nb, sw).any(axis=(0, 2))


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
            r, st, st_near, _ = evaluate(disp, labels, focal, baseline, cy, cfg.camera.mount_height,
                                         args.max_depth, min_col)
            sel = road_bands & (st.u0 >= min_col)
            r["road"] = int(sel.sum())
            r["road_fp"] = int((sel & st_near.valid).sum())
            totals[name].append(r)
    print(f"street simulator, {args.frames} frames 640x360 (seed {args.seed}, {args.pedestrians} pedestrians), objects within {args.max_depth:g} m, "
          f"stixel width 5 px, 1 thread of numpy")
    print("| disparity | covered GT columns with a matching stixel | road-only columns with a stixel | "
          "pedestrians with a hypothesis IoU >= 0.5 | vehicles with a hypothesis IoU >= 0.5 | "
          "median base error (px) | median depth error (m) | stixels ms/frame | obstacles + hypotheses ms/frame |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for name, rs in totals.items():
        s = {key: sum(r[key] for r in rs) for key in ("cov", "cov_hit", "road", "road_fp", "ped", "ped_hit", "veh",
                                                       "veh_hit")}
        be = np.concatenate([r["base_err"] for r in rs]) if rs else np.zeros(0)
        de = np.concatenate([r["depth_err"] for r in rs]) if rs else np.zeros(0)
        ms1 = np.median([r["ms_stixels"] for r in rs])
        ms2 = np.median([r["ms_hyp"] for r in rs])

        def frac(a, b):
            return f"{s[a] / max(s[b], 1):.3f} ({s[a]}/{s[b]})"

        print(f"| {name} | {frac('cov_hit', 'cov')} | {frac('road_fp', 'road')} | {frac('ped_hit', 'ped')} | "
              f"{frac('veh_hit', 'veh')} | {np.median(np.abs(be)) if be.size else float('nan'):.1f} | "
              f"{np.median(np.abs(de)) if de.size else float('nan'):.2f} | {ms1:.1f} | {ms2:.1f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
