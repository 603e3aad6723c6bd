"""Indoor pipeline (``holoscene indoor SEQ_DIR --out OUT``): an RGB-D sequence to a queryable 3D scene.

Stages (each timed in ``summary.json``):

0. ``detector`` (only with ``detector.model``, ``--model M.onnx``): an ONNX YOLO detector on every colour frame
   replaces the sequence's ``detections/`` (:mod:`.indoor_detector`).
1. ``tags`` (only with ``tags=True``): the real AprilTag detector (:mod:`.indoor_tags`) on every frame; a tag
   whose centre lies in a detection's box gives that detection (the smallest such) its ``tag_id`` (the tag
   names the instance: extraction merges by it); a tag outside every box becomes a detection of category
   ``tag_category`` (default door: score 1, the tag's own pixel box) added to the frame's detections (the
   sequence's own ``detections/`` by default: on a ``holoscene sim indoor`` sequence, the simulated
   detector's; with ``tags`` a sequence without that folder runs on the tags alone).
   ``context`` (only with ``context=True``): every frame's detections re-weighted by the ADAS context NBP
   with a model learned from indoor labelled frames (:mod:`.indoor_context`; default the shipped
   ``context/models/indoor_context.json``).
2. ``scenegraph``: the full chain of :func:`.scenegraph_indoor.run_scenegraph` (3D boxes from depth,
   extraction, MAP parse graph, keyframe group filter, global merge, rooms) -> the global graph.
3. ``octomap``: an OctoMap (:class:`holoscene.grid.OctoMap3D`) from the depth frames at the poses the graph
   used, filled on a worker thread from the frames the scene graph reads while it runs
   (:class:`holoscene.grid.depth_octomap.DepthOctoMapper`; the stage's time is what is left after the scene
   graph, ``summary.json``'s ``octomap.insert_s`` the worker's whole insertion time). For speed only every
   ``pixel_step``-th pixel of every ``pixel_step``-th row is inserted (default 8: 1/64 of the pixels, 4800
   rays per 640x480 frame), and only depths up to ``max_range`` metres; at 5 cm voxels and indoor ranges
   neighbouring rays of a 640-px frame are < 1 voxel apart at 1 m, so the subsampled map still closes
   surfaces within a few voxels.
4. ``rooms`` / ``queries``: per-room summaries and the answers to the queries (default: a few example queries
   built from the graph's own relations, categories and rooms, see :func:`example_queries`).

Output (all-or-nothing: written into a temporary folder moved into ``OUT`` at the end):
``graph.json`` (holoscene.scene_graph v1), ``scene.bt`` (octovis-compatible), ``rooms.json``,
``queries.json``, ``summary.json`` (frames, counts, skipped input, per-stage seconds and ms per frame) and
``indoor_config.yaml`` (the config used).
"""
from __future__ import annotations

import json
import os
import sys
import tempfile
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..config import Config, option
from ..grid.depth_octomap import DepthOctoMapper
from ..grid.octomap3d import OctoMap3D, OctoMapConfig
from ..io.atomic import atomic_directory
from ..io.tum_rgbd import read_tum_rgbd
from ..scenegraph.model import SceneGraph
from ..scenegraph.query import query_graph
from .indoor_context import context_stage
from .indoor_detector import IndoorDetectorConfig, detector_stage
from .scenegraph_indoor import SceneGraphConfig, SceneGraphRun, _read_depth, run_scenegraph

__all__ = ["IndoorConfig", "IndoorResult", "run_indoor", "example_queries", "room_summaries"]


