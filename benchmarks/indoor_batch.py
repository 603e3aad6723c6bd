"""Batch indoor (issue 12): the speed-up of ``holoscene batch indoor`` with 2 Dask workers against 1 on 4 small
simulated indoor sequences, and the overhead of the Dask runs against the serial loop in this process (same
tasks, no Dask).

Sequences: ``holoscene sim indoor`` office, seeds 321-324, F frames each (640x480); the default indoor config
(scene graph + OctoMap + rooms + example queries). Serial loop / LocalCluster 1 worker / 2 workers, all
single-threaded, workers warmed up before timing; every run's graph.json, rooms.json, queries.json and scene.bt
are compared byte for byte with the serial run's.

Usage: PYTHONPATH=python python3 benchmarks/indoor_batch.py [--frames 20]
"""
from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path


from holoscene.pipelines.indoor import IndoorConfig  # noqa: E402
from holoscene.sim.indoor import generate_indoor  # noqa: E402
from batch_runs import compare_batch  # noqa: E402  (benchmarks/batch_runs.py)

FILES = ("graph.json", "rooms.json", "queries.json", "scene.bt")


def _same(a: Path, b: Path) -> bool:
    return all((a / f).read_bytes() == (b / f).read_bytes() for f in FILES)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=20)
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="indoor_batch_bench_"))
    seqs = []
    for seed in (321, 322, 323, 324):
        d = tmp / f"i{seed}"
        generate_indoor(d, ["office"], args.frames, seed=seed, progress=False)
        seqs.append(d)
    print(f"### Batch indoor: 4 sequences x {args.frames} frames (640x480), single-threaded workers\n")
    compare_batch("indoor", seqs, IndoorConfig(), tmp, _same)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
