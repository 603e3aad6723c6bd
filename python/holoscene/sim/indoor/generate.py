"""Simulated indoor RGB-D sequences (system B test data): a multi-room building from the scene grammar,
rendered by the ray caster along a smooth camera trajectory, written in the TUM RGB-D layout with full ground
truth (objects, relations, scene graph, per-frame rooms, 2D boxes, instance masks, AprilTags) and simulated
detections.

Output directory::

    rgb/<t>.png depth/<t>.png rgb.txt depth.txt groundtruth.txt intrinsics.json   (TUM RGB-D, factor 5000)
    gt_graph.json                 global scene graph (holoscene.scene_graph v1)
    detections/<t>.json           simulated detector output: [{category, score, box [x0, y0, x1, y1]}]
    gt/frames.json                per frame: index, timestamp, room, scene type, visible object ids
    gt/boxes2d/<t>.json           2D ground truth per frame (gt_id, category, box, occlusion, truncation)
    gt/detections_eval/<t>.json   which detection came from which GT object (evaluation only)
    gt/instances/<t>.png          uint16 instance image: object instance (attributes.instance) or 0
    gt/apriltags.json             tag id -> object, family, size, world corners
    tag_map.json                  the tag registry a building keeps: tag id -> category of what it is fixed to
    config.json                   the IndoorConfig used

Only ground truth and simulated sensors are written here; the real AprilTag detector runs on the written
sequence in :mod:`holoscene.pipelines.indoor_tags` (``tags/<t>.json``, evaluated against ``gt/apriltags.json``).
"""
from __future__ import annotations

import os
import time
import dataclasses
from pathlib import Path

import numpy as np

from ...io.atomic import atomic_directory
from ..detector import GTBox, SimulatedDetector
from ..sequence import frame_range
from .config import DEFAULT_ROOMS, IndoorConfig
from .labels import apriltags_gt, frame_record, instance_image
from .render import RenderedWorld, build_render_world
from .trajectory import camera_trajectory
from .world import build_world
from .writer import IndoorSequenceWriter

__all__ = ["generate_indoor", "generate_indoor_sequence"]


def generate_indoor_sequence(out_dir: str | os.PathLike, config: IndoorConfig, progress: bool = True) -> dict:
    """Generate and write one sequence; returns a summary dict."""
    t_start = time.perf_counter()
    world = build_world(config.rooms, config.seed)
    rw: RenderedWorld = build_render_world(world)
    graph = world.to_scene_graph()
    K = config.intrinsics.K
    traj_rng = np.random.default_rng([config.seed, 1])
    positions, poses = camera_trajectory(world, config.frames, traj_rng, config.camera_height,
                                         config.views_per_room, config.trajectory,
                                         config.max_step, config.max_turn_deg)
    step = float(np.linalg.norm(np.diff(positions[:, :2], axis=0), axis=1).mean()) if config.frames > 1 else 0.0
    dt = max(step / config.speed, 1.0 / 30.0)
    detector = SimulatedDetector(dataclasses.replace(config.detector, seed=config.detector.seed + 7919 * config.seed))
    frames_gt = []
    n_det = 0
    # All or nothing: written into a temporary folder beside out_dir, moved into it at the end.
    with atomic_directory(out_dir) as tmp, IndoorSequenceWriter(tmp, config.intrinsics) as writer:
        writer.write_graph(graph)
        for i in frame_range(config.frames, "indoor frames", progress):
            T = poses[i]
            t = config.start_time + i * dt
            rng = np.random.default_rng([config.seed, 2, i])
            hits = rw.scene.cast_camera(K, T, config.width, config.height)
            rgb = rw.shade(hits, T, rng, config.pixel_noise)
            depth = rw.sensor_depth(hits, T, K, config.depth_noise, rng)
            name = writer.add_frame(t, rgb, depth, T)
            gt2d = rw.ground_truth_2d(hits, T, K)
            writer.write_boxes2d(name, gt2d)
            res = detector.detect([GTBox(g["gt_id"], g["category"], g["box"], g["occlusion"], g["truncation"])
                                   for g in gt2d], (config.width, config.height), frame_index=i,
                                  implausible_mask=rw.implausible_mask(hits))
            n_det += len(res.detections)
            writer.write_detections(name, res)
            if config.write_instances:
                writer.write_instances(name, instance_image(hits.object_id))
            frames_gt.append(frame_record(i, name, world.room_at(T[0, 3], T[1, 3]), gt2d))
        writer.write_frames(frames_gt)
        writer.write_apriltags(apriltags_gt(world))
        writer.write_tag_map(apriltags_gt(world))
        writer.write_config(config.to_dict())
    seconds = time.perf_counter() - t_start
    return {"out_dir": str(Path(out_dir)), "frames": config.frames, "rooms": [r.scene_type for r in world.rooms],
            "objects": len(world.objects), "relations": len(graph.relations), "apriltags": len(world.tags),
            "detections": n_det, "seed": config.seed, "seconds": round(seconds, 2)}


def generate_indoor(out_dir: str | os.PathLike, rooms: list[str], frames: int, seed: int,
                    progress: bool = True, *, config: IndoorConfig | None = None) -> dict:
    """Render the default indoor RGB-D sequence (e.g. ``rooms=["office", "conference_room"]``, 60 frames) into
    ``out_dir`` (TUM RGB-D layout + ground truth + simulated detections; see the module docstring). ``config``
    (optional) overrides everything else except rooms, frames and seed. Returns a summary dict."""
    base = config or IndoorConfig()
    cfg = dataclasses.replace(base, rooms=list(rooms) if rooms else list(DEFAULT_ROOMS), frames=frames, seed=seed)
    return generate_indoor_sequence(out_dir, cfg, progress=progress)
