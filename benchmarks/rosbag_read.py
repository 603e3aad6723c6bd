"""Reading speed of ROS bags: holoscene's readers against rosbags' own plain loop (open, iterate the topic's
connections, deserialise every message), same bags, same process, same run.

    python3 benchmarks/rosbag_read.py [--scans 5000] [--frames 150] [--repeats 3]

Bags are written first (ROS 1 .bag, ROS 2 SQLite folder, ROS 2 MCAP folder) into a temporary directory:
* LaserScan bag: N scans of 361 beams (+ Odometry at the same rate + one static tf);
* RGB-D bag: M frames of 320x240 rgb8 colour + 32FC1 depth + CameraInfo + PoseStamped.
holoscene's figures include everything its readers do on top of deserialising: for laser, REP 117 range
semantics, odometry interpolation, tf lookup and building the CarmenLog; for RGB-D, decoding the pixels into
RGB / float32 metres and pairing depth and pose to colour by stamp. Messages per second count every message
on the topics read (scan + odometry + tf; colour + depth + camera info + pose). Medians of the repeats, the
two readers run alternately after one warm-up run each.
"""
from __future__ import annotations

import argparse
import math
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


from holoscene.io.rosbag import BagWriter, read_laser_bag  # noqa: E402
from holoscene.io.rosbag.reader import Bag  # noqa: E402
from holoscene.io.rosbag.rgbd import iter_rgbd_bag  # noqa: E402


def write_laser(path: Path, fmt: str, n: int) -> None:
    rng = np.random.default_rng(0)
    with BagWriter(path, fmt) as w:
        w.static_tf(0.0, "base_link", "laser", np.eye(4))
        for k in range(n):
            t = 1.0 + 0.025 * k
            r = (5.0 + 2.0 * np.sin(np.linspace(0, 6, 361) + 0.01 * k) + rng.normal(0, 0.01, 361)).astype(np.float32)
            r[::37] = np.inf
            w.laser_scan("/scan", t, r, -math.pi / 2, math.pi / 360, 0.1, 30.0)
            T = np.eye(4)
            T[0, 3] = 0.01 * k
            w.odometry("/odom", t, T)


def write_rgbd(path: Path, fmt: str, n: int) -> None:
    rng = np.random.default_rng(1)
    h, wd = 240, 320
    K = np.array([[262.5, 0, 159.5], [0, 262.5, 119.5], [0, 0, 1]])
    rgb = rng.integers(0, 256, (h, wd, 3), dtype=np.uint8)
    depth = rng.uniform(0.5, 4.0, (h, wd)).astype(np.float32)
    with BagWriter(path, fmt) as w:
        w.camera_info("/camera/color/camera_info", 1.0, K, wd, h)
        for k in range(n):
            t = 1.0 + k / 30.0
            w.image("/camera/color/image_raw", t, rgb, "rgb8")
            w.image("/camera/depth/image_raw", t, depth, "32FC1")
            T = np.eye(4)
            T[0, 3] = 0.01 * k
            w.pose("/camera/pose", t, T)


def plain_loop(path: Path, topics: list[str]) -> int:
    """rosbags' own loop: what any reader must do at least."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    n = 0
    p = path
    with AnyReader([p], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
        conns = [c for c in reader.connections if c.topic in topics]
        for conn, _, raw in reader.messages(connections=conns):
            reader.deserialize(raw, conn.msgtype)
            n += 1
    return n


def count(path: Path, topics: list[str]) -> int:
    with Bag(path) as b:
        return sum(b.counts.get(t, 0) for t in topics)


def timed_pair(a, b, repeats: int) -> tuple[float, float]:
    """Median times of a and b, run alternately (the machine's load drifts; both see the same drift)."""
    ta, tb = [], []
    a(), b()  # warm-up: imports, type generation, page cache
    for _ in range(repeats):
        for fn, ts in ((a, ta), (b, tb)):
            t0 = time.perf_counter()
            fn()
            ts.append(time.perf_counter() - t0)
    return statistics.median(ta), statistics.median(tb)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scans", type=int, default=5000)
    ap.add_argument("--frames", type=int, default=150)
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args()
    from importlib import metadata

    print(f"rosbags {metadata.version('rosbags')}, Python {platform.python_version()}, "
          f"{platform.machine()}, median of {args.repeats}")
    print()
    print("| bag | format | messages | rosbags plain loop [msg/s] | holoscene reader [msg/s] | holoscene / plain |")
    print("|---|---|---:|---:|---:|---:|")
    with tempfile.TemporaryDirectory() as tmp:
        for kind in ("LaserScan", "RGB-D"):
            for fmt in ("ros1", "ros2", "mcap"):
                path = Path(tmp) / f"{kind}_{fmt}{'.bag' if fmt == 'ros1' else ''}"
                if kind == "LaserScan":
                    write_laser(path, fmt, args.scans)
                    topics = ["/scan", "/odom", "/tf_static"]
                    ours = lambda: read_laser_bag(path)  # noqa: E731
                else:
                    write_rgbd(path, fmt, args.frames)
                    topics = ["/camera/color/image_raw", "/camera/depth/image_raw", "/camera/color/camera_info",
                              "/camera/pose"]
                    ours = lambda: sum(1 for _ in iter_rgbd_bag(path))  # noqa: E731
                n = count(path, topics)
                t_plain, t_ours = timed_pair(lambda: plain_loop(path, topics), ours, args.repeats)
                print(f"| {kind} | {fmt} | {n} | {n / t_plain:,.0f} | {n / t_ours:,.0f} | {t_plain / t_ours:.2f} |",
                      flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
