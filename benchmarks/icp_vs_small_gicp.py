"""Scan-to-previous-scan 2D ICP on the Malaga CARMEN log: holoscene.registration.icp2d vs small_gicp.

Both sides get, for every pair (scan i-1 = target, scan i = source): the same points (valid returns, z = 0
for small_gicp), the same initial guess (odometry increment), the same max correspondence distance, the same
iteration cap and convergence thresholds, one thread each, no trimming (small_gicp has none), point-to-point
ICP ('ICP' in small_gicp). Timing covers everything from the raw points to the result (kd-tree build included).
Reported: median ms per pair over several runs, the ratio, and the per-pair difference of the transforms.
Also: holoscene point-to-line per pair, and the laser-map pipeline's ms per scan on the same log.

    python3 benchmarks/icp_vs_small_gicp.py [--log LOG] [--repeats 7] [--beam-step K] [--no-laser-map]

--beam-step K keeps every K-th beam of each scan (points per scan for the scaling table of BENCHMARKS.md).
"""
from __future__ import annotations

import argparse
import datetime
import math
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

# holoscene is the installed package (make install / make demo); the data ships in tests/data.
ROOT = Path(__file__).resolve().parents[1]

import holoscene  # noqa: E402
from holoscene.io.carmen import read_carmen  # noqa: E402
from holoscene.registration import icp2d, scan_to_points, se2, se2_params  # noqa: E402

DEFAULT_LOG = ROOT / "tests" / "data" / "malaga_localization_demo.carmen.log"


def _sg_version() -> str:
    try:
        import importlib.metadata as md

        return md.version("small_gicp")
    except Exception:  # noqa: BLE001
        return "?"


def small_gicp_pair(sg, src3, tgt3, T0_4, max_corr, max_iter, eps_t, eps_r):
    target = sg.PointCloud(tgt3)
    tree = sg.KdTree(target, num_threads=1)
    source = sg.PointCloud(src3)
    res = sg.align(target, source, tree, T0_4, registration_type="ICP", max_correspondence_distance=max_corr,
                   num_threads=1, max_iterations=max_iter, rotation_epsilon=eps_r, translation_epsilon=eps_t)
    return res


def to4(T3):
    T = np.eye(4)
    T[:2, :2] = T3[:2, :2]
    T[:2, 3] = T3[:2, 2]
    return T


def to3(T4):
    return se2(T4[0, 3], T4[1, 3], math.atan2(T4[1, 0], T4[0, 0]))


