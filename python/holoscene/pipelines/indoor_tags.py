"""AprilTag detection on an RGB-D sequence in the TUM layout (e.g. one written by ``holoscene sim indoor``):
the real detector (:class:`holoscene.detect.AprilTagDetector`, libapriltag) runs on every frame's RGB image
(converted to grey), and where the sequence carries the simulator's ground truth the detections are compared
with it. The simulator itself only writes ground truth; detection is this pipeline's job.

:func:`run_indoor_tags` writes into ``out_dir`` (default: the sequence directory):

* ``tags/<t>.json`` per frame (``<t>`` = the timestamp name of ``rgb/<t>.png``): a list of detections
  ``{"id", "center": [u, v], "corners": [[u, v] x 4], "hamming", "decision_margin", "object_id"}``, pixels
  rounded to 0.01; corners in libapriltag's order (bottom-left, bottom-right, top-right, top-left of the
  upright tag); ``object_id`` is the tag's object from ``gt/apriltags.json`` (null without ground truth or
  for an id not in it);
* ``tags/summary.json``: ``{"family", "frames", "detections", "evaluation"}``; ``evaluation`` is null unless
  the sequence has ``gt/apriltags.json`` and GT camera poses (``groundtruth.txt``), else
  ``{"visible", "found", "recall", "wrong_ids", "corner_error_px": {"median", "mean", "max"},
  "frames": [{"timestamp", "visible", "found", "missed", "wrong"}]}`` (tag ids per frame).

Ground truth: a tag is visible in a frame when its four black-square corners (``corners_world``) are at least
0.1 m in front of the GT camera and project inside the image (2 px margin), it faces the camera, its projected
side is at least ``min_side_px`` and, when ``gt/instances/<t>.png`` and ``gt_graph.json`` exist, the pixel at
its projected centre shows the tag's object (not occluded). A detection is *found* when its id is visible in
that frame; its corner error is the RMS distance of its corners to the projected GT corners. A *wrong id* is a
detected id that no tag of ``gt/apriltags.json`` has.
"""
from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from ..detect.apriltag import AprilTagDetection, AprilTagDetector
from ..io.atomic import atomic_directory, atomic_write_bytes
from ..io.tum_rgbd import read_tum_rgbd

__all__ = ["IndoorTagsResult", "run_indoor_tags", "visible_tags", "load_tags_gt"]

DEFAULT_FAMILY = "tag36h11"


@dataclass
class IndoorTagsResult:
    """What :func:`run_indoor_tags` found: per frame its timestamp name and detections, and the evaluation
    (as written to ``tags/summary.json``; None without ground truth)."""

    out_dir: Path
    family: str
    timestamps: list[str]
    detections: list[list[AprilTagDetection]]
    evaluation: dict | None

    @property
    def n_detections(self) -> int:
        """Number of tag detections over all frames."""
        return sum(len(d) for d in self.detections)


def _write_json(path: Path, obj) -> None:
    atomic_write_bytes(path, (json.dumps(obj, indent=1) + "\n").encode())


def load_tags_gt(seq_dir: str | os.PathLike) -> list[dict] | None:
    """The sequence's ``gt/apriltags.json`` (list of tags: tag_id, family, object_id, size, T_world_tag,
    corners_world), or None if it has none."""
    p = Path(seq_dir) / "gt" / "apriltags.json"
    return json.loads(p.read_text(encoding="utf-8")) if p.is_file() else None


def visible_tags(tags: list[dict], T_world_cam: np.ndarray, K: np.ndarray, width: int, height: int,
                 instances: np.ndarray | None = None, instance_of: dict | None = None,
                 min_side_px: float = 12.0) -> dict[int, np.ndarray]:
    """Tag id -> (4, 2) projected GT corners of every tag of ``tags`` visible from ``T_world_cam`` (rules in
    the module docstring; the occlusion test needs both ``instances`` and ``instance_of``, object id ->
    instance value)."""
    out = {}
    for t in tags:
        cw = np.asarray(t["corners_world"], dtype=float)
        pc = (cw - T_world_cam[:3, 3]) @ T_world_cam[:3, :3]
        if np.any(pc[:, 2] <= 0.1):
            continue
        uv = (pc @ np.asarray(K).T)[:, :2] / pc[:, 2:3]
        if uv.min() < 2 or uv[:, 0].max() > width - 3 or uv[:, 1].max() > height - 3:
            continue
        n_world = -np.asarray(t["T_world_tag"], dtype=float)[:3, 2]  # the quad's z points into the face
        if np.dot(n_world, T_world_cam[:3, 3] - cw.mean(0)) <= 0:
            continue
        side = np.mean(np.linalg.norm(np.diff(np.vstack([uv, uv[:1]]), axis=0), axis=1))
        if side < min_side_px:
            continue
        if instances is not None and instance_of is not None:
            c = np.round(uv.mean(0)).astype(int)
            if instances[c[1], c[0]] != instance_of.get(t["object_id"]):
                continue
        out[int(t["tag_id"])] = uv
    return out