@dataclass
class IndoorConfig(Config):
    """Everything ``holoscene indoor`` does (written beside its outputs as ``indoor_config.yaml``)."""

    scenegraph: SceneGraphConfig = field(default_factory=SceneGraphConfig)
    tags: bool = option(False, doc="add AprilTag detections from the real detector (libapriltag)")
    tag_category: str = option("door", doc="category of a tagged object the detector missed")
    octomap_resolution: float = option(0.05, gt=0, doc="OctoMap voxel size (m)")
    pixel_step: int = option(8, ge=1, doc="OctoMap: insert every N-th pixel of every N-th row")
    max_range: float = option(4.0, gt=0, doc="OctoMap: depths beyond this (m) are not inserted")
    octomap: OctoMapConfig = field(default_factory=OctoMapConfig)
    detector: IndoorDetectorConfig = field(default_factory=IndoorDetectorConfig)
    context: bool = option(False, doc="re-weight the detections by the context NBP (pipelines/indoor_context.py)")
    context_model: str | None = option(None, doc="context model JSON (null: the shipped indoor model)")
    context_seed: int = option(0, doc="seed of the context NBP (frame k uses seed + k)")
    context_raise: bool = option(False, doc="let the context raise scores too (default: it only lowers them)")


@dataclass
class IndoorResult:
    """What the indoor pipeline built: the global scene graph, the OctoMap, room summaries, query answers."""
    graph: SceneGraph
    octomap: OctoMap3D
    rooms: list[dict]
    queries: list[dict]
    summary: dict
    out_dir: Path | None
    run: SceneGraphRun | None = None  #: the scene-graph run behind ``graph`` (poses, stamps, pose source)


def _progress(it, total: int, desc: str, enabled: bool):
    if not enabled:
        return it
    from tqdm import tqdm

    return tqdm(it, total=total, desc=desc, unit="frame", file=sys.stderr, leave=False)


def _tag_detections(seq_dir: Path, det_dir: Path, out_dir: Path, category: str) -> int:
    """Detections of ``det_dir`` plus one per AprilTag found by the real detector, written to ``out_dir``."""
    from ..detect.detection import Detection, read_detections, write_detections
    from .indoor_tags import run_indoor_tags

    tags = run_indoor_tags(seq_dir, out_dir / "_tags")
    n = 0
    for name, dets in zip(tags.timestamps, tags.detections):
        p = det_dir / f"{name}.json"
        own = read_detections(p) if p.is_file() else []
        for d in dets:
            c = np.asarray(d.corners, dtype=float)
            (u0, v0), (u1, v1) = c.min(axis=0), c.max(axis=0)
            cu, cv = (u0 + u1) / 2, (v0 + v1) / 2
            inside = [o for o in own if o.tag_id is None and o.box[0] <= cu <= o.box[2] and o.box[1] <= cv <= o.box[3]]
            if inside:  # the tag names the instance of the (smallest) detection it is on
                min(inside, key=lambda o: o.width * o.height).tag_id = int(d.id)
            else:  # a tag on an object the detector missed (doors): an observation of tag_category
                own.append(Detection(category, 1.0, (float(u0), float(v0), float(u1), float(v1)),
                                     source="apriltag", tag_id=int(d.id)))
            n += 1
        write_detections(out_dir / f"{name}.json", own)
    return n


def _mapper(seq_dir: Path, cfg: IndoorConfig, background: bool) -> DepthOctoMapper:
    intr = read_tum_rgbd(seq_dir).intrinsics
    return DepthOctoMapper(intr.K, intr.width, intr.height, cfg.octomap_resolution, cfg.pixel_step, cfg.max_range,
                           cfg.octomap, background=background)


def build_octomap(seq_dir: Path, stamps: list[str], poses: np.ndarray, cfg: IndoorConfig,
                  progress: bool = True) -> OctoMap3D:
    """OctoMap of the depth frames ``stamps`` (rgb names) seen from ``poses`` (T_world_cam, optical frame)."""
    seq = read_tum_rgbd(seq_dir)
    by_name = {f.rgb_path.stem: f for f in seq.frames}
    m = _mapper(seq_dir, cfg, background=False)
    for name, T in _progress(zip(stamps, poses), len(stamps), "octomap", progress):
        m.add(_read_depth(by_name[name].depth_path, cfg.scenegraph.depth_unit, seq.intrinsics.depth_factor), T)
    return m.finish()


