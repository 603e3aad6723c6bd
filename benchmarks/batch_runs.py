"""Shared by the batch benchmarks (adas_batch.py, indoor_batch.py): the same sequences as a serial loop in this
process, on a LocalCluster of 1 and of 2 single-threaded workers; a Markdown table of wall time (tasks only, and
with the cluster start), the pipelines' own CPU time and whether every run's outputs equal the serial run's,
then the speed-up 1 -> 2 workers and the overhead of Dask (1 worker) against the serial loop."""
from __future__ import annotations

import time
from pathlib import Path
from typing import Callable

from holoscene.pipelines.batch import run_batch


def compare_batch(pipeline: str, seqs: list[Path], cfg, tmp: Path, same: Callable[[Path, Path], bool]) -> dict:
    import cv2

    import holoscene

    holoscene.set_num_threads(1)  # the Dask workers are single-threaded processes: the serial loop is too
    cv2.setNumThreads(1)
    rows = []
    t0 = time.perf_counter()
    ref = run_batch(pipeline, seqs, tmp / "serial", cfg, serial=True, progress=False)
    rows.append(("serial loop (no Dask)", ref.wall_s, time.perf_counter() - t0, ref, tmp / "serial"))
    for n in (1, 2):
        t0 = time.perf_counter()
        r = run_batch(pipeline, seqs, tmp / f"dask{n}", cfg, workers=n, progress=False)
        rows.append((f"LocalCluster, {n} worker(s)", r.wall_s, time.perf_counter() - t0, r, tmp / f"dask{n}"))
    print("| run | tasks wall [s] | incl. cluster start [s] | pipelines' CPU [s] | identical to serial |\n"
          "|---|---:|---:|---:|---|")
    for name, wall, total, r, out in rows:
        assert not r.failed, r.failed
        cpu_s = sum(float(x["cpu_ms_per_frame"]) * int(x["frames"]) for x in r.rows) / 1000.0
        ok = all(same(out / p.name, tmp / "serial" / p.name) for p in seqs)
        print(f"| {name} | {wall:.2f} | {total:.2f} | {cpu_s:.2f} | {'yes' if ok else 'NO'} |")
    w_serial, w1, w2 = rows[0][1], rows[1][1], rows[2][1]
    print(f"\nSpeed-up 1 -> 2 workers: {w1 / w2:.2f}x; overhead of Dask (1 worker) against the serial loop: "
          f"{100 * (w1 / w_serial - 1):+.1f} %; 2 workers against the serial loop: {w_serial / w2:.2f}x")
    return {"serial": w_serial, "dask1": w1, "dask2": w2}