def _corner_rmse(found: np.ndarray, gt: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum((np.asarray(found) - gt) ** 2, axis=1))))


def _record(d: AprilTagDetection, object_of: dict) -> dict:
    return {"id": d.id, "center": [round(float(v), 2) for v in d.center],
            "corners": [[round(float(v), 2) for v in c] for c in d.corners], "hamming": d.hamming,
            "decision_margin": round(float(d.decision_margin), 2), "object_id": object_of.get(d.id)}


def run_indoor_tags(seq_dir: str | os.PathLike, out_dir: str | os.PathLike | None = None,
                    family: str | None = None, detector: AprilTagDetector | None = None,
                    min_side_px: float = 12.0, write_config=None) -> IndoorTagsResult:
    """Detect AprilTags on every frame of the TUM RGB-D sequence ``seq_dir`` and write the results (layout in
    the module docstring) into ``out_dir`` (default ``seq_dir``). ``family`` defaults to the ground truth's
    family, else tag36h11; ``detector`` (optional) replaces the default libapriltag detector of that family.
    ``write_config(path)`` (optional) writes the config beside them. All or nothing: ``tags/`` is written into a
    temporary folder and moved into place at the end."""
    seq = read_tum_rgbd(seq_dir)
    out = Path(out_dir) if out_dir is not None else Path(seq_dir)
    tags_gt = load_tags_gt(seq_dir)
    if family is None:
        family = detector.config.family if detector is not None else (
            tags_gt[0]["family"] if tags_gt else DEFAULT_FAMILY)
    det = detector or AprilTagDetector(family)
    object_of = {int(t["tag_id"]): t["object_id"] for t in tags_gt or []}
    evaluate = tags_gt is not None and all(f.T_world_cam is not None for f in seq.frames)
    instance_of = None
    graph_path = Path(seq_dir) / "gt_graph.json"
    if evaluate and graph_path.is_file():
        graph = json.loads(graph_path.read_text(encoding="utf-8"))
        instance_of = {o["id"]: o.get("attributes", {}).get("instance") for o in graph.get("objects", [])}
    K, W, H = seq.intrinsics.K, seq.intrinsics.width, seq.intrinsics.height

    names, all_dets, per_frame, errors, records = [], [], [], [], []
    n_visible = n_found = n_wrong = 0
    for i, frame in enumerate(seq.frames):
        name = frame.rgb_path.stem
        grey = cv2.cvtColor(seq.rgb(i), cv2.COLOR_RGB2GRAY)
        dets = det.detect(grey)
        records.append((name, [_record(d, object_of) for d in dets]))
        names.append(name)
        all_dets.append(dets)
        if not evaluate:
            continue
        inst_path = Path(seq_dir) / "gt" / "instances" / f"{name}.png"
        inst = cv2.imread(str(inst_path), cv2.IMREAD_UNCHANGED) if inst_path.is_file() else None
        vis = visible_tags(tags_gt, frame.T_world_cam, K, W, H, inst, instance_of, min_side_px)
        found = sorted({d.id for d in dets if d.id in vis})
        wrong = sorted({d.id for d in dets if d.id not in object_of})
        errors += [_corner_rmse(d.corners, vis[d.id]) for d in dets if d.id in vis]
        n_visible += len(vis)
        n_found += len(found)
        n_wrong += len(wrong)
        per_frame.append({"timestamp": name, "visible": sorted(vis), "found": found,
                          "missed": sorted(set(vis) - set(found)), "wrong": wrong})
    evaluation = None
    if evaluate:
        err = np.asarray(errors)
        evaluation = {"visible": n_visible, "found": n_found,
                      "recall": round(n_found / n_visible, 4) if n_visible else None, "wrong_ids": n_wrong,
                      "corner_error_px": ({"median": round(float(np.median(err)), 3),
                                           "mean": round(float(err.mean()), 3), "max": round(float(err.max()), 3)}
                                          if len(err) else None),
                      "frames": per_frame}
    result = IndoorTagsResult(out, family, names, all_dets, evaluation)
    with atomic_directory(out / "tags") as tmp:  # every frame's file, the summary and the config, or none
        for name, rec in records:
            _write_json(tmp / f"{name}.json", rec)
        _write_json(tmp / "summary.json", {"family": family, "frames": len(names),
                                           "detections": result.n_detections, "evaluation": evaluation})
        if write_config is not None:
            write_config(tmp / "detector_config.yaml")
    return result
