#!/usr/bin/env python3
"""holoscene SGM vs OpenCV StereoSGBM on the Middlebury 2014 motorcycle pair (scikit-image), same threads.

For every method: wall time (median of --runs, runs interleaved between methods so that load from other
processes hits all of them alike), density, bad-2.0 on the method's valid pixels and dense bad-2.0 (invalid
pixels count as bad), all evaluated where the ground truth is valid (finite; skimage marks invalid GT as inf).

    python3 benchmarks/stereo_middlebury.py [--threads N] [--runs 7] [--write benchmarks/RESULTS-stereo.md]
"""
from __future__ import annotations

import argparse
import datetime
import math
import os
import platform
import sys
import time

import numpy as np

import cv2  # noqa: E402
import skimage.data  # noqa: E402

import holoscene  # noqa: E402
from holoscene.stereo import SGM  # noqa: E402


def evaluate(d: np.ndarray, gt: np.ndarray) -> tuple[float, float, float]:
    valid_gt = np.isfinite(gt)
    ok = valid_gt & np.isfinite(d)
    err = np.abs(d - gt)
    density = ok.sum() / valid_gt.sum()
    bad = float(np.mean(err[ok] > 2.0)) if ok.any() else float("nan")
    dense_bad = 1.0 - float(((err <= 2.0) & ok).sum()) / valid_gt.sum()
    return density, bad, dense_bad


