"""``holoscene demo``: the main job on built-in data, one HTML report of everything.

Stages (each announced on stderr): the Middlebury stereo demo (:mod:`.stereo_demo`), a street sequence
rendered by the simulator -> the ADAS pipeline (:func:`.adas.run_adas`) -> its evaluation, an indoor sequence
rendered by the simulator -> the indoor pipeline (:func:`.indoor.run_indoor`, with its example queries) -> its
evaluation (:mod:`.demo_eval`), then ``report.html`` (:mod:`.demo_report`).

``OUT`` holds ``report.html`` (self-contained), ``metrics.json`` (every number of the report),
``demo_config.yaml`` (the config used), ``stereo/`` (the stereo demo's files), ``street/sequence`` +
``street/adas`` and ``indoor/sequence`` + ``indoor/pipeline`` (simulated input and the pipelines' outputs),
all or nothing: built in a temporary folder beside ``OUT`` and moved into it at the end.
"""
from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

from ..config import Config, ConfigError, option
from .adas import AdasConfig
from .indoor import IndoorConfig
from .stereo_demo import StereoDemoConfig

__all__ = ["DemoConfig", "run_demo", "PARTS"]

PARTS = ("stereo", "street", "indoor")  #: the parts of the demo, in the order they run


@dataclass
class DemoConfig(Config):
    """Settings of ``holoscene demo`` (defaults: the full demo, a few minutes on 2 cores)."""

    parts: list[str] = option(default_factory=lambda: list(PARTS), doc="parts to run: stereo, street, indoor")
    street_frames: int = option(20, ge=2, le=10000, doc="frames of the simulated street sequence")
    street_width: int = option(640, ge=64, le=4096, doc="street image width (px)")
    street_height: int = option(360, ge=48, le=4096, doc="street image height (px)")
    street_seed: int = option(0, doc="seed of the street simulator")
    indoor_frames: int = option(60, ge=2, le=10000, doc="frames of the simulated indoor sequence")
    indoor_width: int = option(640, ge=64, le=4096, doc="indoor image width (px; intrinsics scale with it)")
    indoor_height: int = option(480, ge=48, le=4096, doc="indoor image height (px)")
    indoor_rooms: list[str] = option(default_factory=lambda: ["office", "conference_room"],
                                     doc="scene types of the simulated indoor rooms")
    indoor_seed: int = option(0, doc="seed of the indoor simulator")
    shown_frames: int = option(3, ge=1, le=100, doc="frames of each sequence shown in the report")
    stereo: StereoDemoConfig = field(default_factory=StereoDemoConfig)
    adas: AdasConfig = field(default_factory=AdasConfig)
    indoor: IndoorConfig = field(default_factory=IndoorConfig)

    def check(self) -> None:
        bad = [p for p in self.parts if p not in PARTS]
        if bad or not self.parts:
            raise ConfigError("parts", f"must be a non-empty subset of {list(PARTS)}, got {self.parts!r}")
        try:  # the simulators' own checks (e.g. the room types), before any part runs
            _indoor_sim_config(self)
        except ConfigError as exc:
            raise ConfigError("indoor_rooms" if exc.key == "rooms" else f"indoor ({exc.key})", exc.reason) from None


class _Stages:
    """``[demo k/n] what`` on ``stream`` as each stage starts; the wall time of each stage."""

    def __init__(self, names: list[str], stream: TextIO | None) -> None:
        self.n, self.k, self.stream = len(names), 0, stream
        self.wall: dict[str, float] = {}

    def run(self, key: str, text: str, fn, *args, **kw):
        self.k += 1
        if self.stream is not None:
            print(f"[demo {self.k}/{self.n}] {text}", file=self.stream, flush=True)
        t0 = time.perf_counter()
        out = fn(*args, **kw)
        self.wall[key] = time.perf_counter() - t0
        return out


def _street_config(cfg: DemoConfig):
    from ..sim.street.config import StreetConfig

    return StreetConfig().updated({"frames": cfg.street_frames, "seed": cfg.street_seed,
                                   "camera.width": cfg.street_width, "camera.height": cfg.street_height})


def _indoor_sim_config(cfg: DemoConfig):
    from ..sim.indoor.config import IndoorConfig as IndoorSimConfig

    s = cfg.indoor_width / 640.0  # the simulator's default camera is 640x480, f = 525 px
    return IndoorSimConfig().updated({"frames": cfg.indoor_frames, "seed": cfg.indoor_seed,
                                      "rooms": list(cfg.indoor_rooms), "width": cfg.indoor_width,
                                      "height": cfg.indoor_height, "fx": 525.0 * s, "fy": 525.0 * s,
                                      "cx": (cfg.indoor_width - 1) / 2.0, "cy": (cfg.indoor_height - 1) / 2.0})


def _stages(parts: list[str]) -> list[str]:
    names = {"stereo": ["stereo"], "street": ["sim street", "adas", "street eval"],
             "indoor": ["sim indoor", "indoor", "indoor eval"]}
    return [s for p in PARTS if p in parts for s in names[p]] + ["report"]


