"""Laser odometry + mapping per scan: holoscene's laser-map pipeline vs MRPT's icp-slam (Debian mrpt-apps).

    python3 benchmarks/laser_map_vs_mrpt.py [--log LOG] [--passes 10] [--repeats 7] [--keep DIR]

Both get the same real CARMEN log (tests/data, Malaga) twice: as recorded, and replayed forwards and backwards
``--passes`` times (ping-pong, as benchmarks/soak.py: consecutive scans stay neighbours) for a per-scan figure
less dominated by one-off costs. icp-slam reads each after ``carmen2rawlog -i LOG -o X.rawlog -w -q``. One
thread each (holoscene.set_num_threads(1), OMP_NUM_THREADS=1 for icp-slam), rounds interleaved, medians reported.
icp-slam's point map keeps every keyframe, so its time per scan grows along the replay (printed per pass).

Timing. holoscene: the pipeline's own wall time of odometry + grid insertion (``ms_per_scan``), and the wall and
process CPU time of the whole ``run_laser_map`` call (grid sizing included, the log already in memory).
icp-slam: its own per-step wall times (``log_times.txt``: ``processObservation`` of every odometry and scan
observation), and the process's wall and CPU time (getrusage of the child) minus those of a run on the log's
first scan only (start-up, config, map save), divided by the remaining scans.

icp-slam's settings come from /usr/share/mrpt/config_files/icp-slam/icp-slam_demo_classic.ini with the
overrides in ``MRPT_SETTINGS`` (matched to holoscene's LaserMapConfig defaults: 0.5 m correspondence gate, 50
iterations, 1e-4 convergence steps, every scan registered, new keyframe / map insertion after 0.25 m or 10 deg,
0.05 m grid, no-returns not cleared; no window, no 3D scenes, no pose logs). What icp-slam cannot match:
point-to-point ICP only (holoscene's default is point-to-line, so holoscene point-to-point is timed too), no
trimming (holoscene keeps the best 90 %), a global point map of all keyframes (holoscene: the last 10, voxel
0.05 m), and scans enter its grid only as keyframes (holoscene inserts every scan), so MRPT does less grid work.

carmen2rawlog 2.5.8 turns the log's timestamps into microseconds as ``1e-6 * t`` (every observation gets the
same stamp, so icp-slam's pose estimator drops the odometry); the log handed to it carries ``t * 1e12`` instead,
and the converted stamps are checked. The trajectories are compared (ATE, holoscene.evaluation.trajectory) to
show both did comparable work. Exit status 3 when mrpt-apps is missing (`apt-get install mrpt-apps`).
"""
from __future__ import annotations

import argparse
import dataclasses
import datetime
import os
import platform
import re
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import holoscene
from _laser_map_timing import timed_laser_map
from holoscene.evaluation.trajectory import Trajectory, evaluate_trajectory
from holoscene.io.carmen import CarmenLog, read_carmen, write_carmen
from holoscene.io.tum import poses_to_se3
from holoscene.pipelines.laser_map import LaserMapConfig

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_LOG = ROOT / "tests" / "data" / "malaga_localization_demo.carmen.log"
TEMPLATE = Path("/usr/share/mrpt/config_files/icp-slam/icp-slam_demo_classic.ini")
PEER_MISSING = 3  # exit status: run_all.py reports the benchmark as skipped

# section -> key -> value; holoscene's counterpart in the comment
MRPT_SETTINGS = {
    "ICP": {
        "maxIterations": "50",  # icp.max_iterations
        "minAbsStep_trans": "1e-4", "minAbsStep_rot": "1e-4",  # icp.tolerance_translation / _rotation
        "thresholdDist": "0.5", "thresholdAng_DEG": "0",  # icp.max_correspondence_distance, no range term
        "smallestThresholdDist": "0.5",  # no annealing of the gate after convergence (holoscene has none)
        "onlyUniqueRobust": "false",  # nearest neighbour per point, as holoscene
        "corresponding_points_decimation": "1",  # every point of the scan
        "skip_cov_calculation": "true",  # holoscene computes no covariance
    },
    "MappingApplication": {
        "LOG_FREQUENCY": "0", "SAVE_3D_SCENE": "false", "SAVE_POSE_LOG": "false",
        "SHOW_PROGRESS_3D_REAL_TIME": "false", "SHOW_LASER_SCANS_3D": "false",
        "CAMERA_3DSCENE_FOLLOWS_ROBOT": "false", "verbosity": "WARN",
        "localizationLinDistance": "0", "localizationAngDistance": "0",  # ICP on every scan
        "insertionLinDistance": "0.25", "insertionAngDistance": "10",  # odometry.keyframe_distance / _angle
        "minICPgoodnessToAccept": "0.3",  # icp.min_inlier_ratio
        "matchAgainstTheGrid": "false", "pointsMap_count": "1", "occupancyGrid_count": "1",
    },
    "MappingApplication_pointsMap_00_insertOpts": {"minDistBetweenLaserPoints": "0.05"},  # odometry.map_voxel
    "MappingApplication_occupancyGrid_00_creationOpts": {"resolution": "0.05"},  # resolution
    "MappingApplication_occupancyGrid_00_insertOpts": {
        "maxDistanceInsertion": "80",  # max_range (the log's PARAM)
        "maxOccupancyUpdateCertainty": "0.7",  # sensor_model.prob_hit
        "considerInvalidRangesAsFreeSpace": "false",  # sensor_model.clear_no_return
    },
}


