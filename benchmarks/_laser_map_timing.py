"""Shared by the benchmarks that time holoscene's laser-map pipeline (icp_vs_small_gicp, laser_map_vs_mrpt)."""
from __future__ import annotations

import time

from holoscene.io.carmen import CarmenLog
from holoscene.pipelines.laser_map import LaserMapConfig, LaserMapResult, run_laser_map


def timed_laser_map(log: CarmenLog, config: LaserMapConfig | None = None) -> tuple[LaserMapResult, float, float]:
    """One laser-map run on an already read log, nothing written: (result, wall s, process CPU s) of the whole
    call. ``result.ms_per_scan`` is the pipeline's own wall time of odometry + grid insertion; the whole call also
    sizes the grid and builds the result."""
    w, c = time.perf_counter(), time.process_time()
    r = run_laser_map(log, None, config or LaserMapConfig(), progress=False)
    return r, time.perf_counter() - w, time.process_time() - c
