#!/usr/bin/env python3
"""holoscene 2D occupancy grid vs OctoMap on the real Malaga SICK log (37 scans x 361 beams).

The same scans, the same poses (odometry composed with the laser offset), 5 cm cells, the same max range
and sensor model go into
  * holoscene.grid.OccupancyGrid.insert_scan (C++, exact 2D traversal, per-scan dedupe),
  * OctoMap through pyoctomap (PyPI): OcTree.insertPointCloud of the scan as a planar 3D cloud (z = 2.5 cm),
  * OctoMap through holoscene.grid.OctoMap3D's binding (Debian liboctomap, the same insertPointCloud call:
    insert_cloud_octomap, not OctoMap3D.insert_cloud, which is holoscene's own faster insertion).
Neither OctoMap build has threaded insertion (no OpenMP in either library), and a 361-beam scan is far
below holoscene's threading threshold, so everything runs on 1 thread (OMP_NUM_THREADS=1,
holoscene.set_num_threads(1)). The three run interleaved, round by round, so load spikes on a shared
machine hit them alike.
Reported: ms per scan (median and min over the rounds), the speed ratios, and the agreement of the
occupied/free classification on the cells observed by both maps (pyoctomap's tree is written to .bt and
read back through holoscene.grid.OctoMap3D for a vectorised query: this also checks .bt compatibility).

    python3 benchmarks/grid_vs_octomap.py [--log PATH] [--resolution 0.05] [--repeats 5] [--beam-step K]
        [--max-range M]

--beam-step K keeps every K-th beam of each scan, --max-range M drops the returns at M m or beyond (both maps
alike): the scaling table of BENCHMARKS.md (cost against beams per scan and range).
"""
from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # idle OpenBLAS threads spin and steal a core

import argparse  # noqa: E402
import datetime  # noqa: E402
import math  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

# holoscene is the installed package (make install / make demo); the data ships in tests/data.
ROOT = Path(__file__).resolve().parents[1]

import holoscene  # noqa: E402
from holoscene.grid import OccupancyGrid, OctoMap3D, OctoMapConfig, SensorModel  # noqa: E402

DEFAULT_LOG = ROOT / "tests" / "data" / "malaga_localization_demo.carmen.log"


def load_scans(path: Path):
    """(ranges, angles, T_world_laser 3x3, max_range) per FLASER scan."""
    try:
        from holoscene.io.carmen import read_carmen
    except ImportError:  # fallback: minimal FLASER parser
        read_carmen = None
    scans = []
    if read_carmen is not None:
        log = read_carmen(path)
        offset = log.laser_offset
        max_range = log.max_range or 80.0
        for s in log.scans:
            x, y, th = s.odom_pose
            lx, ly = x + offset * math.cos(th), y + offset * math.sin(th)
            T = np.array([[math.cos(th), -math.sin(th), lx], [math.sin(th), math.cos(th), ly], [0, 0, 1.0]])
            scans.append((np.asarray(s.ranges, float), np.asarray(s.angles, float), T))
        return scans, float(max_range), "holoscene.io.carmen"
    offset, max_range = 0.0, 80.0
    for line in open(path):
        t = line.split()
        if not t:
            continue
        if t[0] == "PARAM" and t[1] == "robot_frontlaser_offset":
            offset = float(t[2])
        if t[0] == "PARAM" and t[1] == "robot_front_laser_max":
            max_range = float(t[2])
        if t[0] == "FLASER":
            n = int(t[1])
            r = np.array(t[2:2 + n], float)
            ox, oy, oth = (float(v) for v in t[5 + n:8 + n])
            T = np.array([[math.cos(oth), -math.sin(oth), ox + offset * math.cos(oth)],
                          [math.sin(oth), math.cos(oth), oy + offset * math.sin(oth)], [0, 0, 1.0]])
            scans.append((r, np.linspace(-math.pi / 2, math.pi / 2, n), T))
    return scans, max_range, "minimal FLASER parser"