def ini_with(template: str, settings: dict, rawlog: Path, out_dir: Path) -> str:
    """The template with ``key = value`` replaced (or added) per section, and the rawlog / output paths."""
    settings = {s: dict(kv) for s, kv in settings.items()}
    settings["MappingApplication"].update(rawlog_file=str(rawlog), logOutput_dir=str(out_dir), rawlog_offset="0")
    lines, section, done = [], None, set()

    def flush(sec):  # keys of the section not in the template go at its end
        for k, v in settings.get(sec, {}).items():
            if (sec, k) not in done:
                lines.append(f"{k} = {v}")
                done.add((sec, k))

    for line in template.splitlines():
        m = re.match(r"\s*\[(.+)\]\s*$", line)
        if m:
            flush(section)
            section = m.group(1)
        else:
            k = re.match(r"\s*([A-Za-z_][\w]*)\s*=", line)
            if k and k.group(1) in settings.get(section, {}):
                line = f"{k.group(1)} = {settings[section][k.group(1)]}"
                done.add((section, k.group(1)))
        lines.append(line)
    flush(section)
    for sec in settings:
        if any((sec, k) not in done for k in settings[sec]):
            lines.append(f"[{sec}]")
            flush(sec)
    return "\n".join(lines) + "\n"


def ping_pong(log: CarmenLog, passes: int) -> CarmenLog:
    """The log forwards, backwards, forwards ... (``passes`` legs), evenly re-stamped at its median period."""
    n = len(log.scans)
    leg = list(range(n)) + [i for p in range(1, passes) for i in (range(n - 2, -1, -1) if p % 2 else range(1, n))]
    dts = np.diff([s.timestamp for s in log.scans])
    dt = float(np.median(dts[dts > 0])) if np.any(dts > 0) else 0.1
    scans = [dataclasses.replace(log.scans[i], timestamp=k * dt, logger_timestamp=None) for k, i in enumerate(leg)]
    return CarmenLog(params=dict(log.params), scans=scans, comments=list(log.comments), mounting=log.mounting)


def to_rawlog(log: CarmenLog, rawlog: Path) -> None:
    """carmen2rawlog of ``log``, with the timestamp workaround (see the module docs), stamps checked."""
    n, span = len(log.scans), log.scans[-1].timestamp - log.scans[0].timestamp
    for scale in (1e12, 1.0):  # 2.5.8's 1e-6 bug, then a fixed converter
        carmen = rawlog.with_suffix(".carmen.log")
        write_carmen(carmen, log, scans=[dataclasses.replace(s, timestamp=1.0 + s.timestamp * scale)
                                         for s in log.scans])
        subprocess.run(["carmen2rawlog", "-i", str(carmen), "-o", str(rawlog), "-w", "-q"], check=True,
                       stdin=subprocess.DEVNULL, capture_output=True)
        gt = rawlog.with_suffix(".gt.txt")  # one line per distinct odometry stamp
        t = np.loadtxt(gt, comments="%", ndmin=2)[:, 0] if gt.exists() else np.zeros(1)
        if len(t) == n and (n == 1 or abs((t[-1] - t[0]) - span) <= 1e-3 * span + 1e-3):
            return
    raise RuntimeError(f"carmen2rawlog did not keep the timestamps of {n} scans (got {len(t)} distinct stamps)")


