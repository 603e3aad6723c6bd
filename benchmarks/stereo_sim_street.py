"""holoscene SGM and v-disparity ground estimation vs OpenCV StereoSGBM on the built-in street simulator,
whose ground truth is exact (disparity f*b/z from the same ray cast; camera height and pitch known).

    python3 benchmarks/stereo_sim_street.py [--frames 20] [--seed 0] [--threads N]

Renders the sequence first (holoscene sim street), then per frame: bad-2.0 on valid pixels, density and dense
bad-2.0 for holoscene (8 paths) and OpenCV SGBM_3WAY / HH at the same thread count, and the camera height and
pitch recovered from holoscene's disparity by the ground fit, against the rig's true values.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import cv2  # noqa: E402
from stereo_middlebury import evaluate, opencv_matcher  # noqa: E402

import holoscene  # noqa: E402
from holoscene.io.disparity import read_disparity  # noqa: E402
from holoscene.sim.street import StreetConfig, generate_street  # noqa: E402
from holoscene.stereo import SGM, estimate_ground  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=holoscene.hardware_threads())
    ap.add_argument("--max-disp", type=int, default=128)
    args = ap.parse_args()
    holoscene.set_num_threads(args.threads)
    cv2.setNumThreads(args.threads)
    out = Path(tempfile.mkdtemp(prefix="holoscene-street-"))
    cfg = StreetConfig(frames=args.frames, seed=args.seed)
    generate_street(out, cfg, progress=False)
    calib = {k.rstrip(":"): v for k, *v in (line.split() for line in (out / "calib.txt").read_text().splitlines())}
    focal, baseline = float(calib["focal"][0]), float(calib["baseline"][0])
    cy = float(calib["P2"][6])
    methods = {
        "holoscene SGM 8 paths": SGM(max_disparity=args.max_disp, paths=8).compute,
        "holoscene SGM 8 paths + fill": SGM(max_disparity=args.max_disp, paths=8, fill=True).compute,
        "holoscene SGM 8 paths, lr_support 0": SGM(max_disparity=args.max_disp, paths=8, lr_support=0).compute,
        "OpenCV SGBM_3WAY (bs 3)": opencv_matcher(cv2.StereoSGBM_MODE_SGBM_3WAY, 3, 0, args.max_disp),
        "OpenCV HH (bs 3)": opencv_matcher(cv2.StereoSGBM_MODE_HH, 3, 0, args.max_disp),
    }
    rows = {name: [] for name in methods}
    heights, pitches = [], []
    for k in range(args.frames):
        left = cv2.imread(str(out / "image_2" / f"{k:06d}.png"), cv2.IMREAD_GRAYSCALE)
        right = cv2.imread(str(out / "image_3" / f"{k:06d}.png"), cv2.IMREAD_GRAYSCALE)
        gt = read_disparity(out / "disp_gt" / f"{k:06d}.png")
        gt[:, : args.max_disp] = np.nan  # no method can match left of max_disp
        for name, run in methods.items():
            c0, t0 = time.process_time(), time.perf_counter()
            d = run(left, right)
            ms, cpu_ms = 1e3 * (time.perf_counter() - t0), 1e3 * (time.process_time() - c0)
            rows[name].append((*evaluate(d, gt), ms, cpu_ms))
            if name == "holoscene SGM 8 paths":
                g = estimate_ground(d, focal=focal, baseline=baseline, cy=cy)
                heights.append(g.height)
                pitches.append(np.degrees(g.pitch))
    print(f"street simulator, {args.frames} frames 640x360 (seed {args.seed}), disparities [0, {args.max_disp}), "
          f"{args.threads} thread(s); GT exact; columns left of max_disp excluded")
    print("| method | density | bad-2.0 (valid) | dense bad-2.0 | ms / frame (median) | CPU ms / frame (median) |")
    print("|---|---:|---:|---:|---:|---:|")
    for name, r in rows.items():
        a = np.array(r)
        print(f"| {name} | {a[:, 0].mean():.3f} | {a[:, 1].mean():.4f} | {a[:, 2].mean():.4f} "
              f"| {np.median(a[:, 3]):.1f} | {np.median(a[:, 4]):.1f} |")
    h, p = np.array(heights), np.array(pitches)
    print(f"ground fit on holoscene's disparity: camera height {np.median(h):.3f} m (true {cfg.camera.mount_height:.3f} m; "
          f"per-frame range {h.min():.3f}..{h.max():.3f}), pitch {np.median(p):.2f} deg "
          f"(true {cfg.camera.pitch_deg:.2f} deg; range {p.min():.2f}..{p.max():.2f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
