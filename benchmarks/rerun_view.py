"""Cost of the live view (``--rerun FILE.rrd``): wall and CPU ms per frame spent in the observer calls of
:class:`holoscene.viz.rerun_log.RerunLog` (outside the pipelines' timed stages), and the recording's size per
frame, for ``holoscene adas`` (street, seed 331, 640x360) and ``holoscene indoor`` (office, seed 332, 640x480).

Usage: PYTHONPATH=python python3 benchmarks/rerun_view.py [--frames 10]
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path


from holoscene.pipelines.adas import run_adas  # noqa: E402
from holoscene.pipelines.indoor import run_indoor  # noqa: E402
from holoscene.sim.indoor import generate_indoor  # noqa: E402
from holoscene.sim.street import StreetConfig, generate_street  # noqa: E402
from holoscene.viz.rerun_log import RerunLog  # noqa: E402


class _Timed(RerunLog):
    """RerunLog that adds up the wall / CPU time of its calls."""

    wall = cpu = 0.0

    def _timed(self, fn, *a):
        w, c = time.perf_counter(), time.process_time()
        fn(*a)
        self.wall += time.perf_counter() - w
        self.cpu += time.process_time() - c

    def adas_frame(self, *a):
        self._timed(super().adas_frame, *a)

    def indoor_frame(self, *a):
        self._timed(super().indoor_frame, *a)

    def scene_graph(self, *a):
        self._timed(super().scene_graph, *a)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=10)
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="rerun_bench_"))
    generate_street(tmp / "s", StreetConfig(frames=args.frames, seed=331), progress=False)
    generate_indoor(tmp / "i", ["office"], args.frames, seed=332, progress=False)
    print("| pipeline | frames | pipeline wall ms/frame | view wall ms/frame | view CPU ms/frame | .rrd kB/frame |\n"
          "|---|---:|---:|---:|---:|---:|")
    for name, run in (("adas", lambda v: run_adas(tmp / "s", tmp / "so", progress=False, observer=v)["ms_per_frame"]),
                      ("indoor", lambda v: 1000 * run_indoor(tmp / "i", tmp / "io", progress=False,
                                                             observer=v).summary["total_s"] / args.frames)):
        view = _Timed(tmp / f"{name}.rrd")
        with view:
            ms = run(view)
        kb = (tmp / f"{name}.rrd").stat().st_size / 1024 / args.frames
        print(f"| {name} | {args.frames} | {ms:.1f} | {1000 * view.wall / args.frames:.1f} | "
              f"{1000 * view.cpu / args.frames:.1f} | {kb:.0f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