def run_demo(out_dir: str | os.PathLike, config: DemoConfig | None = None, *, progress: bool = False,
             log: TextIO | None = None) -> dict:
    """Run the demo into ``out_dir`` (created if missing); returns the metrics (also ``metrics.json``) with
    ``report`` = the report's path. ``progress``: the pipelines' own progress bars; ``log``: where the stage
    lines go (None, the default for library use: nowhere; the CLI passes stderr)."""
    from ..io.atomic import atomic_directory, atomic_write_bytes
    from .demo_eval import dump_json
    from .demo_report import build_report

    if config is not None and not isinstance(config, DemoConfig):
        raise ValueError(f"config must be a DemoConfig, got {type(config).__name__}")
    cfg = (config or DemoConfig()).validate()
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise OSError(f"--out: {str(out)!r} exists and is not a directory")
    st = _Stages(_stages(cfg.parts), log)
    t_start = time.perf_counter()
    with atomic_directory(out) as tmp:  # all or nothing: built beside out, moved into it at the end
        res: dict[str, Any] = {"config": cfg, "out": tmp}
        if "stereo" in cfg.parts:
            from .stereo_demo import run_stereo_demo

            res["stereo"] = st.run("stereo", "stereo: SGM and OpenCV SGBM on the Middlebury Motorcycle pair",
                                   run_stereo_demo, tmp / "stereo", cfg.stereo, progress=progress)
        if "street" in cfg.parts:
            res["street"] = _street(cfg, tmp / "street", out / "street", st, progress)
        if "indoor" in cfg.parts:
            res["indoor"] = _indoor(cfg, tmp / "indoor", out / "indoor", st, progress)
        metrics = st.run("report", "report: figures, tables and report.html", _report, res, st, build_report)
        html = metrics.pop("_html")
        metrics["wall_s"] = {k: round(v, 3) for k, v in st.wall.items()}
        metrics["wall_s"]["total"] = round(time.perf_counter() - t_start, 3)
        dump_json(tmp / "metrics.json", metrics)
        cfg.dump(tmp / "demo_config.yaml")
        atomic_write_bytes(tmp / "report.html", html.encode("utf-8"))
    metrics["report"] = str(out / "report.html")
    return metrics


def _report(res: dict, st: _Stages, build_report) -> dict:
    html, metrics = build_report(res, st.wall)
    return {**metrics, "_html": html}


def _street(cfg: DemoConfig, base: Path, final: Path, st: _Stages, progress: bool) -> dict:
    """The street part into ``base`` (a temporary folder that becomes ``final``: the summary names that)."""
    from ..sim.street import generate_street
    from .adas import run_adas
    from .demo_eval import street_detection_curves, street_disparity, street_tracking

    seq, adas_dir = base / "sequence", base / "adas"
    st.run("sim street", f"simulator: street sequence, {cfg.street_frames} frames of {cfg.street_width}x"
           f"{cfg.street_height} (seed {cfg.street_seed})", generate_street, seq, _street_config(cfg),
           progress=progress)
    summary = st.run("adas", "ADAS pipeline: SGM, ground, stixels, grids, ICP, fusion, detection, context, "
                     "tracking", run_adas, seq, adas_dir, cfg.adas, progress=progress,
                     sequence_label=str(final / "sequence"))
    names = [f["frame"] for f in summary["per_frame"]]

    def evaluate():
        mid = names[len(names) // 2]
        disp, gt, dm = street_disparity(seq, mid, cfg.adas.sgm)
        curves = street_detection_curves(seq, adas_dir, names, cfg.adas.iou)
        tracking = street_tracking(seq, adas_dir, names) if cfg.adas.track else None
        return {"disparity": disp, "disparity_gt": gt, "disparity_frame": mid, "disparity_metrics": dm,
                "curves": curves, "tracking": tracking}

    ev = st.run("street eval", "street evaluation: disparity against disp_gt, precision/recall curves, tracks",
                evaluate)
    return {"sequence": seq, "dir": adas_dir, "summary": summary, "frames": names, **ev}


def _indoor(cfg: DemoConfig, base: Path, final: Path, st: _Stages, progress: bool) -> dict:
    """The indoor part into ``base`` (a temporary folder that becomes ``final``: the summary names that)."""
    from ..sim.indoor import generate_indoor_sequence
    from .demo_eval import indoor_graph_metrics, query_truth, read_stamps
    from .indoor import run_indoor

    seq, pipe_dir = base / "sequence", base / "pipeline"
    st.run("sim indoor", f"simulator: indoor sequence, {cfg.indoor_frames} frames of {cfg.indoor_width}x"
           f"{cfg.indoor_height}, rooms {', '.join(cfg.indoor_rooms)} (seed {cfg.indoor_seed})",
           generate_indoor_sequence, seq, _indoor_sim_config(cfg), progress=progress)
    result = st.run("indoor", "indoor pipeline: 3D boxes, scene graph, rooms, OctoMap, example queries",
                    run_indoor, seq, pipe_dir, cfg.indoor, progress=progress,
                    sequence_label=str(final / "sequence"))

    def evaluate():
        stamps = read_stamps(seq, cfg.indoor.scenegraph.max_frames)
        return {"graph_metrics": indoor_graph_metrics(seq, result.graph, stamps),
                "queries": query_truth(seq, result.graph, result.queries), "stamps": stamps}

    ev = st.run("indoor eval", "indoor evaluation: scene graph against gt_graph.json, query answers", evaluate)
    return {"sequence": seq, "dir": pipe_dir, "result": result, **ev}
