"""Simulated indoor RGB-D sequences (system B test data): a multi-room building from the scene grammar,
rendered by the ray caster along a smooth camera trajectory, written in the TUM RGB-D layout with full ground
truth (objects, relations, scene graph, per-frame rooms, 2D boxes, instance masks, AprilTags) and simulated
detections.

Output directory::

    rgb/<t>.png depth/<t>.png rgb.txt depth.txt groundtruth.txt intrinsics.json   (TUM RGB-D, factor 5000)
    gt_graph.json                 global scene graph (holoscene.scene_graph v1)
    detections/<t>.json           simulated detector output: [{category, score, box [x0, y0, x1, y1]}]
    gt/frames.json                per frame: timestamp, room, visible object ids, detected AprilTags
    gt/boxes2d/<t>.json           2D ground truth per frame (gt_id, category, box, occlusion, truncation)
    gt/detections_eval/<t>.json   which detection came from which GT object (evaluation only)
    gt/instances/<t>.png          uint16 instance image: object instance (attributes.instance) or 0
    gt/apriltags.json             tag id -> object, family, size, world corners
    config.json                   the IndoorConfig used
"""
from __future__ import annotations

import itertools
import json
import math
import os
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import cv2
import numpy as np

from ...io.atomic import atomic_write, atomic_write_bytes
from ...io.tum_rgbd import Intrinsics, TumRgbdWriter
from ..detector import DetectorConfig, GTBox, SimulatedDetector
from .grammar import normalise_scene_type
from .render import DepthNoise, RenderedWorld, build_render_world, look_at
from .world import (IndoorWorld, TAG_FAMILY, build_world, clearance_map, grid_path, occupancy_grid)

__all__ = ["IndoorConfig", "generate_indoor", "generate_indoor_sequence", "camera_trajectory",
           "DEFAULT_ROOMS"]

DEFAULT_ROOMS = ("office", "conference_room")


@dataclass
class IndoorConfig:
    """Everything that defines a simulated indoor sequence (dumpable to JSON/YAML)."""

    rooms: list[str] = field(default_factory=lambda: list(DEFAULT_ROOMS))
    frames: int = 60
    seed: int = 0
    width: int = 640
    height: int = 480
    fx: float = 525.0
    fy: float = 525.0
    cx: float = 319.5
    cy: float = 239.5
    camera_height: float = 1.35
    speed: float = 0.5               # m/s along the path (sets the timestamps)
    start_time: float = 1_000_000.0  # first timestamp (s)
    views_per_room: int = 3
    pixel_noise: float = 2.0         # RGB sensor noise sigma (grey levels)
    depth_noise: DepthNoise = field(default_factory=DepthNoise)
    detector: DetectorConfig = field(default_factory=DetectorConfig)
    detect_apriltags: bool = True    # run the real AprilTag detector on each frame (gt/frames.json)
    write_instances: bool = True

    def __post_init__(self) -> None:
        if isinstance(self.depth_noise, dict):
            self.depth_noise = DepthNoise(**self.depth_noise)
        if isinstance(self.detector, dict):
            self.detector = DetectorConfig(**self.detector)
        if not self.rooms:
            raise ValueError("rooms must name at least one scene type, got an empty list")
        self.rooms = [normalise_scene_type(r) for r in self.rooms]
        if isinstance(self.frames, bool) or int(self.frames) != self.frames or self.frames < 1:
            raise ValueError(f"frames must be a positive int, got {self.frames!r}")
        self.frames = int(self.frames)
        if self.width < 16 or self.height < 16:
            raise ValueError(f"width and height must be >= 16, got {self.width}x{self.height}")
        if self.speed <= 0:
            raise ValueError(f"speed must be > 0, got {self.speed}")

    @property
    def intrinsics(self) -> Intrinsics:
        return Intrinsics(self.fx, self.fy, self.cx, self.cy, self.width, self.height)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "IndoorConfig":
        """Build from a (possibly partial) dict; unknown keys raise ValueError."""
        if not isinstance(d, dict):
            raise ValueError(f"indoor config must be a mapping, got {type(d).__name__}")
        known = set(cls.__dataclass_fields__)
        unknown = set(d) - known
        if unknown:
            raise ValueError(f"unknown IndoorConfig fields {sorted(unknown)}; known: {sorted(known)}")
        d = dict(d)
        for k in ("depth_noise", "detector"):
            if isinstance(d.get(k), dict):
                sub = {"depth_noise": DepthNoise, "detector": DetectorConfig}[k]
                bad = set(d[k]) - set(sub.__dataclass_fields__)
                if bad:
                    raise ValueError(f"unknown {k} fields {sorted(bad)}")
                d[k] = sub(**d[k])
        return cls(**d)

    @classmethod
    def from_file(cls, path: str | os.PathLike) -> "IndoorConfig":
        """Read a YAML or JSON file with IndoorConfig fields (e.g. a written ``config.json``)."""
        text = Path(path).read_text(encoding="utf-8")
        if str(path).endswith((".yaml", ".yml")):
            import yaml

            data = yaml.safe_load(text) or {}
        else:
            data = json.loads(text)
        return cls.from_dict(data)


