"""ADAS pipeline and batch (issue 12): per-stage timing of ``holoscene adas`` on a default street sequence, and
the speed-up of ``holoscene batch adas`` with 2 Dask workers against 1 on 4 sequences, plus the overhead of
the Dask runs against the serial loop in this process (same tasks, no Dask).

1. Stages: ``holoscene sim street --frames F --seed 301`` (default 640x360 images), SGM with 128
   disparities; wall ms per frame of each stage, its share, and process CPU ms per frame (all threads).
2. Batch: 4 sequences (seeds 311-314, F2 frames each), serial loop / LocalCluster 1 worker / LocalCluster
   2 workers (single-threaded worker processes). Wall time of the tasks (cluster start-up excluded, given
   separately; the workers are warmed up, i.e. have imported the pipeline, before), speed-up 1 -> 2 workers, overhead = Dask 1 worker / serial - 1, and the sum of the
   pipelines' own CPU time; every run's per-frame outputs are compared byte for byte with the serial run.

Usage: PYTHONPATH=python python3 benchmarks/adas_batch.py [--frames 10] [--batch-frames 6] [--threads 2]
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path


import holoscene  # noqa: E402
from holoscene.pipelines.adas import STAGES, AdasConfig, run_adas  # noqa: E402
from batch_runs import compare_batch  # noqa: E402  (benchmarks/batch_runs.py)
from holoscene.sim.street import StreetConfig, generate_street  # noqa: E402


def _frames_equal(a: Path, b: Path) -> bool:
    fa, fb = sorted((a / "frames").iterdir()), sorted((b / "frames").iterdir())
    return [p.name for p in fa] == [p.name for p in fb] and all(x.read_bytes() == y.read_bytes() for x, y in zip(fa, fb))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=10)
    ap.add_argument("--batch-frames", type=int, default=6)
    ap.add_argument("--threads", type=int, default=2, help="holoscene threads in the stage run")
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="adas_bench_"))
    seq = tmp / "s301"
    generate_street(seq, StreetConfig(frames=args.frames, seed=301), progress=False)
    holoscene.set_num_threads(args.threads)
    s = run_adas(seq, tmp / "o301", AdasConfig(), progress=False)
    print(f"### Stages: 640x360, {s['max_disparity']} disparities, {s['frames']} frames, {args.threads} threads\n")
    print("| stage | wall ms/frame | share [%] | CPU ms/frame |\n|---|---:|---:|---:|")
    for st in STAGES:
        t = s["timing"][st]
        print(f"| {st} | {t['ms_per_frame']:.1f} | {100 * t['share']:.1f} | {t['cpu_ms_per_frame']:.1f} |")
    excl = s["ms_per_frame"] - s["timing"]["regions"]["ms_per_frame"] - s["timing"]["output"]["ms_per_frame"]
    print(f"| **total** | **{s['ms_per_frame']:.1f}** | 100 | {s['cpu_ms_per_frame']:.1f} |\n")
    print(f"{1000.0 / s['ms_per_frame']:.2f} frames/s overall; {1000.0 / excl:.2f} frames/s without the simulated "
          f"region detector and the file output. Metrics: {json.dumps(s['metrics'].get('grid'))}, mean AP raw "
          f"{s['metrics']['detection'].get('mean_ap_raw')} -> final {s['metrics']['detection'].get('mean_ap_final')}\n")

    seqs = []
    for seed in (311, 312, 313, 314):
        d = tmp / f"b{seed}"
        generate_street(d, StreetConfig(frames=args.batch_frames, seed=seed), progress=False)
        seqs.append(d)
    print(f"### Batch: 4 sequences x {args.batch_frames} frames (640x360), single-threaded workers\n")
    compare_batch("adas", seqs, AdasConfig(), tmp, _frames_equal)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
