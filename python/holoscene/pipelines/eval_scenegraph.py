"""``holoscene eval scenegraph``: the seed's Table II ablation on a simulated indoor sequence.

One pass over the frames builds the three graphs (base: extraction only; base_map: + MAP; full: + keyframe
group filter and global merge) and compares each with the simulator's ``gt_graph.json``
(:func:`holoscene.scenegraph.evaluate.evaluate_graph`, matching documented there). With ``gt_poses=False`` the
poses come from holoscene's RGB-D odometry and the trajectory error (RMSE ATE after a rigid alignment) is
reported against ``groundtruth.txt``; the graphs are then moved onto the GT world by the rigid alignment of
the two trajectories before they are scored.

Besides the scores against the whole GT graph, ``visible`` scores against the GT objects that appear in at least
one processed frame (``min_visible_pixels`` pixels of the simulator's instance image, ``gt/instances/<t>.png``)
and the GT relations among them: the simulator places objects the camera never sees (books at the back of a
shelf in a room the path does not face, a cup inside a closed cabinet), and no method can report those.
``observed`` is stricter still: the GT objects that the detector found at least once in the processed frames
(the objects no stage after the detector can know of are left out there).
"""
from __future__ import annotations

import dataclasses
import json
import tempfile
from pathlib import Path

import cv2
import numpy as np

from ..io.atomic import atomic_write_bytes
from ..io.tum_rgbd import read_tum_rgbd
from ..scenegraph.evaluate import evaluate_graph, evaluate_rooms
from ..scenegraph.model import Box3D, SceneGraph
from .indoor_context import context_stage
from .scenegraph_indoor import VARIANTS, SceneGraphConfig, run_scenegraph

#: rows of the second pass on context-rescored detections: name -> the variant of run_scenegraph
CONTEXT_VARIANTS = {"map_context": "base_map", "full_context": "full"}

__all__ = ["run_eval_scenegraph", "ate_rmse"]


def observed_objects(seq_dir: Path, stamps: list[str]) -> set[str] | None:
    """GT ids of the objects the detector found at least once in the processed frames (the simulator's
    ``gt/detections_eval/<t>.json``, true positives), or None without those files."""
    d = seq_dir / "gt" / "detections_eval"
    if not d.is_dir():
        return None
    seen: set[str] = set()
    for s in stamps:
        p = d / f"{s}.json"
        if p.is_file():
            for rec in json.loads(p.read_text()).get("detections", []):
                if rec.get("kind") == "tp" and rec.get("gt_id"):
                    seen.add(rec["gt_id"])
    return seen


def visible_objects(seq_dir: Path, stamps: list[str], gt: SceneGraph, min_pixels: int = 1) -> set[str] | None:
    """GT ids of the objects with at least ``min_pixels`` pixels in the instance image
    (``gt/instances/<t>.png``, value = the object's ``instance`` attribute) of one processed frame, or None
    without those images."""
    d = seq_dir / "gt" / "instances"
    if not d.is_dir():
        return None
    if min_pixels < 1:
        raise ValueError(f"min_pixels must be >= 1, got {min_pixels}")
    by_instance = {int(o.attributes["instance"]): o.id for o in gt.objects.values() if "instance" in o.attributes}
    seen: set[str] = set()
    for s in stamps:
        im = cv2.imread(str(d / f"{s}.png"), cv2.IMREAD_UNCHANGED)
        if im is None:
            continue
        values, counts = np.unique(im, return_counts=True)
        seen.update(by_instance[int(v)] for v, c in zip(values, counts) if c >= min_pixels and int(v) in by_instance)
    return seen


def restrict_graph(g: SceneGraph, keep: set[str]) -> SceneGraph:
    """``g`` with only the objects in ``keep`` (and the relations among them and the rooms)."""
    out = SceneGraph(rooms=g.rooms.values(), attributes=g.attributes)
    for o in g.objects.values():
        if o.id in keep:
            out.add_object(o)
    for r in g.relations:
        if all(n in out.objects or n in out.rooms for n in (r.source, r.target)):
            out.add_relation(r)
    return out