def opencv_matcher(mode: int, block: int, dmin: int, ndisp: int):
    cn = 1
    m = cv2.StereoSGBM_create(
        minDisparity=dmin,
        numDisparities=ndisp,
        blockSize=block,
        P1=8 * cn * block * block,
        P2=32 * cn * block * block,
        disp12MaxDiff=1,
        preFilterCap=63,
        uniquenessRatio=10,
        speckleWindowSize=100,
        speckleRange=2,
        mode=mode,
    )

    def run(left: np.ndarray, right: np.ndarray) -> np.ndarray:
        raw = m.compute(left, right)
        d = raw.astype(np.float32) / 16.0
        d[raw < (dmin * 16)] = np.nan  # invalid = (minDisparity - 1) * 16
        return d

    return run


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--threads", type=int, default=holoscene.hardware_threads(), help="threads for both libraries")
    ap.add_argument("--runs", type=int, default=15, help="timed runs per method (median reported), >= 5")
    ap.add_argument("--write", default=None, help="write the results as Markdown to this file")
    args = ap.parse_args()
    if args.runs < 1:
        ap.error("--runs must be >= 1")

    holoscene.set_num_threads(args.threads)
    cv2.setNumThreads(args.threads)
    left_rgb, right_rgb, gt = skimage.data.stereo_motorcycle()
    left = cv2.cvtColor(left_rgb, cv2.COLOR_RGB2GRAY)
    right = cv2.cvtColor(right_rgb, cv2.COLOR_RGB2GRAY)
    finite = gt[np.isfinite(gt)]
    # Disparity range from the GT: [0, ceil(max / 16) * 16) (OpenCV needs a multiple of 16; same for both).
    dmin, dmax = 0, int(math.ceil(finite.max() / 16.0) * 16)
    ndisp = dmax - dmin
    print(f"motorcycle {left.shape[1]}x{left.shape[0]}, GT valid {np.isfinite(gt).mean():.3f} "
          f"(invalid = inf), GT disparity {finite.min():.1f}..{finite.max():.1f}, searched [{dmin}, {dmax}), "
          f"threads {args.threads}", flush=True)

    methods: dict[str, object] = {}
    for paths in (8, 4):
        for fill in (False, True):
            sgm = SGM(dmax, dmin, paths, fill=fill)
            methods[f"holoscene SGM {paths} paths" + (" + fill" if fill else "")] = sgm.compute
    # the default before the neighbour support (issue 14): what it adds, in density, accuracy and time
    methods["holoscene SGM 8 paths, lr_support 0"] = SGM(dmax, dmin, 8, lr_support=0).compute
    # OpenCV: pick the block size per mode by dense bad-2.0 (its docs suggest odd 3..11), then time that one.
    modes = [("SGBM", cv2.STEREO_SGBM_MODE_SGBM), ("HH", cv2.STEREO_SGBM_MODE_HH),
             ("SGBM_3WAY", cv2.STEREO_SGBM_MODE_SGBM_3WAY)]
    for name, mode in modes:
        best = None
        for block in (3, 5, 7, 9):
            fn = opencv_matcher(mode, block, dmin, ndisp)
            score = evaluate(fn(left, right), gt)[2]
            if best is None or score < best[0]:
                best = (score, block, fn)
        methods[f"OpenCV {name} (blockSize {best[1]})"] = best[2]

    results = {k: fn(left, right) for k, fn in methods.items()}  # warm-up + quality
    times: dict[str, list[float]] = {k: [] for k in methods}
    cpu: dict[str, list[float]] = {k: [] for k in methods}
    for _ in range(args.runs):
        for k, fn in methods.items():
            c0 = time.process_time()
            t0 = time.perf_counter()
            fn(left, right)
            times[k].append(time.perf_counter() - t0)
            cpu[k].append(time.process_time() - c0)

    ref = next(k for k in methods if "3WAY" in k)
    t_ref = float(np.median(times[ref]))
    rows = []
    for k in methods:
        t = float(np.median(times[k]))
        density, bad, dense_bad = evaluate(results[k], gt)
        rows.append((k, t * 1e3, t / t_ref, density, bad, dense_bad, float(np.median(cpu[k])) * 1e3,
                     min(times[k]) * 1e3, min(times[k]) / min(times[ref])))
    ocv_best_dense = min(r[5] for r in rows if r[0].startswith("OpenCV"))
    ocv_hh_bad = next(r[4] for r in rows if "HH" in r[0])

    header = ("| method | wall ms (median of %d) | median / SGBM_3WAY | wall ms (min) | min / SGBM_3WAY "
              "| CPU ms (median, all threads) | density | bad-2.0 (valid) | dense bad-2.0 |" % args.runs)
    lines = [header, "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for k, tms, ratio, density, bad, dense_bad, cms, tmin, rmin in rows:
        lines.append(f"| {k} | {tms:.1f} | {ratio:.2f} | {tmin:.1f} | {rmin:.2f} | {cms:.1f} | {density:.3f} "
                     f"| {bad:.4f} | {dense_bad:.4f} |")
    table = "\n".join(lines)
    print(table)
    h8 = next(r for r in rows if r[0] == "holoscene SGM 8 paths")
    h8f = next(r for r in rows if r[0] == "holoscene SGM 8 paths + fill")
    summary = [
        f"- 8 paths time / SGBM_3WAY: median {h8[2]:.2f}, min {h8[8]:.2f} (target <= 1.0, aim 0.7)",
        f"- dense bad-2.0, 8 paths + fill / OpenCV best mode: {h8f[5]:.4f} / {ocv_best_dense:.4f} = "
        f"{h8f[5] / ocv_best_dense:.2f} (target <= 0.6)",
        f"- bad-2.0 on valid pixels, 8 paths / OpenCV HH: {h8[4]:.4f} / {ocv_hh_bad:.4f} (target: not worse)",
    ]
    print("\n".join(summary))

    if args.write:
        cpu = platform.processor() or platform.machine()
        try:
            with open("/proc/cpuinfo") as f:
                cpu = next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
        except (OSError, StopIteration):
            pass
        cmd = "python3 benchmarks/stereo_middlebury.py " + " ".join(sys.argv[1:])
        text = "\n".join([
            "# Stereo: holoscene SGM vs OpenCV StereoSGBM (Middlebury 2014 motorcycle)",
            "",
            f"Date: {datetime.datetime.now(datetime.timezone.utc).strftime('%Y-%m-%d %H:%M UTC')}  ",
            f"Command: `{cmd}`  ",
            f"Machine: {cpu}, {os.cpu_count()} hardware threads (shared with other jobs: compare ratios), "
            f"threads used: {args.threads}; OpenCV {cv2.__version__} (opencv-python-headless), "
            f"holoscene {holoscene.__version__}.",
            "",
            f"Data: `skimage.data.stereo_motorcycle()`, {left.shape[1]}x{left.shape[0]}, grey input for all "
            f"methods; GT invalid (inf) pixels excluded; disparity range [{dmin}, {dmax}) from the GT maximum "
            f"{finite.max():.1f}. bad-2.0 = fraction with |d - GT| > 2 px among the method's valid pixels; dense "
            "bad-2.0 counts invalid pixels as bad. OpenCV: P1 = 8 cn bs^2, P2 = 32 cn bs^2, uniquenessRatio 10, "
            "speckleWindowSize 100, speckleRange 2, disp12MaxDiff 1, preFilterCap 63, blockSize chosen per mode "
            "from {3, 5, 7, 9} by dense bad-2.0. holoscene: default SGMConfig with max_disparity 64.",
            "",
            table,
            "",
            *summary,
            "",
        ])
        tmp = args.write + ".tmp"
        with open(tmp, "w") as f:
            f.write(text)
        os.replace(tmp, args.write)
        print(f"wrote {args.write}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
