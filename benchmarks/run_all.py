"""Run every side-by-side benchmark in sequence (quiet machine recommended) and keep each one's output.

    python3 benchmarks/run_all.py [--only stereo_middlebury grid_vs_octomap ...]

Each benchmark prints its own table (holoscene beside the peer measured in the same run); the outputs are
also written to benchmarks/results/<name>.txt. BENCHMARKS.md quotes them with the commands used. A benchmark
whose optional peer is missing (laser_map_vs_mrpt without Debian's mrpt-apps) exits with status 3 and is
reported as skipped, not failed.
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
BENCHMARKS = ["stereo_middlebury", "stereo_scaling", "stereo_sim_street", "grid_vs_octomap", "icp_vs_small_gicp",
              "laser_map_vs_mrpt", "apriltag_indoor", "sim_raycast", "rosbag_read", "context_nbp", "scenegraph_priors",
              "indoor_context", "pipeline_speed"]
PEER_MISSING = 3  # exit status of a benchmark whose optional peer is not installed (e.g. mrpt-apps): skipped


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="+", choices=BENCHMARKS, default=BENCHMARKS)
    args = parser.parse_args()
    out_dir = HERE / "results"
    out_dir.mkdir(exist_ok=True)
    failed = []
    for name in args.only:
        print(f"== {name}", flush=True)
        start = time.perf_counter()
        proc = subprocess.run([sys.executable, str(HERE / f"{name}.py")], capture_output=True, text=True)
        (out_dir / f"{name}.txt").write_text(proc.stdout + proc.stderr)
        print(proc.stdout, end="")
        if proc.returncode == PEER_MISSING:
            print(f"skipped: {proc.stderr.strip()}", flush=True)
        elif proc.returncode != 0:
            print(proc.stderr, end="", file=sys.stderr)
            failed.append(name)
        print(f"-- {name}: exit {proc.returncode} in {time.perf_counter() - start:.1f} s", flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
