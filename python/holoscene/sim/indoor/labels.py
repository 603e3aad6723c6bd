"""Ground truth of the indoor sequence beyond the scene graph (:meth:`IndoorWorld.to_scene_graph`) and the
per-frame 2D boxes (:meth:`RenderedWorld.ground_truth_2d`): the per-frame record of ``gt/frames.json``, the
instance image of ``gt/instances/<t>.png`` and the AprilTag table of ``gt/apriltags.json``."""
from __future__ import annotations

import numpy as np

from .world import IndoorWorld, Room

__all__ = ["frame_record", "instance_image", "apriltags_gt"]


def frame_record(index: int, timestamp: str, room: Room, boxes2d: list[dict]) -> dict:
    """One entry of ``gt/frames.json``: frame index, timestamp, the camera's room and its scene type, the ids of
    the objects in view (those with a 2D box)."""
    return {"index": index, "timestamp": timestamp, "room": room.id, "scene_type": room.scene_type,
            "visible": [g["gt_id"] for g in boxes2d]}


def instance_image(object_id: np.ndarray) -> np.ndarray:
    """uint16 instance image from the ray caster's object ids: object index + 1 (attributes.instance), 0 for
    structure and sky."""
    return np.where(object_id >= 0, object_id + 1, 0).astype(np.uint16)


def apriltags_gt(world: IndoorWorld) -> list[dict]:
    """``gt/apriltags.json``: per tag its id, family, object, size and world pose / black-square corners."""
    return [{"tag_id": tg.tag_id, "family": tg.family, "object_id": tg.object_id,
             "category": world.object(tg.object_id).category, "size": tg.size,
             "T_world_tag": np.round(tg.T_world_tag, 9).tolist(),
             "corners_world": np.round(tg.corners_world(), 9).tolist()} for tg in world.tags]