def clouds_for_octomap(scans, max_range, z):
    out = []
    for r, a, T in scans:
        keep = r < max_range  # no-return readings are not inserted (clear_no_return=False)
        xy = T[:2, 2] + (np.c_[r[keep] * np.cos(a[keep]), r[keep] * np.sin(a[keep])] @ T[:2, :2].T)
        out.append((np.ascontiguousarray(np.c_[xy, np.full(len(xy), z)]), np.array([T[0, 2], T[1, 2], z])))
    return out


def grid_geometry(scans, max_range, res):
    pts = [T[:2, 2] for _, _, T in scans]
    for r, a, T in scans:
        keep = r < max_range
        pts.extend(T[:2, 2] + (np.c_[r[keep] * np.cos(a[keep]), r[keep] * np.sin(a[keep])] @ T[:2, :2].T))
    pts = np.array(pts)
    lo = np.floor((pts.min(0) - 1.0) / res) * res
    hi = np.ceil((pts.max(0) + 1.0) / res) * res
    return lo, hi - lo


clock = time.perf_counter  # --clock cpu: time.process_time


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--log", type=Path, default=DEFAULT_LOG)
    ap.add_argument("--resolution", type=float, default=0.05)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--beam-step", type=int, default=1, help="keep every K-th beam of each scan")
    ap.add_argument("--clock", choices=("wall", "cpu"), default="wall",
                    help="time with the wall clock or this process's CPU time (less sensitive to a loaded machine)")
    ap.add_argument("--max-range", type=float, default=None, help="drop returns at or beyond this range (m)")
    args = ap.parse_args(argv)
    if args.beam_step < 1:
        ap.error(f"--beam-step must be >= 1, got {args.beam_step}")
    global clock
    clock = time.process_time if args.clock == "cpu" else time.perf_counter
    res = args.resolution
    holoscene.set_num_threads(1)

    scans, max_range, reader = load_scans(args.log)
    scans = [(r[::args.beam_step], a[::args.beam_step], T) for r, a, T in scans]
    if args.max_range is not None:
        max_range = min(max_range, args.max_range)
    origin, size = grid_geometry(scans, max_range, res)
    z = res / 2
    clouds = clouds_for_octomap(scans, max_range, z)
    model = SensorModel(prob_hit=0.7, prob_miss=0.4, clamp_min=0.1192, clamp_max=0.971)
    n_beams = sum(len(r) for r, _, _ in scans)
    mean_len = float(np.mean(np.concatenate([r[r < max_range] for r, _, _ in scans])))
    print(f"log: {args.log.name} ({reader}): {len(scans)} scans, {n_beams} beams (step {args.beam_step}), "
          f"max range {max_range:g} m (mean return {mean_len:.1f} m), "
          f"grid {size[0]:.1f} x {size[1]:.1f} m at {res * 100:g} cm")

    # Interleaved rounds: in each round holoscene, pyoctomap and the Debian OctoMap each insert the whole log
    # once, so load spikes on this shared machine hit all three alike; median (and min) over the rounds.
    # 1 thread for all: OctoMap's insertPointCloud is serial in both builds.
    try:
        import pyoctomap
    except ImportError:
        pyoctomap = None
        print("pyoctomap not importable: skipped")
    t_hs, t_batch, t_py, t_deb = [], [], [], []
    g = tree = om = None
    same_n = len({len(r) for r, _, _ in scans}) == 1
    if same_n:
        R_all = np.stack([r for r, _, _ in scans])
        A_all = np.stack([a for _, a, _ in scans])
        T_all = np.stack([T for _, _, T in scans])
    for _ in range(args.repeats):
        if same_n:
            gb = OccupancyGrid(res, size[0], size[1], origin=tuple(origin), model=model)
            t0 = clock()
            gb.insert_scans(R_all, A_all, T_all, max_range)
            t_batch.append((clock() - t0) / len(scans) * 1e3)
        g = OccupancyGrid(res, size[0], size[1], origin=tuple(origin), model=model)
        t0 = clock()
        for r, a, T in scans:
            g.insert_scan(r, a, T, max_range)
        t_hs.append((clock() - t0) / len(scans) * 1e3)
        if pyoctomap is not None:
            tree = pyoctomap.OcTree(res)
            tree.setProbHit(0.7)
            tree.setProbMiss(0.4)
            t0 = clock()
            for pts, org in clouds:
                tree.insertPointCloud(pts, org, max_range)
            t_py.append((clock() - t0) / len(scans) * 1e3)
        # liboctomap's own OcTree::insertPointCloud: OctoMap3D.insert_cloud is holoscene's faster equivalent
        # (rays into a bitmap, lazy updates) since 2026-12-23 and would not measure the Debian library.
        om = OctoMap3D(res, OctoMapConfig())
        t0 = clock()
        for pts, org in clouds:
            om._m.insert_cloud_octomap(pts, org, max_range)
        t_deb.append((clock() - t0) / len(scans) * 1e3)
    med = statistics.median
    hs_ms, hs_min = med(t_hs), min(t_hs)
    if same_n and not np.array_equal(gb.log_odds(), g.log_odds()):
        print("ERROR: batch insertion differs from scan-by-scan insertion")
        return 1

    # Agreement on cells observed by both.
    obs = g.observed_mask()
    iy, ix = np.nonzero(obs)
    centres = np.c_[g.cell_to_world(np.c_[ix, iy]), np.full(len(ix), z)]
    hs_occ = g.log_odds()[iy, ix] > 0

    def agreement(octomap3d: OctoMap3D):
        p = octomap3d.occupancy(centres)
        both = np.isfinite(p)
        agree = (p[both] > 0.5) == hs_occ[both]
        return both.sum(), agree.mean(), octomap3d.num_leaves

    rows = []
    if tree is not None:
        with tempfile.TemporaryDirectory() as d:
            bt = os.path.join(d, "pyoctomap.bt")
            tree.writeBinary(bt)
            n_both, agree_py, _ = agreement(OctoMap3D.load(bt))
        rows.append(("OctoMap (pyoctomap, PyPI)", med(t_py), min(t_py), n_both, agree_py))
    n_both_d, agree_d, _ = agreement(om)
    rows.append(("OctoMap (Debian liboctomap via OctoMap3D)", med(t_deb), min(t_deb), n_both_d, agree_d))

    print(f"\n{'1 thread, ms per scan':44s} {'median':>8s} {'min':>8s} {'ratio med':>10s} {'ratio min':>10s} "
          f"{'cells both obs.':>16s} {'agreement':>10s}")
    print(f"{'holoscene OccupancyGrid.insert_scan':44s} {hs_ms:8.3f} {hs_min:8.3f} {'':>10s} {'':>10s} "
          f"{int(obs.sum()):16d} {'':>10s}")
    if t_batch:
        print(f"{'holoscene OccupancyGrid.insert_scans (batch)':44s} {med(t_batch):8.3f} {min(t_batch):8.3f} "
              f"{'':>10s} {'':>10s} {int(obs.sum()):16d} {'':>10s}")
    for name, ms, ms_min, n_both, agree in rows:
        print(f"{name:44s} {ms:8.3f} {ms_min:8.3f} {ms / hs_ms:9.1f}x {ms_min / hs_min:9.1f}x {n_both:16d} "
              f"{agree * 100:9.2f}%")
    if t_batch:
        print(f"batch ratios: pyoctomap {med(t_py) / med(t_batch) if t_py else float('nan'):.1f}x (median), "
              f"Debian OctoMap {med(t_deb) / med(t_batch):.1f}x (median)")
    print(f"\n{args.repeats} interleaved rounds ({args.clock} clock); ratio = OctoMap time / holoscene insert_scan time; agreement = same occupied/free "
          f"class on the cells both maps observed; {g.update_count} holoscene cell updates; "
          f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS')}, holoscene threads {holoscene.get_num_threads()}; "
          f"{datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M UTC}")
    ok = all(a >= 0.95 for *_, a in rows)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
