"""Pipeline speed (issue 12): per-stage time of ``holoscene adas`` on a 640x480 street sequence (128 disparities)
and of ``holoscene indoor`` on the default indoor sequence, each beside its reference peer in the same run:
the same pipeline on the reference kernels (the numpy ground fit and stereo grid, OctoMap's own insertPointCloud
after the scene graph, reading the depth again) that the C++ kernels replaced. Wall and process CPU time
(all threads) per frame; runs alternate (current, reference) ``--repeats`` times, the table shows each stage's
median. ``--octomap-steps`` adds the map-quality table: the indoor OctoMap from every n-th pixel against the
full-resolution map (every pixel) of the same frames and poses.

Usage: PYTHONPATH=python python3 benchmarks/pipeline_speed.py [--street DIR] [--indoor DIR] [--threads 2]
       [--repeats 3] [--octomap-steps 16,8,4,2] [--skip-adas] [--skip-indoor]
(sequences missing from DIR are made first by ``holoscene sim street --frames 12 --seed 902 --width 640
--height 480`` and ``holoscene sim indoor``; the simulator is not timed)
"""
from __future__ import annotations

import argparse
import contextlib
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

import numpy as np  # noqa: E402

import holoscene  # noqa: E402
from holoscene.grid import stereo as grid_stereo, stereo_reference  # noqa: E402
from holoscene.grid.octomap3d import OctoMap3D  # noqa: E402
from holoscene.stereo import ground, ground_reference  # noqa: E402


def _sim(kind: str, out: Path, extra: list[str]) -> None:
    if not out.exists():
        env = {"PYTHONPATH": str(Path(holoscene.__file__).resolve().parents[1]), "PATH": "/usr/bin:/bin"}
        import os

        subprocess.run([sys.executable, "-m", "holoscene", "sim", kind, *extra, "--out", str(out)], check=True,
                       env={**os.environ, **env}, stdout=subprocess.DEVNULL)


@contextlib.contextmanager
def _reference_kernels():
    saved = ground._K, grid_stereo._K, OctoMap3D.insert_cloud
    ground._K, grid_stereo._K = ground_reference, stereo_reference
    OctoMap3D.insert_cloud = lambda self, p, o, r=-1.0: self._m.insert_cloud_octomap(np.ascontiguousarray(p, float),
                                                                                      np.asarray(o, float), float(r))
    try:
        yield
    finally:
        ground._K, grid_stereo._K, OctoMap3D.insert_cloud = saved


def _table(title: str, runs: dict[str, list[dict]], stages: list[str]) -> None:
    names = list(runs)
    print(f"### {title}\n")
    head = " | ".join(f"{n} wall | {n} CPU | {n} share" for n in names)
    print(f"| stage | {head} |\n|---|" + "---:|" * (3 * len(names)))
    med = {n: {s: (statistics.median(r[s][0] for r in runs[n]), statistics.median(r[s][1] for r in runs[n]))
               for s in stages + ["total"]} for n in names}
    for s in stages + ["total"]:
        cells = []
        for n in names:
            w, c = med[n][s]
            share = 100.0 * w / med[n]["total"][0] if med[n]["total"][0] else 0.0
            cells.append(f"{w:.1f} | {c:.1f} | {share:.1f}")
        label = f"**{s}**" if s == "total" else s
        print(f"| {label} | " + " | ".join(cells) + " |")
    for n in names:
        w, c = med[n]["total"]
        each = ", ".join(f"{r['total'][0]:.1f}" for r in runs[n])
        print(f"\n{n}: {w:.1f} ms/frame wall ({1000.0 / w:.1f} frames/s), {c:.1f} ms/frame CPU (runs: {each} ms wall)")
    print()


def _adas(seq: Path, tmp: Path, repeats: int) -> None:
    from holoscene.pipelines.adas import STAGES, AdasConfig, run_adas

    runs: dict[str, list[dict]] = {"C++ kernels": [], "numpy reference": []}
    for _ in range(repeats):
        for name in runs:
            with (_reference_kernels() if name != "C++ kernels" else contextlib.nullcontext()):
                s = run_adas(seq, tmp / name.split()[0], AdasConfig(), progress=False)
            t = s["timing"]
            row = {st: (t[st]["ms_per_frame"], t[st]["cpu_ms_per_frame"]) for st in STAGES}
            row["total"] = (s["ms_per_frame"], s["cpu_ms_per_frame"])
            runs[name].append(row)
    _table(f"ADAS, {s['image_size'][0]}x{s['image_size'][1]}, {s['max_disparity']} disparities, {s['frames']} frames "
           "(ms per frame; 'regions' is the simulated detector)", runs, list(STAGES))
    a, b = (sorted((tmp / n.split()[0] / "frames").iterdir()) for n in runs)
    same = [p.name for p in a] == [p.name for p in b] and all(x.read_bytes() == y.read_bytes() for x, y in zip(a, b))
    print(f"per-frame outputs (detections JSON, grid and overlay PNGs) byte-identical: {'yes' if same else 'NO'}\n")
    for name, rs in runs.items():
        w = statistics.median(r["total"][0] - r["regions"][0] for r in rs)
        print(f"{name}: {w:.1f} ms/frame wall without the simulated detector ({1000.0 / w:.1f} frames/s)")
    print()


