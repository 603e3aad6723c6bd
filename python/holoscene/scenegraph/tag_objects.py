"""Objects from AprilTags: a tag that the building's registry says is fixed to a door becomes a door observation.

The object detector does not report doors (a door leaf is a wall-coloured slab); the AprilTags on them are what
the seed uses to find doors and rooms. The registry (``tag_map.json``: ``{"family": ..., "tags": {"<id>":
"<category>"}}``; the indoor simulator writes one, a building keeps one for the tags it fixed) says what each
tag is on - labels only, no positions. Per processed frame (every ``every``-th) the real detector (libapriltag)
runs on the grey image; a tag of a category in ``boxes`` (by default only "door") gives one observation: the
depth inside the tag's quad, lifted to the world, gives the tag's centre and its plane's normal (PCA of the
points), and the box is the configured leaf (width x thickness x height, standing on the floor, its face through
the tag centre, width along the plane). The score is libapriltag's decision margin m as m / (m + 25)
(:meth:`holoscene.detect.apriltag.AprilTagDetection.to_detection`). A decoded tag is a fiducial, not a detector
hallucination: the keyframe filter's fake rule leaves door objects with tags alone (``.keyframes``, ``.merge``).
"""
from __future__ import annotations

import json
import math
from concurrent.futures import Future
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from ..config import Config, option
from ..io.background import BackgroundWriter
from .extraction import Observation
from .model import Box3D

__all__ = ["TagObjectConfig", "load_tag_map", "TagObjectDetector", "tag_observation", "TAG_OBJECT_CATEGORIES",
           "is_tag_object"]

#: categories a tag can stand for on its own (the object detector does not report them)
TAG_OBJECT_CATEGORIES = ("door",)


def is_tag_object(observations) -> bool:
    """Whether any of ``observations`` came from a registered tag (the fake rules spare such an object; a
    detection that merely holds a tag, e.g. a fake desk box around a desk's tag, is not spared)."""
    return any(o.from_tag for o in observations)


@dataclass
class TagObjectConfig(Config):
    """Settings of the tag -> object step (module docstring)."""

    enabled: bool = option(True, doc="detect AprilTags when a registry is found (tag_map, or SEQ/tag_map.json)")
    tag_map: str | None = option(None, doc="registry JSON {family, tags: {id: category}}; default SEQ/tag_map.json")
    every: int = option(3, ge=1, doc="detect tags on every n-th processed frame")
    quad_decimate: float = option(1.5, ge=1, doc="libapriltag's quad decimation (speed; small tags need 1)")
    door_width: float = option(0.86, gt=0, doc="door leaf width (m; 34 x 80 in standard leaf)")
    door_thickness: float = option(0.04, gt=0, doc="door leaf thickness (m)")
    door_height: float = option(2.03, gt=0, doc="door leaf height (m), standing on the floor (z = 0)")
    min_points: int = option(20, ge=3, doc="valid depth pixels needed inside a tag's quad")
    background: bool = option(True, doc="detect on a worker thread (libapriltag releases the GIL) while the caller "
                              "goes on; the observations are the serial run's")


def load_tag_map(path: str | Path) -> tuple[str, dict[int, str]]:
    """(family, tag id -> category) of a registry file; OSError when unreadable, ValueError when malformed."""
    p = Path(path)
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except json.JSONDecodeError as e:
        raise ValueError(f"tag_map {str(p)!r} is not JSON: {e}") from e
    if not isinstance(data, dict) or not isinstance(data.get("tags"), dict):
        raise ValueError(f"tag_map {str(p)!r}: expected {{'family': ..., 'tags': {{id: category}}}}")
    try:
        tags = {int(k): str(v) for k, v in data["tags"].items()}
    except (TypeError, ValueError) as e:
        raise ValueError(f"tag_map {str(p)!r}: tag ids must be integers ({e})") from e
    return str(data.get("family", "tag36h11")), tags


