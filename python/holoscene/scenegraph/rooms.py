"""Rooms as nodes (system B): the camera's path cut where the scene type changes.

Each frame's detections give a scene-type posterior under the S-AOG priors (:func:`.parse.map_parse_graph` on
the frame's candidates). :class:`RoomTracker` filters these over time with a two-state-per-type hidden Markov
model (stay with probability 1 - ``switch_probability``, else jump to another type), online (forward filter,
so the keyframe group filter can use it while frames arrive); the camera enters a new room whenever the filtered
scene type changes. An object belongs to the room it was observed in most often. Rooms of one scene type that
share an object are one room (the camera came back). Two neighbouring rooms of the same type are not told apart
(that needs the doors; docs/equations.md).
"""
from __future__ import annotations

import bisect
import math
from array import array
from collections import Counter
from dataclasses import dataclass

import numpy as np

from ..config import Config, option
from .model import SCENE_TYPES

__all__ = ["RoomConfig", "RoomTracker"]


@dataclass
class RoomConfig(Config):
    """Settings of :class:`RoomTracker`."""

    switch_probability: float = option(0.02, gt=0, lt=1, doc="per frame, of moving to a room of another type")
    floor_probability: float = option(0.01, gt=0, lt=1, doc="per-frame scene posteriors are clipped below at this")


class RoomTracker:
    """Online room segmentation (module docstring)."""

    def __init__(self, config: RoomConfig | None = None) -> None:
        self.cfg = config or RoomConfig()
        self.belief = np.full(len(SCENE_TYPES), 1.0 / len(SCENE_TYPES))
        # The room of each frame as runs (the frame where a run starts, its room): the camera changes rooms
        # rarely, so a long run keeps a few bytes per room change instead of one entry per frame.
        self._run_start = array("q")
        self._run_room = array("q")
        self.n_frames = 0
        self.room_type: list[str] = []
        self._current = -1

    def add_frame(self, scene_posterior: dict[str, float] | None) -> int:
        """Add one frame's scene posterior (None: no detections, no evidence); returns the frame's room index."""
        n = len(SCENE_TYPES)
        s = self.cfg.switch_probability
        pred = (1 - s) * self.belief + s * (1 - self.belief) / (n - 1)
        if scene_posterior:
            lik = np.array([max(float(scene_posterior.get(t, 0.0)), self.cfg.floor_probability) for t in SCENE_TYPES])
            pred = pred * lik
        self.belief = pred / pred.sum()
        best = SCENE_TYPES[int(np.argmax(self.belief))]
        if self._current < 0 or (scene_posterior and best != self.room_type[self._current]):
            self.room_type.append(best)
            self._current = len(self.room_type) - 1
        if not self._run_room or self._run_room[-1] != self._current:
            self._run_start.append(self.n_frames)
            self._run_room.append(self._current)
        self.n_frames += 1
        return self._current

    def room_at(self, frame: int) -> int:
        """Room of frame ``frame`` (0 <= frame < n_frames)."""
        return self._run_room[bisect.bisect_right(self._run_start, frame) - 1]

    @property
    def frame_room(self) -> list[int]:
        """The room of every frame so far (expanded from the runs)."""
        return [self.room_at(f) for f in range(self.n_frames)]

    def room_of(self, frames: list[int]) -> int:
        """Room most of ``frames`` (frame indices in arrival order) were in."""
        rooms = Counter(self.room_at(f) for f in frames if 0 <= f < self.n_frames)
        return rooms.most_common(1)[0][0] if rooms else max(self._current, 0)

    def final_rooms(self, object_frames: list[list[int]]) -> tuple[list[int], list[str]]:
        """(room of each object, scene type of each room) after merging same-type rooms that share an object;
        rooms are renumbered in order of first visit, rooms without objects dropped."""
        n = max(len(self.room_type), 1)
        parent = list(range(n))

        def find(a: int) -> int:
            while parent[a] != a:
                a = parent[a] = parent[parent[a]]
            return a

        types = self.room_type or [SCENE_TYPES[0]]
        for frames in object_frames:
            seen = sorted({self.room_at(f) for f in frames if 0 <= f < self.n_frames})
            for a in seen:
                for b in seen:
                    if a < b and types[a] == types[b]:
                        parent[find(b)] = find(a)
        raw = [find(self.room_of(fr)) for fr in object_frames]
        order: dict[int, int] = {}
        for r in sorted(set(raw)):
            order[r] = len(order)
        return [order[r] for r in raw], [types[r] for r in sorted(order)]
