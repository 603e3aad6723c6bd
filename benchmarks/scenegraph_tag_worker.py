"""AprilTag doors on a worker thread vs in the frame loop (issue 11's speed target for the scene graph).

    python3 benchmarks/scenegraph_tag_worker.py SEQ [--repeats 2] [--frames N]

SEQ: ``holoscene sim indoor --seed 103 --rooms kitchen,office,living_room --out SEQ`` (any sequence with a
tag_map.json). Runs :func:`holoscene.pipelines.scenegraph_indoor.run_scenegraph` (GT poses, all variants)
alternately with ``tags.background`` off and on, in one process, and prints per run ms_per_frame (the scene graph
stages, images decoded, no object detector), ms_per_frame_tags, wall and CPU seconds of the run, the load average,
and whether every variant's graph JSON equals the serial run's.
"""
from __future__ import annotations

import argparse
import logging
import os
import time

from holoscene.pipelines.scenegraph_indoor import VARIANTS, SceneGraphConfig, run_scenegraph


def one_run(seq: str, background: bool, frames: int | None) -> tuple[dict, dict[str, str]]:
    cfg = SceneGraphConfig(max_frames=frames).updated({"tags.background": background})
    w0, c0 = time.perf_counter(), time.process_time()
    res = run_scenegraph(seq, cfg, variants=VARIANTS, progress=False)
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    row = {"background": background, "frames": res.frames, "ms_per_frame": round(res.ms_per_frame, 2),
           "ms_per_frame_tags": round(res.ms_per_frame_tags, 2), "wall_s": round(wall, 2), "cpu_s": round(cpu, 2),
           "load1": round(os.getloadavg()[0], 2)}
    return row, {k: g.to_json() for k, g in res.graphs.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("seq")
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--frames", type=int, default=None)
    a = ap.parse_args()
    logging.getLogger("holoscene").setLevel(logging.ERROR)  # the per-box warnings
    ref = None
    for _ in range(a.repeats):
        for bg in (False, True):
            row, graphs = one_run(a.seq, bg, a.frames)
            ref = ref or graphs
            row["same_json_as_serial"] = graphs == ref
            print(row, flush=True)


if __name__ == "__main__":
    main()
