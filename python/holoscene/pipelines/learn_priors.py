"""``holoscene learn-priors``: S-AOG scene priors from labelled scenes, scene-graph files (one scene per room)
and/or simulator worlds (the indoor simulator's ground truth, built without rendering)."""
from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np

from ..config import Config, ConfigError, option
from ..io.atomic import atomic_files
from ..io.jsonfile import read_json
from ..scenegraph.model import SCENE_TYPES
from ..scenegraph.priors import PriorsConfig, ScenePriors, learn_priors
from ..scenegraph.scenes import SCENES_FORMAT, LabelledScene, read_scenes, scenes_from_graph, write_scenes
from ..scenegraph.serialization import FORMAT as GRAPH_FORMAT, read_scene_graph
from ..scenegraph.visual_genome import import_visual_genome

__all__ = ["LearnPriorsConfig", "sim_world_rooms", "simulated_scenes", "read_any_scenes", "read_visual_genome_dir",
           "run_learn_priors"]


@dataclass
class LearnPriorsConfig(Config):
    """Settings of ``holoscene learn-priors``: how counts become priors, extra simulator scenes."""
    priors: PriorsConfig = option(default_factory=PriorsConfig, doc="how counts become probabilities")
    sim_seeds: Optional[tuple[int, int]] = option(None, doc="simulator worlds of seeds [first, end) as extra scenes")
    sim_rooms: int = option(3, ge=1, le=len(SCENE_TYPES), doc="rooms per simulator world (distinct scene types)")

    def check(self) -> None:
        if self.sim_seeds is not None and self.sim_seeds[1] <= self.sim_seeds[0]:
            raise ConfigError("sim_seeds", f"end must be > first, got {list(self.sim_seeds)}")


def sim_world_rooms(seed: int, rooms: int = 3) -> list[str]:
    """Scene types of simulator world ``seed``: ``rooms`` distinct types drawn uniformly (seeded)."""
    rng = np.random.default_rng([seed, 11])
    return [SCENE_TYPES[i] for i in rng.choice(len(SCENE_TYPES), size=rooms, replace=False)]


def simulated_scenes(seeds, rooms: int = 3) -> list[LabelledScene]:
    """One labelled scene per room of the indoor simulator's world of each seed (its GT graph)."""
    from ..sim.indoor import build_world  # test-data generator, imported only here

    out = []
    for seed in seeds:
        graph = build_world(sim_world_rooms(int(seed), rooms), int(seed)).to_scene_graph()
        out.extend(scenes_from_graph(graph, prefix=f"sim{int(seed)}/"))
    return out


def read_any_scenes(path: str | os.PathLike) -> list[LabelledScene]:
    """Labelled scenes from a labelled-scenes file, a scene-graph file, or a directory holding
    ``gt_graph.json`` (a simulated sequence)."""
    p = Path(path)
    if p.is_dir():
        if not (p / "gt_graph.json").is_file():
            raise OSError(f"{path}: a directory must hold gt_graph.json (a simulated sequence)")
        p = p / "gt_graph.json"
    doc = read_json(p, "labelled scenes or scene graph")
    if not isinstance(doc, dict):
        raise ValueError(f"{p}: expected a JSON object with a 'format'")
    fmt = doc.get("format")
    if fmt == SCENES_FORMAT:
        return read_scenes(p)
    if fmt == GRAPH_FORMAT:
        return scenes_from_graph(read_scene_graph(p), prefix=f"{p}:")
    raise ValueError(f"{p}: format {fmt!r} is neither {SCENES_FORMAT!r} nor {GRAPH_FORMAT!r}")


def read_visual_genome_dir(directory: str | os.PathLike) -> tuple[list[LabelledScene], dict]:
    """Scenes from a directory in Visual Genome's layout: ``objects.json`` and ``relationships.json``, optional
    ``attributes.json`` and ``scene_types.json`` (image id -> scene type; else scene types are inferred)."""
    d = Path(directory)
    for name in ("objects.json", "relationships.json"):
        if not (d / name).is_file():
            raise OSError(f"--visual-genome {directory}: missing {name}")
    types = None
    if (d / "scene_types.json").is_file():
        with open(d / "scene_types.json", encoding="utf-8") as f:
            types = json.load(f)
        if not isinstance(types, dict):
            raise ValueError(f"{d / 'scene_types.json'}: expected an object image id -> scene type")
    attrs = d / "attributes.json"
    return import_visual_genome(d / "objects.json", d / "relationships.json", attrs if attrs.is_file() else None,
                                types)


def run_learn_priors(inputs: list[str], out: str | os.PathLike, config: LearnPriorsConfig | None = None,
                     scenes_out: str | os.PathLike | None = None,
                     visual_genome: list[str] = ()) -> ScenePriors:
    """Learn priors from ``inputs`` and ``visual_genome`` directories (+ the configured simulator worlds), write
    them to ``out`` and the config beside it (``<out stem>_config.yaml``); ``scenes_out`` also writes the
    labelled scenes used."""
    cfg = (config or LearnPriorsConfig()).validate()
    scenes: list[LabelledScene] = []
    for path in inputs:
        scenes.extend(read_any_scenes(path))
    source: dict = {"inputs": [str(p) for p in inputs]}
    for d in visual_genome:
        vg, summary = read_visual_genome_dir(d)
        scenes.extend(vg)
        source.setdefault("visual_genome", {})[str(d)] = summary
    if cfg.sim_seeds is not None:
        scenes.extend(simulated_scenes(range(*cfg.sim_seeds), cfg.sim_rooms))
        source.update(sim_seeds=list(cfg.sim_seeds), sim_rooms=cfg.sim_rooms)
    if not scenes:
        raise ValueError("scenes: no labelled scenes given (pass files, --visual-genome or --sim-seeds)")
    source["scenes"] = len(scenes)
    priors = learn_priors(scenes, cfg.priors, source)
    out = Path(out)
    # the priors and their config both or neither, with the scenes too when they share the folder (else the
    # scenes file is written, atomically on its own, after them)
    together = scenes_out is not None and Path(scenes_out).resolve().parent == out.resolve().parent
    targets = [out, out.with_name(out.stem + "_config.yaml")] + ([Path(scenes_out)] if together else [])
    with atomic_files(*targets) as tmps:
        priors.save(tmps[0])
        cfg.dump(tmps[1])
        if together:
            write_scenes(tmps[2], scenes, source)
    if scenes_out is not None and not together:
        write_scenes(scenes_out, scenes, source)
    return priors