def _indoor(seq: Path, tmp: Path, repeats: int) -> None:
    from holoscene.pipelines.indoor import IndoorConfig, build_octomap, run_indoor
    from holoscene.pipelines.scenegraph_indoor import run_scenegraph

    cfg = IndoorConfig()
    runs: dict[str, list[dict]] = {"now": [], "reference": []}
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        r = run_indoor(seq, None, cfg, progress=False)
        n = r.summary["frames"]
        wall, cpu = 1000 * (time.perf_counter() - t0) / n, 1000 * (time.process_time() - c0) / n
        ms = r.summary["ms_per_frame_by_stage"]
        runs["now"].append({"scenegraph + octomap insertion (worker)": (ms["scenegraph"], float("nan")),
                            "octomap (left after the scene graph)": (ms["octomap"], float("nan")),
                            "total": (wall, cpu)})
        with _reference_kernels():
            t0, c0 = time.perf_counter(), time.process_time()
            res = run_scenegraph(seq, cfg.scenegraph, progress=False)
            t1, c1 = time.perf_counter(), time.process_time()
            build_octomap(seq, res.stamps, res.poses, cfg, progress=False)
            t2, c2 = time.perf_counter(), time.process_time()
        n = res.frames
        runs["reference"].append({"scenegraph + octomap insertion (worker)": (1000 * (t1 - t0) / n, 1000 * (c1 - c0) / n),
                                  "octomap (left after the scene graph)": (1000 * (t2 - t1) / n, 1000 * (c2 - c1) / n),
                                  "total": (1000 * (t2 - t0) / n, 1000 * (c2 - c0) / n)})
    print(f"worker insertion time (now): {1000 * r.summary['octomap']['insert_s'] / n:.1f} ms/frame; "
          f"occupied voxels now {r.summary['octomap']['occupied_voxels']}")
    _table(f"Indoor, {n} frames 640x480 (ms per frame; reference: scene graph, then OctoMap's insertPointCloud on "
           "the depth read again)", runs, ["scenegraph + octomap insertion (worker)", "octomap (left after the scene graph)"])


def _octomap_quality(seq: Path, steps: list[int]) -> None:
    from holoscene.pipelines.indoor import IndoorConfig, build_octomap
    from holoscene.pipelines.scenegraph_indoor import run_scenegraph

    cfg = IndoorConfig()
    res = run_scenegraph(seq, cfg.scenegraph, progress=False)

    def keys(m: OctoMap3D, which: str) -> set:
        c = m.occupied_centers() if which == "occ" else m.free_centers()
        return set(map(tuple, np.floor(c / cfg.octomap_resolution).astype(np.int64).tolist()))

    def build(step: int):
        c = cfg.updated({"pixel_step": step})
        t0 = time.process_time()
        m = build_octomap(seq, res.stamps, res.poses, c, progress=False)
        return m, 1000 * (time.process_time() - t0) / res.frames

    full, full_ms = build(1)
    f_occ, f_free = keys(full, "occ"), keys(full, "free")
    print(f"### Indoor OctoMap from every n-th pixel against every pixel ({res.frames} frames, "
          f"{cfg.octomap_resolution} m voxels, {cfg.max_range} m range)\n")
    print("| pixel step | rays/frame | build CPU ms/frame (incl. depth reading) | occupied voxels | "
          "full map's occupied found occupied | occupied also occupied in the full map | "
          "full map's free found free | known voxels vs full |\n|---:|---:|---:|---:|---:|---:|---:|---:|")
    print(f"| 1 | {640 * 480} | {full_ms:.1f} | {len(f_occ)} | 1 | 1 | 1 | 1 |")
    for s in steps:
        m, ms = build(s)
        occ, free = keys(m, "occ"), keys(m, "free")
        print(f"| {s} | {(640 // s) * (480 // s)} | {ms:.1f} | {len(occ)} | {len(occ & f_occ) / len(f_occ):.3f} | "
              f"{len(occ & f_occ) / max(len(occ), 1):.3f} | {len(free & f_free) / len(f_free):.3f} | "
              f"{(len(occ) + len(free)) / (len(f_occ) + len(f_free)):.3f} |")
    print()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--street", type=Path, default=None)
    ap.add_argument("--indoor", type=Path, default=None)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--octomap-steps", default="", help="comma-separated pixel steps for the map-quality table")
    ap.add_argument("--skip-adas", action="store_true")
    ap.add_argument("--skip-indoor", action="store_true")
    args = ap.parse_args()
    if args.threads > 2:
        raise SystemExit("--threads: at most 2 on the shared machine")
    tmp = Path(tempfile.mkdtemp(prefix="pipeline_speed_"))
    street = args.street or tmp / "street480"
    indoor = args.indoor or tmp / "indoor"
    holoscene.set_num_threads(args.threads)
    print(f"{args.threads} holoscene threads; load average at start {open('/proc/loadavg').read().split()[:3]}\n")
    if not args.skip_adas:
        _sim("street", street, ["--frames", "12", "--seed", "902", "--width", "640", "--height", "480", "--no-progress"])
        _adas(street, tmp, args.repeats)
    if not args.skip_indoor:
        _sim("indoor", indoor, [])
        _indoor(indoor, tmp, args.repeats)
        if args.octomap_steps:
            _octomap_quality(indoor, [int(s) for s in args.octomap_steps.split(",")])
    print(f"load average at the end {open('/proc/loadavg').read().split()[:3]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