def run_icp_slam(ini: Path, out_dir: Path, n_scans: int) -> dict:
    """One icp-slam process: wall and CPU seconds, its per-step ms, the estimated base poses after every scan."""
    env = dict(os.environ, OMP_NUM_THREADS="1")
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    w = time.perf_counter()
    proc = subprocess.run(["icp-slam", str(ini)], stdin=subprocess.DEVNULL, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - w
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise RuntimeError(f"icp-slam failed ({proc.returncode}):\n{proc.stdout[-2000:]}{proc.stderr[-2000:]}")
    steps = np.loadtxt(out_dir / "log_times.txt", ndmin=2)[:, 0]
    path = np.loadtxt(out_dir / "log_estimated_path.txt", ndmin=2)
    if len(steps) != 2 * n_scans or len(path) != 2 * n_scans:  # odometry + scan observation per FLASER line
        raise RuntimeError(f"icp-slam logged {len(steps)} steps for {n_scans} scans (expected {2 * n_scans})")
    version = re.search(r"MRPT (\d+\.\d+\.\d+)", proc.stdout + proc.stderr)
    return {"wall": wall, "cpu": (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime),
            "step_ms": steps, "poses": path[1::2, 1:], "version": version.group(1) if version else "?"}


def ate(ref: np.ndarray, est: np.ndarray, align: str = "none") -> tuple[float, float]:
    """ATE rmse / max (m) between two (N, 4, 4) pose lists paired by index."""
    k = np.arange(len(ref), dtype=float)
    m = evaluate_trajectory(Trajectory(ref, k), Trajectory(est, k), align=align, max_dt=0.1)  # type: ignore[arg-type]
    return m.ate["rmse"], m.ate["max"]


def report(title: str, log: CarmenLog, rows: dict, one: list, passes: int) -> None:
    """Table, ratios and trajectory agreement of one workload."""
    med, n = statistics.median, len(log.scans)
    h = {k: (med(r.ms_per_scan for r, _, _ in rows[k]), med(w for _, w, _ in rows[k]) * 1e3 / n,
             med(c for _, _, c in rows[k]) * 1e3 / n) for k in ("p2l", "p2p")}
    m_in = med(float(r["step_ms"].sum()) for r in rows["mrpt"]) / n
    m_wall = med(f["wall"] - o["wall"] for f, o in zip(rows["mrpt"], one)) * 1e3 / max(n - 1, 1)
    m_cpu = med(f["cpu"] - o["cpu"] for f, o in zip(rows["mrpt"], one)) * 1e3 / max(n - 1, 1)
    print(f"## {title}: {n} scans")
    print(f"{'':44s} {'in-process wall':>15s} {'whole-run wall':>14s} {'CPU':>8s}   (ms per scan)")
    print(f"{'holoscene laser-map (point_to_line, default)':44s} {h['p2l'][0]:15.3f} {h['p2l'][1]:14.3f} {h['p2l'][2]:8.3f}")
    print(f"{'holoscene laser-map (point_to_point)':44s} {h['p2p'][0]:15.3f} {h['p2p'][1]:14.3f} {h['p2p'][2]:8.3f}")
    print(f"{'MRPT icp-slam (icpClassic, points + grid)':44s} {m_in:15.3f} {m_wall:14.3f} {m_cpu:8.3f}")
    split = {k: (med(r.ms_odometry for r, _, _ in rows[k]), med(r.ms_mapping for r, _, _ in rows[k])) for k in h}
    print("holoscene in-process split, odometry + grid insertion: "
          + ", ".join(f"{k} {o:.3f} + {g:.3f}" for k, (o, g) in split.items()))
    for k, what in (("p2l", "point_to_line"), ("p2p", "point_to_point")):
        print(f"ratio holoscene ({what}) / icp-slam: in-process wall {h[k][0] / m_in:.3f}x, "
              f"whole-run wall {h[k][1] / m_wall:.3f}x, CPU {h[k][2] / m_cpu:.3f}x")
    if passes > 1:
        by_sum = sorted((r["step_ms"] for r in rows["mrpt"]), key=lambda s: float(s.sum()))
        steps = by_sum[len(by_sum) // 2]  # the median run's: odometry + scan observation per scan
        legs = np.array_split(steps[0::2] + steps[1::2], passes)
        print(f"icp-slam in-process ms per scan, first pass {legs[0].mean():.3f}, last pass {legs[-1].mean():.3f} "
              "(its point map keeps every keyframe, revisits included)")

    T_h, T_p = poses_to_se3(rows["p2l"][-1][0].T_world_base), poses_to_se3(rows["p2p"][-1][0].T_world_base)
    T_m, T_o = poses_to_se3(rows["mrpt"][-1]["poses"]), poses_to_se3(np.array([s.odom_pose for s in log.scans]))
    a, b = ate(T_h, T_m), ate(T_h, T_m, "se2")
    print(f"robot-base trajectories: holoscene vs icp-slam ATE rmse {a[0]:.3f} m, max {a[1]:.3f} m "
          f"(se2-aligned {b[0]:.3f} / {b[1]:.3f} m); holoscene point_to_point vs icp-slam {ate(T_p, T_m)[0]:.3f} m; "
          f"wheel odometry vs holoscene {ate(T_h, T_o)[0]:.3f} m, vs icp-slam {ate(T_m, T_o)[0]:.3f} m; "
          f"holoscene used ICP on {int(rows['p2l'][-1][0].used_icp.sum())}/{n} scans")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--log", default=str(DEFAULT_LOG), help="a CARMEN log with FLASER lines")
    ap.add_argument("--passes", type=int, default=10, help="ping-pong legs of the replayed workload (1: none)")
    ap.add_argument("--repeats", type=int, default=7, help="interleaved rounds (after one warm-up round)")
    ap.add_argument("--keep", help="write the rawlogs, icp-slam .ini and outputs here (default: a temporary folder)")
    args = ap.parse_args()
    if args.passes < 1 or args.repeats < 1:
        ap.error("--passes and --repeats must be >= 1")
    missing = [t for t in ("icp-slam", "carmen2rawlog") if shutil.which(t) is None]
    if missing or not TEMPLATE.exists():
        print(f"laser_map_vs_mrpt: MRPT's {' and '.join(missing) or TEMPLATE} not found; the peer comes with "
              "Debian's mrpt-apps (sudo apt-get install mrpt-apps, ~18 MB; a benchmark peer only)", file=sys.stderr)
        return PEER_MISSING

    holoscene.set_num_threads(1)
    base = read_carmen(args.log)
    if len(base.scans) < 2:
        raise ValueError(f"log: {args.log} has {len(base.scans)} FLASER scans, at least 2 needed")
    loads = {f"pass{p}": ping_pong(base, p) for p in sorted({1, args.passes})}
    loads["one"] = dataclasses.replace(base, scans=loads["pass1"].scans[:1])  # start-up cost, subtracted
    work = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="laser_map_vs_mrpt_"))
    work.mkdir(parents=True, exist_ok=True)
    template, inis = TEMPLATE.read_text(), {}
    for name, lg in loads.items():
        to_rawlog(lg, work / f"{name}.rawlog")
        inis[name] = work / f"icp-slam_{name}.ini"
        inis[name].write_text(ini_with(template, MRPT_SETTINGS, work / f"{name}.rawlog", work / f"out_{name}"))

    p2l = LaserMapConfig()
    cfgs = {"p2l": p2l, "p2p": p2l.updated({"odometry.icp.method": "point_to_point"})}
    rows = {name: {"p2l": [], "p2p": [], "mrpt": []} for name in loads}
    version = "?"
    for rnd in range(args.repeats + 1):  # round 0 warms up
        for name, lg in loads.items():
            got = {"mrpt": run_icp_slam(inis[name], work / f"out_{name}", len(lg.scans))}
            if name != "one":
                got.update({k: timed_laser_map(lg, c) for k, c in cfgs.items()})
            version = got["mrpt"]["version"]
            for k, v in got.items():
                if rnd:
                    rows[name][k].append(v)
    if not args.keep:
        shutil.rmtree(work, ignore_errors=True)

    one = rows["one"]["mrpt"]
    print(f"# laser-map vs MRPT icp-slam {version} — {Path(args.log).name}, 1 thread each, median of {args.repeats} "
          f"interleaved rounds; icp-slam start-up + 1-scan run subtracted from its whole run: "
          f"{statistics.median(o['wall'] for o in one) * 1e3:.1f} ms wall, "
          f"{statistics.median(o['cpu'] for o in one) * 1e3:.1f} ms CPU")
    for name, lg in loads.items():
        if name != "one":
            p = int(name[4:])
            report("the log as recorded" if p == 1 else f"ping-pong replay, {p} passes", lg, rows[name], one, p)
    print(f"date {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M UTC}, python {platform.python_version()}, "
          f"{platform.machine()}, {holoscene.hardware_threads()} hw threads, load {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
