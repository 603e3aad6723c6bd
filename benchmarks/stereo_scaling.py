#!/usr/bin/env python3
"""How SGM time grows with W x H x D: holoscene SGM (8 paths) beside OpenCV StereoSGBM_3WAY, same run, same threads.

The Middlebury 2014 motorcycle pair (scikit-image) resized to each size (741x500 native, 1242x375 = KITTI
frame size, 1482x1000), each disparity range (64, 128, 256, and [-32, 96)); per cell the median wall time and
the median process CPU time of --rounds rounds, holoscene and OpenCV interleaved so that load from other
processes hits both alike. Ratios are holoscene / OpenCV in the same round set. Then holoscene's thread
scaling (1, 2, 4, 8 threads) at 1242x375 x 128 and 1482x1000 x 256: wall and CPU time, speed-up and whether
the output is identical to the 1-thread one.

    python3 benchmarks/stereo_scaling.py [--rounds 5] [--threads 2] [--write benchmarks/RESULTS-stereo-scaling.md]
"""
from __future__ import annotations

import argparse
import datetime
import os
import statistics
import time

import cv2
import numpy as np
import skimage.data

import holoscene
from holoscene.stereo import SGM

SIZES = [(741, 500), (1242, 375), (1482, 1000)]
RANGES = [(0, 64), (0, 128), (0, 256), (-32, 96)]


def timed(fn, *args):
    c0, t0 = time.process_time(), time.perf_counter()
    out = fn(*args)
    return out, time.perf_counter() - t0, time.process_time() - c0


def opencv_3way(dmin: int, ndisp: int):
    block = 5  # OpenCV's best 3WAY block size on the motorcycle pair (benchmarks/stereo_middlebury.py)
    m = cv2.StereoSGBM_create(minDisparity=dmin, numDisparities=ndisp, blockSize=block, P1=8 * block * block,
                              P2=32 * block * block, disp12MaxDiff=1, preFilterCap=63, uniquenessRatio=10,
                              speckleWindowSize=100, speckleRange=2, mode=cv2.STEREO_SGBM_MODE_SGBM_3WAY)
    return lambda left, right: m.compute(left, right)


def pair(size):
    left_rgb, right_rgb, _ = skimage.data.stereo_motorcycle()
    out = []
    for im in (left_rgb, right_rgb):
        g = cv2.cvtColor(im, cv2.COLOR_RGB2GRAY)
        if (g.shape[1], g.shape[0]) != size:
            g = cv2.resize(g, size, interpolation=cv2.INTER_CUBIC)
        out.append(np.ascontiguousarray(g))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--threads", type=int, default=min(2, holoscene.hardware_threads()))
    ap.add_argument("--write", default=None, help="write the tables as Markdown to this file")
    args = ap.parse_args()
    if args.rounds < 1:
        ap.error(f"--rounds must be >= 1, got {args.rounds}")

    lines = []
    emit = lambda s="": (print(s, flush=True), lines.append(s))  # noqa: E731
    for threads in sorted({1, args.threads}):
        holoscene.set_num_threads(threads)
        cv2.setNumThreads(threads)
        emit(f"### {threads} thread(s)")
        emit()
        emit("| W x H | disparities | holoscene wall ms | OpenCV 3WAY wall ms | wall ratio | holoscene CPU ms "
             "| OpenCV CPU ms | CPU ratio | holoscene ns per pixel-disparity (CPU) |")
        emit("|---|---|---:|---:|---:|---:|---:|---:|---:|")
        for size in SIZES:
            left, right = pair(size)
            for dmin, dmax in RANGES:
                sgm = SGM(dmax, dmin, 8)
                ocv = opencv_3way(dmin, dmax - dmin)
                sgm.compute(left, right), ocv(left, right)  # warm-up
                t = {"h": [], "o": [], "hc": [], "oc": []}
                for _ in range(args.rounds):
                    _, w, c = timed(sgm.compute, left, right)
                    t["h"].append(w), t["hc"].append(c)
                    _, w, c = timed(ocv, left, right)
                    t["o"].append(w), t["oc"].append(c)
                m = {k: statistics.median(v) * 1e3 for k, v in t.items()}
                ns = m["hc"] * 1e6 / (size[0] * size[1] * (dmax - dmin))
                emit(f"| {size[0]} x {size[1]} | [{dmin}, {dmax}) | {m['h']:.1f} | {m['o']:.1f} | "
                     f"{m['h'] / m['o']:.2f} | {m['hc']:.1f} | {m['oc']:.1f} | {m['hc'] / m['oc']:.2f} | {ns:.2f} |")
        emit()

    emit("### holoscene thread scaling (each pass split by direction from 4 threads on)")
    emit()
    emit("| W x H x D | threads | wall ms | CPU ms (all threads) | wall speed-up vs 1 | identical to 1 thread |")
    emit("|---|---:|---:|---:|---:|---|")
    for size, (dmin, dmax) in (((1242, 375), (0, 128)), ((1482, 1000), (0, 256))):
        left, right = pair(size)
        sgm = SGM(dmax, dmin, 8)
        ref = None
        base = None
        for threads in (1, 2, 4, 8):
            holoscene.set_num_threads(threads)
            d = sgm.compute(left, right)
            if ref is None:
                ref = d
            walls, cpus = [], []
            for _ in range(args.rounds):
                _, w, c = timed(sgm.compute, left, right)
                walls.append(w), cpus.append(c)
            w, c = statistics.median(walls) * 1e3, statistics.median(cpus) * 1e3
            base = base or w
            same = bool(np.array_equal(np.nan_to_num(d, nan=-1e9), np.nan_to_num(ref, nan=-1e9)))
            emit(f"| {size[0]} x {size[1]} x {dmax - dmin} | {threads} | {w:.1f} | {c:.1f} | {base / w:.2f} | {same} |")
    holoscene.set_num_threads(0)

    if args.write:
        cpu = "unknown CPU"
        try:
            with open("/proc/cpuinfo") as f:
                cpu = next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
        except (OSError, StopIteration):
            pass
        head = [
            "# Stereo scaling: holoscene SGM vs OpenCV StereoSGBM_3WAY against W x H x D",
            "",
            f"Date: {datetime.datetime.now(datetime.timezone.utc).strftime('%Y-%m-%d %H:%M UTC')}  ",
            f"Command: `python3 benchmarks/stereo_scaling.py --rounds {args.rounds} --threads {args.threads}`  ",
            f"Machine: {cpu}, {os.cpu_count()} hardware threads, load average {os.getloadavg()[0]:.1f} at the end "
            "(shared with other jobs: compare the ratios, CPU times are less sensitive to load than wall times); "
            f"OpenCV {cv2.__version__}, holoscene {holoscene.__version__}.",
            "",
        ]
        tmp = args.write + ".tmp"
        with open(tmp, "w") as f:
            f.write("\n".join(head + lines) + "\n")
        os.replace(tmp, args.write)
        print(f"wrote {args.write}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