def room_summaries(graph: SceneGraph) -> list[dict]:
    """Per room: scene type, object counts by category, centre (room box centre, else mean object centre)."""
    out = []
    rooms = list(graph.rooms.values()) + ([None] if any(o.room is None for o in graph.objects.values()) else [])
    for r in rooms:
        rid = r.id if r is not None else None
        objs = [o for o in graph.objects.values() if o.room == rid]
        if r is not None and r.box is not None:
            centre = list(r.box.center)
        elif objs:
            centre = np.mean([o.box.center for o in objs], axis=0).tolist()
        else:
            centre = None
        out.append({"id": rid, "scene_type": r.scene_type if r is not None else None,
                    "objects": len(objs), "categories": dict(sorted(Counter(o.category for o in objs).items())),
                    "center": [round(float(c), 3) for c in centre] if centre is not None else None})
    return out


_WORD_OF = {"support": "on", "adjacency": "next to"}


def example_queries(graph: SceneGraph, n: int = 4) -> list[str]:
    """A few queries the graph can answer: one per relation kind it holds, its commonest category in its room,
    and a room."""
    qs: list[str] = []
    cat = lambda i: graph.objects[i].category.replace("_", " ")
    for kind, word in _WORD_OF.items():
        rel = next((r for r in graph.relations if r.type == kind and r.source in graph.objects
                    and r.target in graph.objects), None)
        if rel is not None:
            qs.append(f"the {cat(rel.source)} {word} the {cat(rel.target)}")
    counts = Counter(o.category for o in graph.objects.values())
    for c, _ in counts.most_common():
        o = next(o for o in graph.objects.values() if o.category == c)
        if o.room in graph.rooms:
            qs.append(f"the {c.replace('_', ' ')} in the {graph.rooms[o.room].scene_type.replace('_', ' ')}")
            break
    if graph.rooms:
        qs.append(f"go to the {next(iter(graph.rooms.values())).scene_type.replace('_', ' ')}")
    return list(dict.fromkeys(qs))[:n]


def _answer(graph: SceneGraph, text: str) -> dict:
    try:
        res = query_graph(graph, text)
    except ValueError as e:  # an unknown word: reported, not fatal for the other queries
        return {"query": text, "found": False, "error": str(e)}
    return {"query": text, **res.to_dict()}


def _dump(path: Path, obj) -> None:
    path.write_text(json.dumps(obj, indent=1) + "\n", encoding="utf-8")