# ---- camera trajectory ----------------------------------------------------------------------------
def _smooth(a: np.ndarray, sigma: float) -> np.ndarray:
    if sigma <= 0 or len(a) < 3:
        return a
    r = int(3 * sigma)
    k = np.exp(-0.5 * (np.arange(-r, r + 1) / sigma) ** 2)
    k /= k.sum()
    pad = np.concatenate([np.repeat(a[:1], r, 0), a, np.repeat(a[-1:], r, 0)])
    if a.ndim == 1:
        return np.convolve(pad, k, mode="valid")
    return np.stack([np.convolve(pad[:, j], k, mode="valid") for j in range(a.shape[1])], axis=1)


def camera_trajectory(world: IndoorWorld, n_frames: int, rng: np.random.Generator, height: float = 1.35,
                      views_per_room: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Smooth camera path through all rooms (room by room, through the doorways), looking at furniture.
    Returns (positions (N, 3), T_world_cam (N, 4, 4)) with N = n_frames, equally spaced along the path."""
    free, origin, res = occupancy_grid(world)
    clear = clearance_map(free)
    ny, nx = free.shape

    def cell(p):
        return (int(np.clip((p[1] - origin[1]) / res, 0, ny - 1)), int(np.clip((p[0] - origin[0]) / res, 0, nx - 1)))

    def centre(c):
        return origin + (np.array([c[1], c[0]]) + 0.5) * res

    furniture = [o for o in world.objects if o.supporter is None and o.category != "door"]
    waypoints: list[tuple[np.ndarray, np.ndarray]] = []  # (xy, focus xyz)
    for i, room in enumerate(world.rooms):
        objs = [o for o in furniture if o.room == room.id] or furniture
        cells = [(r, c) for r, c in zip(*np.nonzero(free & (clear >= 3)))
                 if room.contains(*centre((r, c)), margin=-0.5)]
        if not cells:
            cells = [(r, c) for r, c in zip(*np.nonzero(free)) if room.contains(*centre((r, c)))]
        if not cells:
            cells = [cell(room.center)]
        chosen: list = []
        targets = sorted(objs, key=lambda o: -(o.box().size[0] * o.box().size[1]))
        for k in range(views_per_room):
            tgt = targets[k % len(targets)]
            tc = tgt.box().center
            best, best_s = None, -math.inf
            for j in rng.choice(len(cells), size=min(len(cells), 60), replace=False):
                p = centre(cells[j])
                d = float(np.linalg.norm(p - tc[:2]))
                spread = min([np.linalg.norm(p - q) for q, _ in chosen] + [3.0])
                s = -abs(d - 2.3) + 0.5 * spread + 0.05 * clear[cells[j]]
                if s > best_s:
                    best, best_s = p, s
            focus = np.array([tc[0], tc[1], min(tgt.box().top, 1.1)])
            chosen.append((best, focus))
        # Visit order: the shortest tour from where the camera enters (previous doorway) to the next doorway.
        entry = waypoints[-1][0] if waypoints else None
        exit_ = None
        if i + 1 < len(world.rooms):
            d_next = next(d for d in world.doors if d["rooms"] == [room.id, world.rooms[i + 1].id])
            exit_ = np.array([d_next["x"] - 0.7, 0.5 * (d_next["y"][0] + d_next["y"][1])])
        best_order, best_len = None, math.inf
        for order in itertools.permutations(range(len(chosen))):
            seq = ([entry] if entry is not None else []) + [chosen[j][0] for j in order] + (
                [exit_] if exit_ is not None else [])
            length = sum(float(np.linalg.norm(a - b)) for a, b in zip(seq[:-1], seq[1:]))
            if length < best_len - 1e-9:
                best_order, best_len = order, length
        waypoints += [chosen[j] for j in best_order]
        if i + 1 < len(world.rooms):
            door = next(d for d in world.doors if d["rooms"] == [room.id, world.rooms[i + 1].id])
            yc = 0.5 * (door["y"][0] + door["y"][1])
            nxt = world.rooms[i + 1]
            ahead = np.array([nxt.x0 + 0.6 * (nxt.x1 - nxt.x0), 0.5 * (nxt.y0 + nxt.y1), 0.9])
            waypoints.append((np.array([door["x"] - 0.7, yc]), np.array([door["x"] + 2.0, yc, 1.1])))
            waypoints.append((np.array([door["x"] + 0.7, yc]), ahead))
    # Connect the waypoints with grid paths.
    pts, focus_at = [waypoints[0][0]], [0]
    for (a, _), (b, _) in zip(waypoints[:-1], waypoints[1:]):
        path = grid_path(free, cell(a), cell(b), clear) if free[cell(a)] and free[cell(b)] else []
        seg = [centre(c) for c in path[1:-1]] if path else []
        pts += seg + [b]
        focus_at.append(len(pts) - 1)
    pts = np.asarray(pts)
    pts = _smooth(pts, 3.0)
    pts[0], pts[-1] = waypoints[0][0], waypoints[-1][0]
    seg_len = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg_len)])
    total = s[-1] if s[-1] > 0 else 1.0
    s_frames = np.linspace(0.0, total, n_frames)
    xy = np.column_stack([np.interp(s_frames, s, pts[:, 0]), np.interp(s_frames, s, pts[:, 1])])
    s_way = s[focus_at]
    foc = np.stack([np.interp(s_frames, s_way, [f[j] for _, f in waypoints]) for j in range(3)], axis=1)
    # Yaw/pitch to the focus, smoothed.
    dx, dy = foc[:, 0] - xy[:, 0], foc[:, 1] - xy[:, 1]
    yaw = np.unwrap(np.arctan2(dy, dx))
    z = height + 0.02 * np.sin(np.linspace(0, 6 * math.pi, n_frames))
    pitch = np.arctan2(foc[:, 2] - z, np.hypot(dx, dy) + 1e-6)
    sig = max(1.0, n_frames / 25.0)
    yaw, pitch = _smooth(yaw, sig), np.clip(_smooth(pitch, sig), -0.6, 0.1)
    positions = np.column_stack([xy, z])
    poses = np.stack([look_at(p, p + np.array([math.cos(a) * math.cos(b), math.sin(a) * math.cos(b), math.sin(b)]))
                      for p, a, b in zip(positions, yaw, pitch)])
    return positions, poses


# ---- generation -----------------------------------------------------------------------------------
def _write_json(path: Path, obj) -> None:
    with atomic_write(path, "w") as fh:
        json.dump(obj, fh, indent=1)


def generate_indoor_sequence(out_dir: str | os.PathLike, config: IndoorConfig, progress: bool = True) -> dict:
    """Generate and write one sequence; returns a summary dict."""
    t_start = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for sub in ("detections", "gt/boxes2d", "gt/detections_eval", "gt/instances"):
        (out / sub).mkdir(parents=True, exist_ok=True)
    world = build_world(config.rooms, config.seed)
    rw: RenderedWorld = build_render_world(world)
    graph = world.to_scene_graph()
    graph.save(out / "gt_graph.json")
    K = config.intrinsics.K
    traj_rng = np.random.default_rng([config.seed, 1])
    positions, poses = camera_trajectory(world, config.frames, traj_rng, config.camera_height,
                                         config.views_per_room)
    step = float(np.linalg.norm(np.diff(positions[:, :2], axis=0), axis=1).mean()) if config.frames > 1 else 0.0
    dt = max(step / config.speed, 1.0 / 30.0)
    detector = SimulatedDetector(DetectorConfig(**{**asdict(config.detector), "seed": config.detector.seed
                                                   + 7919 * config.seed}))
    tag_detector = None
    if config.detect_apriltags:
        from ...detect.apriltag import AprilTagDetector

        tag_detector = AprilTagDetector(TAG_FAMILY)
    frames_gt = []
    n_det = 0
    iterator = range(config.frames)
    if progress:
        from tqdm import tqdm

        iterator = tqdm(iterator, desc="indoor frames", unit="frame")
    with TumRgbdWriter(out, config.intrinsics) as writer:
        for i in iterator:
            T = poses[i]
            t = config.start_time + i * dt
            rng = np.random.default_rng([config.seed, 2, i])
            hits = rw.scene.cast_camera(K, T, config.width, config.height)
            rgb = rw.shade(hits, T, rng, config.pixel_noise)
            depth = rw.sensor_depth(hits, T, K, config.depth_noise, rng)
            name = writer.add_frame(t, rgb, depth, T)
            gt2d = rw.ground_truth_2d(hits, T, K)
            _write_json(out / "gt" / "boxes2d" / f"{name}.json", gt2d)
            res = detector.detect([GTBox(g["gt_id"], g["category"], g["box"], g["occlusion"], g["truncation"])
                                   for g in gt2d], (config.width, config.height), frame_index=i,
                                  implausible_mask=rw.implausible_mask(hits))
            n_det += len(res.detections)
            _write_json(out / "detections" / f"{name}.json", res.to_json())
            _write_json(out / "gt" / "detections_eval" / f"{name}.json", res.evaluation())
            if config.write_instances:
                inst = np.where(hits.object_id >= 0, hits.object_id + 1, 0).astype(np.uint16)
                ok, buf = cv2.imencode(".png", inst)
                atomic_write_bytes(out / "gt" / "instances" / f"{name}.png", buf.tobytes())
            room = world.room_at(T[0, 3], T[1, 3])
            rec = {"index": i, "timestamp": name, "room": room.id, "scene_type": room.scene_type,
                   "visible": [g["gt_id"] for g in gt2d]}
            if tag_detector is not None:
                grey = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
                rec["apriltags"] = [{"id": d.id, "center": [round(float(v), 2) for v in d.center],
                                     "object_id": world.tags[d.id].object_id if d.id < len(world.tags) else None}
                                    for d in tag_detector.detect(grey)]
            frames_gt.append(rec)
    _write_json(out / "gt" / "frames.json", frames_gt)
    _write_json(out / "gt" / "apriltags.json", [
        {"tag_id": tg.tag_id, "family": tg.family, "object_id": tg.object_id,
         "category": world.object(tg.object_id).category, "size": tg.size,
         "T_world_tag": np.round(tg.T_world_tag, 9).tolist(),
         "corners_world": np.round(tg.corners_world(), 9).tolist()} for tg in world.tags])
    _write_json(out / "config.json", config.to_dict())
    seconds = time.perf_counter() - t_start
    return {"out_dir": str(out), "frames": config.frames, "rooms": [r.scene_type for r in world.rooms],
            "objects": len(world.objects), "relations": len(graph.relations), "apriltags": len(world.tags),
            "detections": n_det,
            "apriltag_detections": sum(len(f.get("apriltags", [])) for f in frames_gt),
            "seed": config.seed, "seconds": round(seconds, 2)}


def generate_indoor(out_dir: str | os.PathLike, rooms: list[str], frames: int, seed: int,
                    progress: bool = True, *, config: IndoorConfig | None = None) -> dict:
    """Render the default indoor RGB-D sequence (e.g. ``rooms=["office", "conference_room"]``, 60 frames) into
    ``out_dir`` (TUM RGB-D layout + ground truth + simulated detections; see the module docstring). ``config``
    (optional) overrides everything else except rooms, frames and seed. Returns a summary dict."""
    base = config or IndoorConfig()
    cfg = IndoorConfig(**{**asdict(base), "rooms": list(rooms) if rooms else list(DEFAULT_ROOMS),
                          "frames": frames, "seed": seed})
    return generate_indoor_sequence(out_dir, cfg, progress=progress)
