"""Soak: long runs of the streaming paths with resident memory sampled, to show it stays flat.

    python3 benchmarks/soak.py [--scans 10000] [--frames 2000] [--track-frames 20000] [--scenegraph-frames 3000]
        [--only laser|stereo|track|scenegraph] [--out build/soak.json]

* laser: the Malaga CARMEN log (tests/data) replayed forwards and backwards (consecutive scans stay
  neighbours) to ``--scans`` scans through LaserOdometry (ICP scan-to-map) and an OccupancyGrid insertion
  per scan, as a robot's mapping loop runs;
* track: the multi-object tracker over ``--track-frames`` frames of targets that keep entering and leaving;
* scenegraph: the scene-graph chain over ``--scenegraph-frames`` frames of a simulated office walk replayed;
* stereo: SGM + the v-disparity ground fit on the Middlebury Motorcycle pair (0.35 scale, 259 x 175) and a smaller
  street-sized pair in alternation, ``--frames`` frames through one matcher (buffers kept per image size).

RSS is read from /proc/self/statm every ``--every`` iterations after a warm-up; the report gives the
first and last samples, the maximum, and the least-squares growth per 1000 iterations. Growth that is
not a bounded warm-up (a leak, or history kept without bound) shows up as a steady slope.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

import holoscene

ROOT = Path(__file__).resolve().parents[1]

PAGE = os.sysconf("SC_PAGE_SIZE")


def rss_mb() -> float:
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * PAGE / 2**20


def summary(name: str, xs: list[int], mb: list[float], seconds: float) -> dict:
    x, y = np.asarray(xs, float), np.asarray(mb, float)
    slope = float(np.polyfit(x, y, 1)[0] * 1000) if len(x) > 2 else 0.0
    half = len(y) // 2
    slope2 = float(np.polyfit(x[half:], y[half:], 1)[0] * 1000) if len(x) - half > 2 else 0.0
    return {"run": name, "iterations": int(xs[-1]), "seconds": round(seconds, 1),
            "cpu_seconds": round(time.process_time(), 1),
            "rss_first_mb": round(float(y[0]), 1), "rss_last_mb": round(float(y[-1]), 1),
            "rss_max_mb": round(float(y.max()), 1),
            "second_half_range_mb": round(float(y[half:].max() - y[half:].min()), 2),
            "slope_mb_per_1000": round(slope, 3), "second_half_slope_mb_per_1000": round(slope2, 3),
            "samples": [[int(a), round(float(b), 2)] for a, b in zip(xs, mb)]}


def laser_soak(n_scans: int, every: int, warmup: int, history: int | None = 1000) -> dict:
    from holoscene.grid import OccupancyGrid
    from holoscene.io import read_carmen
    from holoscene.registration import LaserOdometry, LaserOdometryConfig

    log = read_carmen(ROOT / "tests" / "data" / "malaga_localization_demo.carmen.log")
    scans = log.scans
    order = list(range(len(scans))) + list(range(len(scans) - 2, 0, -1))  # ping-pong: no pose jumps
    # a bounded history, as a robot's endless loop sets it (the default keeps every step for the log's result)
    odo = LaserOdometry(LaserOdometryConfig(max_range=log.max_range or 80.0, history=history))
    grid = OccupancyGrid(0.05, 120, 120, origin=(-60, -60))
    xs, mb = [], []
    t0 = time.perf_counter()
    for k in range(n_scans):
        s = scans[order[k % len(order)]]
        step = odo.update(s.ranges, s.angles, odom=s.laser_pose, timestamp=float(k))
        T = step.T_world_laser
        grid.insert_scan(s.ranges, s.angles, T, odo.config.max_range)
        if k >= warmup and k % every == 0:
            xs.append(k)
            mb.append(rss_mb())
    return summary(f"laser odometry + grid (history {history})", xs, mb, time.perf_counter() - t0)


def stereo_soak(n_frames: int, every: int, warmup: int) -> dict:
    import cv2

    from holoscene.data import stereo_motorcycle
    from holoscene.stereo import SGM
    from holoscene.stereo.ground import estimate_ground

    m = stereo_motorcycle()
    left, right = (cv2.resize(np.ascontiguousarray(im), None, fx=0.35, fy=0.35, interpolation=cv2.INTER_AREA)
                   for im in (m.left, m.right))
    small = [np.ascontiguousarray(im[30:150, 10:230]) for im in (left, right)]
    sgm = SGM(max_disparity=48)
    xs, mb = [], []
    t0 = time.perf_counter()
    for k in range(n_frames):
        l, r = (left, right) if k % 2 == 0 else small
        d = sgm.compute(l, r)
        try:
            estimate_ground(d)
        except ValueError:
            pass  # no ground line in this crop: the error path is soaked too
        if k >= warmup and k % every == 0:
            xs.append(k)
            mb.append(rss_mb())
    return summary("SGM + ground (two image sizes)", xs, mb, time.perf_counter() - t0)


def track_soak(n_frames: int, every: int, warmup: int) -> dict:
    """The multi-object tracker over ``n_frames`` frames of a scene that never ends: 8 targets at a time on
    random straight paths through a 60 x 30 m area, each replaced by a new one when it leaves (so tracks keep being
    born and dying), noisy detections with misses and one-frame false positives."""
    from holoscene.detect.detection import Detection
    from holoscene.track import LiftedDetections, MultiObjectTracker

    rng = np.random.default_rng(5)
    dt = 0.1

    def new_target():
        p = np.array([rng.uniform(0, 60), rng.uniform(-15, 15)])
        return p, rng.normal(0, 1.5, 2), rng.choice(["pedestrian", "car"])

    targets = [new_target() for _ in range(8)]
    tracker = MultiObjectTracker()
    xs, mb = [], []
    born = 0
    t0 = time.perf_counter()
    for k in range(n_frames):
        pts, dets = [], []
        for i, (p, v, c) in enumerate(targets):
            p = p + v * dt
            if not (0 <= p[0] <= 60 and -15 <= p[1] <= 15):
                targets[i] = new_target()
                born += 1
                continue
            targets[i] = (p, v, c)
            if rng.random() < 0.9:  # 10 % misses
                pts.append(p + rng.normal(0, 0.2, 2))
                dets.append(Detection(c, 0.8, (0.0, 0.0, 10.0, 20.0)))
        if rng.random() < 0.3:  # a one-frame false positive somewhere
            pts.append(np.array([rng.uniform(0, 60), rng.uniform(-15, 15)]))
            dets.append(Detection("pedestrian", 0.5, (0.0, 0.0, 10.0, 20.0)))
        lifted = LiftedDetections.from_positions(dets, np.asarray(pts, float).reshape(-1, 2), np.eye(2) * 0.04)
        tracker.update(lifted, k * dt)
        if k >= warmup and k % every == 0:
            xs.append(k)
            mb.append(rss_mb())
    out = summary("tracker (8 live targets, %d replaced)" % born, xs, mb, time.perf_counter() - t0)
    out["live_tracks_at_end"] = tracker.num_tracks
    return out


def replayed_indoor(n_frames: int, work: Path, frames: int = 60) -> Path:
    """A TUM RGB-D folder of ``n_frames`` frames: a simulated 60-frame office walk (``holoscene sim indoor``)
    replayed forwards and backwards (the camera turns back, no pose jumps), the images and detections shared
    by file name, stamps advancing 1/30 s per frame."""
    src = work / "indoor_src"
    if not (src / "rgb.txt").is_file():
        import subprocess

        env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(Path(holoscene.__file__).resolve().parents[1]),
                                                         os.environ.get("PYTHONPATH", "")])}
        subprocess.run([sys.executable, "-m", "holoscene", "sim", "indoor", "--out", str(src), "--frames", str(frames),
                        "--seed", "7", "--no-progress"], check=True, env=env)
    rows = lambda name: [ln.split() for ln in (src / name).read_text().splitlines() if ln and not ln.startswith("#")]
    rgb, depth, gt = rows("rgb.txt"), rows("depth.txt"), rows("groundtruth.txt")
    order = list(range(len(rgb))) + list(range(len(rgb) - 2, 0, -1))
    seq = work / "indoor_replay"
    seq.mkdir(parents=True, exist_ok=True)
    for name in ("rgb", "depth", "detections"):
        if not (seq / name).exists():
            (seq / name).symlink_to(src / name)
    (seq / "intrinsics.json").write_text((src / "intrinsics.json").read_text())
    lines = {"rgb.txt": [], "depth.txt": [], "groundtruth.txt": []}
    for k in range(n_frames):
        i = order[k % len(order)]
        t = f"{2000000 + k / 30:.6f}"
        lines["rgb.txt"].append(f"{t} {rgb[i][1]}")
        lines["depth.txt"].append(f"{t} {depth[i][1]}")
        lines["groundtruth.txt"].append(" ".join([t] + gt[i][1:]))
    for name, ls in lines.items():
        (seq / name).write_text("\n".join(ls) + "\n")
    return seq


def scenegraph_soak(n_frames: int, every: int, warmup: int, work: Path) -> dict:
    """The whole scene-graph chain (3D boxes, MAP, keyframe group filter every 50 frames, global merge, rooms)
    over ``n_frames`` frames of a replayed office walk: the same objects seen again and again, as a robot that
    patrols one place for hours sees them. RSS sampled from the per-frame hook."""
    from holoscene.pipelines.scenegraph_indoor import run_scenegraph

    seq = replayed_indoor(n_frames, work)
    xs, mb = [], []

    def on_frame(k, *_):
        if k >= warmup and k % every == 0:
            xs.append(k)
            mb.append(rss_mb())

    t0 = time.perf_counter()
    run = run_scenegraph(seq, progress=False, on_frame=on_frame)
    out = summary("scene graph (replayed office walk)", xs, mb, time.perf_counter() - t0)
    out["objects"] = len(run.graphs["full"].objects)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scans", type=int, default=10000)
    ap.add_argument("--frames", type=int, default=2000)
    ap.add_argument("--track-frames", type=int, default=20000)
    ap.add_argument("--scenegraph-frames", type=int, default=3000)
    ap.add_argument("--work", default=str(ROOT / "build" / "soak"), help="folder for the simulated indoor walk")
    ap.add_argument("--only", choices=("laser", "stereo", "track", "scenegraph"), action="append",
                    help="run only these soaks (repeatable; default: all)")
    ap.add_argument("--every", type=int, default=100)
    ap.add_argument("--warmup", type=int, default=200)
    ap.add_argument("--out", default=str(ROOT / "build" / "soak.json"))
    args = ap.parse_args()
    runs = {"laser": lambda: laser_soak(args.scans, args.every, args.warmup),
            "stereo": lambda: stereo_soak(args.frames, args.every // 2, args.warmup),
            "track": lambda: track_soak(args.track_frames, args.every, args.warmup),
            "scenegraph": lambda: scenegraph_soak(args.scenegraph_frames, args.every // 2, args.warmup,
                                                  Path(args.work))}
    results = [runs[name]() for name in (args.only or runs)]
    for r in results:
        print(f"{r['run']:32s} {r['iterations']:6d} iterations in {r['seconds']:7.1f} s: RSS {r['rss_first_mb']:.1f} -> "
              f"{r['rss_last_mb']:.1f} MB (max {r['rss_max_mb']:.1f}), second half range {r['second_half_range_mb']:.2f} MB, "
              f"slope {r['slope_mb_per_1000']:+.3f} MB per 1000 ({r['second_half_slope_mb_per_1000']:+.3f} over the second half), "
              f"{r['cpu_seconds']:.0f} s CPU")
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps({"date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
                                          "results": results}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