def run_indoor(sequence: str | os.PathLike, out_dir: str | os.PathLike | None, config: IndoorConfig | None = None,
               *, queries: list[str] | None = None, detections_dir: str | os.PathLike | None = None,
               priors_path: str | None = None, progress: bool = True, observer=None,
               sequence_label: str | None = None) -> IndoorResult:
    """Run the indoor pipeline on the TUM RGB-D folder ``sequence`` (layout of outputs in the module docstring;
    ``out_dir`` None writes nothing). ``observer`` (e.g. :class:`holoscene.viz.rerun_log.RerunLog`) gets every
    frame (``observer.indoor_frame``) and the final graph, rooms and OctoMap (``observer.scene_graph``).
    ``sequence_label``: the sequence's path in ``summary.json`` (default: ``sequence``), for a caller that builds
    the input in a temporary folder."""
    if config is not None and not isinstance(config, IndoorConfig):
        raise ValueError(f"config must be an IndoorConfig, got {type(config).__name__}")
    cfg = (config or IndoorConfig()).validate()
    seq_dir = Path(sequence)
    if not seq_dir.is_dir():
        raise OSError(f"SEQ_DIR: {str(seq_dir)!r} is not a directory (a TUM RGB-D folder or a ROS bag is needed)")
    if queries is not None:
        for q in queries:
            if not isinstance(q, str) or not q.strip():
                raise ValueError(f"--query: expected a non-empty phrase, got {q!r}")
    if cfg.detector.model and detections_dir is not None:
        raise ValueError("--model and --detections: give one detection source")
    det_dir = Path(detections_dir) if detections_dir is not None else seq_dir / "detections"
    if not det_dir.is_dir() and (detections_dir is not None or not (cfg.tags or cfg.detector.model)):
        raise OSError(f"detections: directory {str(det_dir)!r} does not exist (give --detections DIR or --tags)")
    _mapper(seq_dir, cfg, background=False)  # K, pixel_step, max_range and the OctoMap budget: before any work
    timing: dict[str, float] = {}
    n_tags = ctx = onnx = None
    with tempfile.TemporaryDirectory(prefix="holoscene-indoor-") as scratch:
        if cfg.detector.model:
            det_dir, timing["detector"], onnx = detector_stage(
                seq_dir, Path(scratch), cfg.detector, cfg.scenegraph.max_frames,
                lambda fs: _progress(fs, len(fs), "detector", progress))
        if cfg.tags:
            t0 = time.perf_counter()
            n_tags = _tag_detections(seq_dir, det_dir, Path(scratch), cfg.tag_category)
            det_dir = Path(scratch)
            timing["tags"] = time.perf_counter() - t0
        if cfg.context:
            det_dir, timing["context"], ctx = context_stage(seq_dir, det_dir, Path(scratch), cfg.context_model,
                                                            cfg.context_seed, cfg.scenegraph.max_frames,
                                                            cfg.context_raise)
        t0 = time.perf_counter()
        mapper = _mapper(seq_dir, cfg, background=True)  # fed the scene graph's depth frames, on a worker thread

        def on_frame(index, timestamp, rgb, depth, K, T, dets):
            mapper.add(depth, T)
            if observer is not None:
                observer.indoor_frame(index, timestamp, rgb, depth, K, T, dets)

        try:
            # With its own tag stage the tags are already in the detections: no second tag -> door step.
            sg_cfg = cfg.scenegraph.updated({"tags.enabled": False}) if cfg.tags else cfg.scenegraph
            res = run_scenegraph(seq_dir, sg_cfg, detections_dir=det_dir, priors_path=priors_path,
                                 progress=progress, on_frame=on_frame)
        finally:
            timing["scenegraph"] = time.perf_counter() - t0
            t0 = time.perf_counter()
            octo = mapper.finish()
            timing["octomap"] = time.perf_counter() - t0  # what the worker still had to do after the scene graph
    (variant, graph), = res.graphs.items()
    t0 = time.perf_counter()
    rooms = room_summaries(graph)
    timing["rooms"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    texts = list(queries) if queries else example_queries(graph)
    answers = [_answer(graph, q) for q in texts]
    timing["queries"] = time.perf_counter() - t0
    if observer is not None:
        observer.scene_graph(graph, rooms, octo.occupied_centers())
    total = sum(timing.values())
    summary = {"sequence": sequence_label or str(seq_dir), "variant": variant, **res.summary(), "apriltag_detections": n_tags,
               "detector": onnx, "context": ctx,
               "rooms": len(graph.rooms), "octomap": {"resolution": cfg.octomap_resolution,
                                                     "occupied_voxels": int(len(octo.occupied_centers())),
                                                     "pixel_step": cfg.pixel_step,
                                                     "insert_s": round(mapper.insert_s, 4)},
               "queries": len(answers), "queries_found": sum(bool(a.get("found")) for a in answers),
               "timing_s": {k: round(v, 4) for k, v in timing.items()}, "total_s": round(total, 4),
               "ms_per_frame_by_stage": {k: round(1000 * v / res.frames, 2) for k, v in timing.items()}}
    out = None
    if out_dir is not None:
        out = Path(out_dir)
        with atomic_directory(out) as tmp:
            graph.save(tmp / "graph.json")
            octo.write(tmp / "scene.bt")
            _dump(tmp / "rooms.json", rooms)
            _dump(tmp / "queries.json", answers)
            _dump(tmp / "summary.json", summary)
            cfg.dump(tmp / "indoor_config.yaml")
    return IndoorResult(graph, octo, rooms, answers, summary, out, res)