def tag_observation(corners: np.ndarray, depth: np.ndarray, K: np.ndarray, T_world_cam: np.ndarray,
                    category: str, score: float, frame: int, tag_id: int,
                    cfg: TagObjectConfig) -> Observation | None:
    """The door observation of one tag (module docstring), or None without enough depth inside its quad."""
    corners = np.asarray(corners, dtype=float)
    h, w = depth.shape
    x0, y0 = np.floor(corners.min(0)).astype(int)
    x1, y1 = np.ceil(corners.max(0)).astype(int)
    x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, w - 1), min(y1, h - 1)
    if x1 <= x0 or y1 <= y0:
        return None
    v, u = np.mgrid[y0:y1 + 1, x0:x1 + 1]
    z = depth[y0:y1 + 1, x0:x1 + 1]
    ok = np.isfinite(z) & (z > 0)
    if int(ok.sum()) < cfg.min_points:
        return None
    z, u, v = z[ok], u[ok], v[ok]
    keep = np.abs(z - np.median(z)) < 0.1  # the leaf's face, not what shows past its edge
    z, u, v = z[keep], u[keep], v[keep]
    if len(z) < cfg.min_points:
        return None
    pc = np.stack([(u - K[0, 2]) * z / K[0, 0], (v - K[1, 2]) * z / K[1, 1], z], axis=1)
    pw = pc @ T_world_cam[:3, :3].T + T_world_cam[:3, 3]
    c = pw.mean(0)
    _, _, vt = np.linalg.svd(pw - c, full_matrices=False)
    n = vt[2]
    n_xy = np.array([n[0], n[1]])
    if np.linalg.norm(n_xy) < 0.7:  # not a vertical face (a tag on a table top): no door
        return None
    n_xy /= np.linalg.norm(n_xy)
    cam_xy = T_world_cam[:2, 3] - c[:2]
    if n_xy @ cam_xy < 0:
        n_xy = -n_xy  # towards the camera: the leaf lies behind its face
    centre_xy = c[:2] - 0.5 * cfg.door_thickness * n_xy
    yaw = math.atan2(n_xy[0], -n_xy[1])  # box x (width) along the face
    box = Box3D((float(centre_xy[0]), float(centre_xy[1]), 0.5 * cfg.door_height),
                (cfg.door_width, cfg.door_thickness, cfg.door_height), yaw)
    return Observation(frame, category, float(score), box, None, int(tag_id),
                       tuple(float(a) for a in (*corners.min(0), *corners.max(0))), from_tag=True)


class TagObjectDetector:
    """Door (and other ``boxes`` category) observations from the AprilTags of a frame (module docstring)."""

    def __init__(self, tag_map: dict[int, str], family: str, K: np.ndarray, cfg: TagObjectConfig) -> None:
        from ..detect.apriltag import AprilTagDetector

        self.tag_map = {k: v for k, v in tag_map.items() if v in TAG_OBJECT_CATEGORIES}
        self.K, self.cfg = np.asarray(K, dtype=float), cfg
        self.detector = AprilTagDetector(family, quad_decimate=cfg.quad_decimate)
        self.frames_done = 0
        self._worker = BackgroundWriter() if cfg.background else None  # one thread: frames detect in order

    def start(self, rgb: np.ndarray) -> Future | None:
        """Begin this frame's tag detection (on the worker with ``background``); None on a frame that does not
        detect (every ``every``-th call detects). Pass the handle to :meth:`finish` with the same frame's data."""
        k = self.frames_done
        self.frames_done += 1
        if not self.tag_map or k % self.cfg.every:
            return None
        grey = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY) if rgb.ndim == 3 else np.ascontiguousarray(rgb)
        if self._worker is None:
            done: Future = Future()
            done.set_result(self.detector.detect(grey))
            return done
        return self._worker.submit(self.detector.detect, grey)

    def finish(self, pending: Future | None, frame: int, depth: np.ndarray, T_world_cam: np.ndarray) -> list:
        """Observations of the tagged objects :meth:`start` found (waits for the worker; re-raises its error)."""
        if pending is None:
            return []
        out = []
        for d in pending.result():
            cat = self.tag_map.get(d.id)
            if cat is None:
                continue
            m = max(float(d.decision_margin), 0.0)
            ob = tag_observation(d.corners, depth, self.K, np.asarray(T_world_cam, float), cat, m / (m + 25.0),
                                 frame, d.id, self.cfg)
            if ob is not None:
                out.append(ob)
        return out

    def observations(self, frame: int, rgb: np.ndarray, depth: np.ndarray, T_world_cam: np.ndarray) -> list:
        """Observations of the tagged objects seen in this frame (:meth:`start` then :meth:`finish`)."""
        return self.finish(self.start(rgb), frame, depth, T_world_cam)

    def close(self) -> None:
        """Stop the worker thread (waits for a detection still running)."""
        if self._worker is not None:
            self._worker.close()
