"""What reading a street sequence costs the ADAS pipeline: the simulator's folder (PNG files + CARMEN log) against
the same sequence as ROS bags (PNG CompressedImage or raw rgb8 Image, LaserScan, Odometry, tf), same process,
same run.

    python3 benchmarks/adas_bag_read.py [--frames 40] [--width 640] [--height 480] [--repeats 5]

Timed per source: open (calibration, laser log, first image; for a bag also topic choice, CameraInfo and tf) +
iterate every frame (left and right decoded to RGB, stamps, labels for the folder) -- what ``run_adas`` does
before and between its stages. ms per frame = (open + iterate) / frames; wall and process CPU time, medians of
the repeats, the sources run alternately after one warm-up each. Single-threaded (OpenCV threads = 1).
"""
from __future__ import annotations

import argparse
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path


from holoscene.io.rosbag.street import write_street_bag  # noqa: E402
from holoscene.io.street import open_street  # noqa: E402
from holoscene.sim.street import StreetConfig, generate_street  # noqa: E402


def read_all(path: Path) -> tuple[float, float, int]:
    t, c = time.perf_counter(), time.process_time()
    src = open_street(path)
    n = sum(1 for _ in src.frames())
    return time.perf_counter() - t, time.process_time() - c, n


def main() -> int:
    import cv2

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=40)
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=480)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--seed", type=int, default=5)
    args = ap.parse_args()
    cv2.setNumThreads(1)
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        seq = d / "seq"
        cfg = StreetConfig(frames=args.frames, seed=args.seed).updated({"camera.width": args.width,
                                                                         "camera.height": args.height})
        generate_street(seq, cfg, progress=False)
        sources = {"folder": seq}
        for name, fmt, comp in (("ros1 rgb8", "ros1", False), ("ros1 png", "ros1", True),
                                ("ros2 png", "ros2", True), ("mcap png", "mcap", True)):
            p = d / (name.replace(" ", "_") + (".bag" if fmt == "ros1" else ""))
            write_street_bag(seq, p, fmt, comp)
            sources[name] = p
        for p in sources.values():
            read_all(p)  # warm-up (page cache, imports)
        runs: dict[str, list[tuple[float, float]]] = {k: [] for k in sources}
        for _ in range(args.repeats):
            for name, p in sources.items():
                wall, cpu, n = read_all(p)
                assert n == args.frames, (name, n)
                runs[name].append((wall, cpu))
    print(f"# {args.frames} frames {args.width}x{args.height}, median of {args.repeats}, {platform.node()}, "
          f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}")
    print("| source | wall ms/frame | CPU ms/frame | wall / folder |")
    print("|---|---:|---:|---:|")
    ref = statistics.median(w for w, _ in runs["folder"])
    for name, r in runs.items():
        wall, cpu = statistics.median(w for w, _ in r), statistics.median(c for _, c in r)
        print(f"| {name} | {1000 * wall / args.frames:.2f} | {1000 * cpu / args.frames:.2f} | {wall / ref:.2f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