def rigid_alignment(est: np.ndarray, gt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(R, t) minimising sum |gt - (R est + t)|^2 (Horn/Umeyama, no scale) for (N, 3) positions."""
    est, gt = np.asarray(est, float), np.asarray(gt, float)
    if est.shape != gt.shape or est.ndim != 2 or est.shape[1] != 3:
        raise ValueError(f"est and gt must both be (N, 3), got {est.shape} and {gt.shape}")
    me, mg = est.mean(0), gt.mean(0)
    U, _, Vt = np.linalg.svd((gt - mg).T @ (est - me))
    S = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))])
    R = U @ S @ Vt
    return R, mg - R @ me


def ate_rmse(est: np.ndarray, gt: np.ndarray) -> float:
    """RMSE of the absolute trajectory error after the best rigid alignment (Horn/Umeyama, no scale) of
    estimated positions (N, 3) onto GT positions (N, 3)."""
    R, t = rigid_alignment(est, gt)
    err = np.asarray(gt, float) - (np.asarray(est, float) @ R.T + t)
    return float(np.sqrt(np.mean(np.sum(err ** 2, axis=1))))


def align_graph(g: SceneGraph, R: np.ndarray, t: np.ndarray) -> SceneGraph:
    """``g`` moved by the rigid (R, t) (both frames z up: boxes turn by R's yaw)."""
    yaw = float(np.arctan2(R[1, 0], R[0, 0]))
    out = SceneGraph(rooms=g.rooms.values(), attributes=g.attributes)
    for o in g.objects.values():
        c = R @ np.asarray(o.box.center) + t
        out.add_object(dataclasses.replace(o, box=Box3D(tuple(c), o.box.size, o.box.yaw + yaw)))
    for r in g.relations:
        out.add_relation(r)
    return out


def run_eval_scenegraph(sequence: str | Path, json_path: str | Path | None = None,
                        config: SceneGraphConfig | None = None, *, priors_path: str | None = None,
                        gt_poses: bool = True, progress: bool = True, context: bool = True,
                        context_model: str | None = None, context_seed: int = 0,
                        context_raise: bool = False) -> dict:
    """Build the scene graph of ``sequence`` and score it against its ``gt_graph.json``; return the metrics (also
    written to ``json_path`` when given)."""
    cfg = config or SceneGraphConfig()
    seq_dir = Path(sequence)
    gt_path = seq_dir / "gt_graph.json"
    if not gt_path.is_file():
        raise OSError(f"{str(seq_dir)!r} has no gt_graph.json (a holoscene sim indoor sequence is needed)")
    gt = SceneGraph.load(gt_path)
    if not gt_poses:
        cfg = cfg.updated({"poses": "rgbd"})
    res = run_scenegraph(seq_dir, cfg, priors_path=priors_path, variants=VARIANTS, progress=progress)
    graphs = dict(res.graphs)
    ctx = None
    if context:
        with tempfile.TemporaryDirectory(prefix="holoscene-evalctx-") as scratch:
            det_dir, seconds, ctx = context_stage(seq_dir, seq_dir / "detections", Path(scratch), context_model,
                                                  context_seed, cfg.max_frames, context_raise)
            res_ctx = run_scenegraph(seq_dir, cfg, detections_dir=det_dir, priors_path=priors_path,
                                     variants=tuple(CONTEXT_VARIANTS.values()), progress=progress)
        graphs.update({k: res_ctx.graphs[v] for k, v in CONTEXT_VARIANTS.items()})
    rows = VARIANTS + (tuple(CONTEXT_VARIANTS) if context else ())
    ate = None
    if not gt_poses:
        # The graph is in the odometry frame (first camera on the floor): move it onto the GT world by the
        # rigid alignment of the trajectories before scoring.
        seq = read_tum_rgbd(seq_dir)
        gt_pos = {f.rgb_path.stem: f.T_world_cam[:3, 3] for f in seq.frames if f.T_world_cam is not None}
        pairs = [(T[:3, 3], gt_pos[s]) for T, s in zip(res.poses, res.stamps) if s in gt_pos]
        if len(pairs) >= 3:
            est, ref = np.array([p[0] for p in pairs]), np.array([p[1] for p in pairs])
            ate = ate_rmse(est, ref)
            R, t = rigid_alignment(est, ref)
            graphs = {v: align_graph(g, R, t) for v, g in graphs.items()}
    metrics: dict = {v: evaluate_graph(graphs[v], gt) for v in rows}
    vis = visible_objects(seq_dir, res.stamps, gt)
    if vis is not None:
        gt_vis = restrict_graph(gt, vis)
        metrics["visible"] = {v: evaluate_graph(graphs[v], gt_vis) for v in rows}
        metrics["visible"]["gt_objects"] = len(gt_vis.objects)
        metrics["visible"]["gt_objects_all"] = len(gt.objects)
    seen = observed_objects(seq_dir, res.stamps)
    if seen is not None:
        gt_seen = restrict_graph(gt, seen)
        metrics["observed"] = {v: evaluate_graph(graphs[v], gt_seen) for v in rows}
        metrics["observed"]["gt_objects"] = len(gt_seen.objects)
        metrics["observed"]["gt_objects_all"] = len(gt.objects)
    metrics["rooms"] = {"gt": len(gt.rooms), **{v: len(graphs[v].rooms) for v in rows}}
    room_scores = {v: evaluate_rooms(graphs[v], gt) for v in rows}
    metrics["rooms"]["membership"] = {v: s["membership"] for v, s in room_scores.items()}
    metrics["rooms"]["wrong_room"] = {v: s["wrong_room"] for v, s in room_scores.items()}
    metrics["ms_per_frame"] = round(res.ms_per_frame, 2)
    metrics["ms_per_frame_total"] = round(res.ms_per_frame_total, 2)
    metrics["ms_per_frame_tags"] = round(res.ms_per_frame_tags, 2)
    metrics["frames"] = res.frames
    metrics["skipped"] = dict(res.skipped)
    metrics["fakes_removed"] = res.fakes_removed
    metrics["pose_source"] = res.pose_source
    if ctx is not None:
        metrics["context"] = ctx
    if ate is not None:
        metrics["odometry_ate_rmse_m"] = round(ate, 4)
    if json_path is not None:
        atomic_write_bytes(json_path, (json.dumps(metrics, indent=1) + "\n").encode())
    return metrics
