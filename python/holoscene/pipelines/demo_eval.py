"""The demo's evaluation of the pipelines' outputs against the simulator's ground truth, beyond what their own
``summary.json`` holds: the street disparity of one frame against ``disp_gt/``, the ADAS detections'
precision/recall curves (the same matching and GT as :mod:`.adas_eval`, read back from ``frames/*.json``), the
indoor graph against ``gt_graph.json`` (:func:`holoscene.scenegraph.evaluate.evaluate_graph`, as
``holoscene eval scenegraph`` scores it) and whether each query's answers are real objects.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

__all__ = ["street_disparity", "street_detection_curves", "street_tracking", "indoor_graph_metrics", "query_truth"]


def street_disparity(seq: Path, name: str, sgm_config) -> tuple[np.ndarray, np.ndarray, dict]:
    """(SGM disparity, GT disparity, metrics) of street frame ``name`` with the ADAS pipeline's SGM settings
    (metrics as the Middlebury demo's: :func:`.stereo_demo.disparity_metrics`)."""
    import cv2

    from ..io.disparity import read_kitti_png
    from ..io.images import read_image
    from ..stereo import SGM
    from .stereo_demo import disparity_metrics

    left = cv2.cvtColor(read_image(seq / "image_2" / f"{name}.png", "rgb"), cv2.COLOR_RGB2GRAY)
    right = cv2.cvtColor(read_image(seq / "image_3" / f"{name}.png", "rgb"), cv2.COLOR_RGB2GRAY)
    if sgm_config.max_disparity > left.shape[1]:  # as run_adas clamps it
        sgm_config = sgm_config.updated({"max_disparity": left.shape[1] // 2})
    disp = np.asarray(SGM.from_config(sgm_config).compute(left, right), np.float32)
    gt = read_kitti_png(seq / "disp_gt" / f"{name}.png")
    return disp, gt, disparity_metrics(disp, gt)


def street_detection_curves(seq: Path, adas_dir: Path, names: list[str], iou: float) -> dict:
    """Per class with GT: ``{"raw": ClassMetrics, "final": ClassMetrics}`` of the ADAS detections written to
    ``adas_dir/frames/NAME.json`` (raw = ``score_raw`` on ``box``, final = ``score`` on ``box_context`` where the
    context model's box refinement moved the box) on the frames ``names``."""
    from ..context.scenes import STREET_CLASS_MAP
    from ..detect.detection import Detection
    from ..detect.evaluate import evaluate_detections
    from ..io.jsonfile import read_json
    from ..sim.detector import DetectorConfig
    from .eval_context import _context_gt

    raw, final, gts = [], [], []
    keys = ("category", "box", "source", "tag_id")
    for n in names:
        records = read_json(adas_dir / "frames" / f"{n}.json", "ADAS detections")
        base = [{k: r[k] for k in keys if k in r} for r in records]
        raw.append([Detection.from_dict({**b, "score": r["score_raw"]}) for b, r in zip(base, records)])
        final.append([Detection.from_dict({**b, "box": r.get("box_context", b["box"]), "score": r["score"]})
                      for b, r in zip(base, records)])  # box_context: the box the context model refined
        labels = read_json(seq / "labels" / f"{n}.json", "street labels")
        gts.append(_context_gt(labels, DetectorConfig(), 2.0))
    out: dict = {}
    for c in sorted(set(STREET_CLASS_MAP.values())):
        if any(g.category == c and not g.ignore for gg in gts for g in gg):
            out[c] = {"raw": evaluate_detections(raw, gts, c, iou), "final": evaluate_detections(final, gts, c, iou)}
    return out


def street_tracking(seq: Path, adas_dir: Path, names: list[str]) -> dict:
    """CLEAR-MOT, IDF1 and HOTA of the ADAS tracks (``adas_dir/tracks/NAME.json``, every track with its box, as
    ``holoscene eval track`` scores the street tracker) against the simulator's GT tracks, with its GT rules."""
    from ..io.jsonfile import read_json
    from ..track.io import read_tracks
    from ..track.metrics import FrameBoxes, tracking_metrics
    from .eval_track import EvalTrackConfig, _rounded, street_gt_tracks

    cfg = EvalTrackConfig()
    gt, ignored, hyp = [], [], []
    for n in names:
        g, ig = street_gt_tracks(read_json(seq / "labels" / f"{n}.json", "street labels"), cfg)
        tracks = read_tracks(adas_dir / "tracks" / f"{n}.json")[2]
        gt.append(g)
        ignored.append(ig)
        hyp.append(FrameBoxes(np.array([t.id for t in tracks], np.int64),
                              np.array([t.box for t in tracks], float).reshape(-1, 4)))
    return _rounded(tracking_metrics(gt, hyp, ignored, cfg.iou))


def indoor_graph_metrics(seq: Path, graph, stamps: list[str]) -> dict:
    """Object and relation precision / recall / F1 of ``graph`` against the sequence's ``gt_graph.json``:
    ``all`` (every GT object) and ``observed`` (the GT objects the detector found in ``stamps``), as
    ``holoscene eval scenegraph`` reports them."""
    from ..scenegraph.evaluate import evaluate_graph
    from ..scenegraph.model import SceneGraph
    from .eval_scenegraph import observed_objects, restrict_graph

    gt = SceneGraph.load(seq / "gt_graph.json")
    out = {"all": evaluate_graph(graph, gt), "gt_objects": len(gt.objects)}
    seen = observed_objects(seq, stamps)
    if seen is not None:
        gt_seen = restrict_graph(gt, seen)
        out["observed"] = evaluate_graph(graph, gt_seen)
        out["observed_gt_objects"] = len(gt_seen.objects)
    return out


def query_truth(seq: Path, graph, answers: list[dict]) -> list[dict]:
    """Per answered query: how many of its matched objects are paired with a GT object of their category
    (:func:`holoscene.scenegraph.evaluate.match_objects`), i.e. exist in the scene where the graph puts them."""
    from ..scenegraph.evaluate import match_objects
    from ..scenegraph.model import SceneGraph

    pairs = match_objects(graph, SceneGraph.load(seq / "gt_graph.json"))
    out = []
    for a in answers:
        objs = [m["id"] for m in a.get("matches", []) if m.get("kind") == "object"]
        out.append({"query": a["query"], "found": bool(a.get("found")), "matches": len(a.get("matches", [])),
                    "true_objects": sum(o in pairs for o in objs), "objects": len(objs),
                    "message": a.get("message") or a.get("error") or ""})
    return out


def read_stamps(seq: Path, max_frames: int | None) -> list[str]:
    """The rgb names of the first ``max_frames`` frames of a TUM RGB-D folder (the ones the pipeline read)."""
    from ..io.tum_rgbd import read_tum_rgbd

    frames = read_tum_rgbd(seq).frames
    return [f.rgb_path.stem for f in (frames[:max_frames] if max_frames else frames)]


def dump_json(path: Path, obj) -> None:
    from ..io.atomic import atomic_write_bytes

    atomic_write_bytes(path, (json.dumps(obj, indent=1, allow_nan=False) + "\n").encode("utf-8"))
