"""One ``holoscene batch indoor`` task: the indoor pipeline on a sequence, and its row of the batch table.

Columns (:data:`INDOOR_COLUMNS`): status, frames, wall / CPU ms per frame of the whole pipeline (tags,
scene graph, OctoMap, rooms, queries; the task's process CPU time), ms per frame of the scene-graph and OctoMap
stages, objects / rooms / relations of the global graph, OctoMap occupied voxels, queries answered, and, on a
sequence with the simulator's ``gt_graph.json``, object and relation F1 against it
(:func:`holoscene.scenegraph.evaluate.evaluate_graph`, as ``holoscene eval scenegraph`` scores the ``full``
variant) and object F1 against the GT objects the detector saw (``object_f1_observed``). With poses from RGB-D
odometry the graph is first moved onto the GT world by the rigid alignment of the two trajectories.
"""
from __future__ import annotations

import time
from pathlib import Path

from .indoor import IndoorConfig

__all__ = ["INDOOR_COLUMNS", "run_indoor_one", "graph_metrics"]

INDOOR_COLUMNS = ["sequence", "status", "frames", "ms_per_frame", "cpu_ms_per_frame", "ms_scenegraph", "ms_octomap",
                  "objects", "rooms", "relations", "occupied_voxels", "queries_found", "object_f1", "relation_f1",
                  "object_f1_observed", "out", "error"]


def graph_metrics(seq_dir: Path, result) -> dict:
    """F1 scores of ``result`` (an :class:`~holoscene.pipelines.indoor.IndoorResult`) against the sequence's
    ``gt_graph.json`` ({} without one, or when odometry poses cannot be aligned with the GT trajectory)."""
    from ..io.tum_rgbd import read_tum_rgbd
    from ..scenegraph.evaluate import evaluate_graph
    from ..scenegraph.model import SceneGraph
    from .eval_scenegraph import align_graph, observed_objects, restrict_graph, rigid_alignment

    gt_path = seq_dir / "gt_graph.json"
    if not gt_path.is_file():
        return {}
    gt, graph, run = SceneGraph.load(gt_path), result.graph, result.run
    if run.pose_source != "groundtruth":
        gt_pos = {f.rgb_path.stem: f.T_world_cam[:3, 3] for f in read_tum_rgbd(seq_dir).frames
                  if f.T_world_cam is not None}
        pairs = [(T[:3, 3], gt_pos[s]) for T, s in zip(run.poses, run.stamps) if s in gt_pos]
        if len(pairs) < 3:
            return {}
        import numpy as np

        graph = align_graph(graph, *rigid_alignment(np.array([p[0] for p in pairs]), np.array([p[1] for p in pairs])))
    m = evaluate_graph(graph, gt)
    out = {"object_f1": m["object"]["f1"], "relation_f1": m["relation"]["f1"]}
    seen = observed_objects(seq_dir, run.stamps)
    if seen is not None:
        out["object_f1_observed"] = evaluate_graph(graph, restrict_graph(gt, seen))["object"]["f1"]
    return out


def _row(seq: str, out: Path, summary: dict | None, metrics: dict, cpu_s: float, error: str | None) -> dict:
    row = {c: "" for c in INDOOR_COLUMNS}
    row.update(sequence=str(seq), out=str(out), status="ok" if error is None else "failed", error=error or "")
    if summary is not None:
        n = summary["frames"]
        by_stage = summary["ms_per_frame_by_stage"]
        row.update(frames=n, ms_per_frame=round(1000.0 * summary["total_s"] / n, 3),
                   cpu_ms_per_frame=round(1000.0 * cpu_s / n, 3), ms_scenegraph=by_stage["scenegraph"],
                   ms_octomap=by_stage["octomap"], objects=summary[f"{summary['variant']}_objects"],
                   rooms=summary["rooms"], relations=summary[f"{summary['variant']}_relations"],
                   occupied_voxels=summary["octomap"]["occupied_voxels"], queries_found=summary["queries_found"],
                   **metrics)
    return row


def run_indoor_one(seq_dir: str, out_dir: str, config: IndoorConfig) -> dict:
    """One task: the indoor pipeline on ``seq_dir`` into ``out_dir``; any error becomes a failed row."""
    from .indoor import run_indoor

    c0 = time.process_time()
    try:
        res = run_indoor(seq_dir, out_dir, config, progress=False)
        cpu = time.process_time() - c0
        metrics = graph_metrics(Path(seq_dir), res)
    except Exception as exc:  # noqa: BLE001  (a batch reports every failure and goes on)
        return _row(seq_dir, Path(out_dir), None, {}, 0.0, f"{type(exc).__name__}: {exc}")
    return _row(seq_dir, Path(out_dir), res.summary, metrics, cpu, None)
