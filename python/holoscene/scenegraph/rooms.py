"""Rooms as nodes (system B): the space cut by the detected doors, visited by the camera.

Each door object defines a wall plane through its box centre, normal to its thin horizontal side. A point's
*cell* is its side of every door plane; each cell the camera trajectory visits is a room (numbered in order
of the first visit). An object belongs to the room of its cell, or, when the camera never entered that cell
(seen through a doorway from outside), to the room of the camera position nearest to it; a door to the room
the camera was in when it first saw it. Two rooms are adjacent (an ``adjacency`` edge with ``door`` =
the door's index) when one door separates their cells. Scene types come from the MAP parse of each room.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .model import Box3D

__all__ = ["RoomLayout", "split_rooms"]


@dataclass
class RoomLayout:
    """Room index of every object and the doors joining rooms."""

    object_room: list[int]
    n_rooms: int
    doors: list[tuple[int, int, int]] = field(default_factory=list)  # (room a, room b, door object index)


def _door_planes(boxes: list[Box3D], door_idx: list[int]) -> list[tuple[np.ndarray, np.ndarray]]:
    planes = []
    for i in door_idx:
        b = boxes[i]
        c, s = np.cos(b.yaw), np.sin(b.yaw)
        # Normal along the box's thinner horizontal axis.
        n = np.array([-s, c]) if b.size[1] < b.size[0] else np.array([c, s])
        planes.append((np.asarray(b.center[:2]), n))
    return planes


def _cells(points_xy: np.ndarray, planes) -> list[tuple[int, ...]]:
    if not planes:
        return [()] * len(points_xy)
    signs = np.stack([np.sign((points_xy - c) @ n) for c, n in planes], axis=1)
    signs[signs == 0] = 1
    return [tuple(int(v) for v in row) for row in signs]


def split_rooms(boxes: list[Box3D], categories: list[str], first_frames: list[int],
                camera_positions: np.ndarray, door_category: str = "door") -> RoomLayout:
    """Rooms from doors and the camera path (module docstring). ``first_frames[i]`` is the index into
    ``camera_positions`` (N, 3) of the frame that first saw object i."""
    cams = np.asarray(camera_positions, dtype=float).reshape(-1, 3)
    door_idx = [i for i, c in enumerate(categories) if c == door_category]
    planes = _door_planes(boxes, door_idx)
    cam_cells = _cells(cams[:, :2], planes) if len(cams) else []
    order: dict[tuple, int] = {}
    for c in cam_cells:
        order.setdefault(c, len(order))
    if not order:
        order[()] = 0
    cam_room = np.array([order[c] for c in cam_cells], dtype=int) if cam_cells else np.zeros(0, int)
    centers = np.array([b.center[:2] for b in boxes]).reshape(-1, 2)
    obj_cells = _cells(centers, planes)
    rooms = []
    for i, cell in enumerate(obj_cells):
        if i in door_idx and len(cam_room):
            rooms.append(int(cam_room[min(first_frames[i], len(cam_room) - 1)]))
        elif cell in order:
            rooms.append(order[cell])
        elif len(cams):
            rooms.append(int(cam_room[int(np.argmin(np.linalg.norm(cams[:, :2] - centers[i], axis=1)))]))
        else:
            rooms.append(0)
    doors = []
    for k, i in enumerate(door_idx):
        if not planes:
            break
        base = obj_cells[i]
        a = tuple(1 if j == k else v for j, v in enumerate(base))
        b = tuple(-1 if j == k else v for j, v in enumerate(base))
        if a in order and b in order and order[a] != order[b]:
            doors.append((order[a], order[b], i))
    return RoomLayout(rooms, len(order), doors)