clock = time.perf_counter  # --clock cpu: time.process_time


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--log", default=str(DEFAULT_LOG))
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--max-correspondence-distance", type=float, default=0.5)
    ap.add_argument("--max-iterations", type=int, default=100)
    ap.add_argument("--eps-translation", type=float, default=1e-4)
    ap.add_argument("--eps-rotation", type=float, default=1e-4)
    ap.add_argument("--beam-step", type=int, default=1, help="keep every K-th beam of each scan")
    ap.add_argument("--clock", choices=("wall", "cpu"), default="wall",
                    help="time with the wall clock or this process's CPU time (less sensitive to a loaded machine)")
    ap.add_argument("--no-laser-map", action="store_true", help="skip the laser-map pipeline timing")
    args = ap.parse_args()
    if args.beam_step < 1:
        ap.error(f"--beam-step must be >= 1, got {args.beam_step}")
    global clock
    clock = time.process_time if args.clock == "cpu" else time.perf_counter

    import small_gicp as sg

    holoscene.set_num_threads(1)
    log = read_carmen(args.log)
    max_range = log.max_range or 80.0
    k = args.beam_step
    pts = [scan_to_points(np.asarray(s.ranges)[::k], np.asarray(s.angles)[::k], max_range, 0.05) for s in log.scans]
    pts3 = [np.ascontiguousarray(np.c_[p, np.zeros(len(p))]) for p in pts]
    L = [se2(*s.laser_pose) for s in log.scans]
    pairs = [(i - 1, i) for i in range(1, len(pts))]
    inits = [np.linalg.inv(L[t]) @ L[s] for t, s in pairs]  # T_target_source from odometry
    kw = dict(max_correspondence_distance=args.max_correspondence_distance, trim_fraction=1.0,
              max_iterations=args.max_iterations, tolerance_translation=args.eps_translation,
              tolerance_rotation=args.eps_rotation)

    def run_holo(method):
        out, times = [], []
        for (t, s), T0 in zip(pairs, inits):
            a = clock()
            r = icp2d(pts[s], pts[t], T0, method=method, **kw)
            times.append(clock() - a)
            out.append(r)
        return out, times

    def run_sg():
        out, times = [], []
        for (t, s), T0 in zip(pairs, inits):
            T04 = to4(T0)
            a = clock()
            r = small_gicp_pair(sg, pts3[s], pts3[t], T04, args.max_correspondence_distance, args.max_iterations,
                                args.eps_translation, args.eps_rotation)
            times.append(clock() - a)
            out.append(r)
        return out, times

    # warm-up, then interleaved repeats; per pair the median over repeats, then the median over pairs
    run_holo("point_to_point"), run_sg(), run_holo("point_to_line")
    th, ts, tl = [], [], []
    for _ in range(args.repeats):
        rh, a = run_holo("point_to_point")
        rs, b = run_sg()
        rl, c = run_holo("point_to_line")
        th.append(a), ts.append(b), tl.append(c)
    med = lambda rows: statistics.median([statistics.median(col) for col in zip(*rows)]) * 1e3  # noqa: E731
    mean = lambda rows: statistics.mean([statistics.median(col) for col in zip(*rows)]) * 1e3  # noqa: E731
    ms_h, ms_s, ms_l = med(th), med(ts), med(tl)

    dt_cm, dr_deg = [], []
    for r_h, r_s in zip(rh, rs):
        D = np.linalg.inv(r_h.T_target_source) @ to3(np.asarray(r_s.T_target_source))
        x, y, th_ = se2_params(D)
        dt_cm.append(100 * math.hypot(x, y))
        dr_deg.append(abs(math.degrees(th_)))
    dt_cm, dr_deg = np.array(dt_cm), np.array(dr_deg)
    agree = (dt_cm <= 2.0) & (dr_deg <= 0.5)
    # point-to-line vs point-to-point (holoscene) for information
    dl = [100 * math.hypot(*se2_params(np.linalg.inv(a.T_target_source) @ b.T_target_source)[:2])
          for a, b in zip(rh, rl)]

    # laser-map pipeline on the same log
    from _laser_map_timing import timed_laser_map
    from holoscene.pipelines.laser_map import LaserMapConfig

    lm = [] if args.no_laser_map else [timed_laser_map(log, LaserMapConfig())[0] for _ in range(3)]
    lm_ms = statistics.median(r.ms_per_scan for r in lm) if lm else float("nan")
    lm_odo = statistics.median(r.ms_odometry for r in lm) if lm else float("nan")
    lm_map = statistics.median(r.ms_mapping for r in lm) if lm else float("nan")

    n = len(pairs)
    print(f"# icp2d vs small_gicp {_sg_version()} — {Path(args.log).name}, "
          f"{n} scan pairs, ~{int(np.mean([len(p) for p in pts]))} points/scan, 1 thread, median of {args.repeats}, {args.clock} clock")
    print(f"{'':32s} {'ms/pair (median)':>17s} {'ms/pair (mean)':>15s} {'converged':>10s}")
    print(f"{'holoscene icp2d point_to_point':32s} {ms_h:17.3f} {mean(th):15.3f} {sum(r.converged for r in rh):6d}/{n}")
    print(f"{'small_gicp ICP (point-to-point)':32s} {ms_s:17.3f} {mean(ts):15.3f} {sum(bool(r.converged) for r in rs):6d}/{n}")
    print(f"{'holoscene icp2d point_to_line':32s} {ms_l:17.3f} {mean(tl):15.3f} {sum(r.converged for r in rl):6d}/{n}")
    print(f"time ratio holoscene/small_gicp (point-to-point): {ms_h / ms_s:.3f}x  (point_to_line: {ms_l / ms_s:.3f}x)")
    print(f"iterations: holoscene p2p median {int(np.median([r.iterations for r in rh]))}, "
          f"small_gicp median {int(np.median([r.iterations for r in rs]))}, holoscene p2l median "
          f"{int(np.median([r.iterations for r in rl]))}")
    print(f"transform difference p2p vs small_gicp: translation median {np.median(dt_cm):.3f} cm, max {dt_cm.max():.3f} cm;"
          f" rotation median {np.median(dr_deg):.4f} deg, max {dr_deg.max():.4f} deg")
    print(f"pairs agreeing within 2 cm / 0.5 deg: {agree.sum()}/{n} = {100 * agree.mean():.1f} %")
    print(f"holoscene point_to_line vs point_to_point: translation median {np.median(dl):.2f} cm, max {max(dl):.2f} cm")
    print(f"laser-map pipeline ({LaserMapConfig().odometry.icp.method}, {LaserMapConfig().odometry.mode}, 0.05 m grid): {lm_ms:.2f} ms per scan "
          f"(odometry {lm_odo:.2f}, mapping {lm_map:.2f})")
    print(f"date {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M UTC}, python {platform.python_version()}, "
          f"{platform.machine()}, {holoscene.hardware_threads()} hw threads")
    return 0


if __name__ == "__main__":
    sys.exit(main())
