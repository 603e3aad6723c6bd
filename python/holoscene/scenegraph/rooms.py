"""Rooms as nodes (system B): the camera's path cut where the scene type changes.

Each frame's detections give a scene-type posterior under the S-AOG priors (:func:`.parse.map_parse_graph` on
the frame's candidates). :class:`RoomTracker` filters these over time with a two-state-per-type hidden Markov
model (stay with probability 1 - ``switch_probability``, else jump to another type), online (forward filter,
so the keyframe group filter can use it while frames arrive); the camera enters a new room whenever the filtered
scene type changes. An object belongs to the room it was observed in most often. Rooms of one scene type that
share an object are one room (the camera came back). Two neighbouring rooms of the same type are not told apart
(that needs the doors; docs/equations.md).

What the camera looks at is not where it stands: through a doorway it sees the next room, and the scene type
flips while the camera has not moved (error analysis of dev seeds 100-104, BENCHMARKS.md issue 11 round five).
So when frames come with depth and pose and ``floor_plan`` is on (the default: on 15 held-out apartments it got the
rooms right on 13 against 9 for the scene-type segmentation and put fewer objects in a wrong room, with relation F1
level, BENCHMARKS.md issue 11), :class:`FloorPlan` also maps the walls:
depth points in a height band above most furniture and below the ceiling (``wall_band``) are wall hits in a 2D
floor grid, the cells between camera and hit are free, and so are the cells the camera stood over. At the end
the walls are closed (:meth:`FloorPlan.closed_walls`): along the walls' two dominant directions, a line of cells
holding a straight run of wall is wall wherever it does not cross free floor wider than a doorway
(``door_gap``), so a doorway and the stretch of a dividing wall never faced become wall. The free space inside
the closed walls, eroded by ``door_clearance``, falls into room cores; free space the closed walls enclose
without a core (a small room, or one furnished along its walls) is a room too, and every cell joins the room
that reaches it first without crossing a wall. Then a frame is in the room its camera stands in, an object in
the room its centre lies in, and a room's scene type is the filter's evidence summed over the frames taken in
it: a look through a doorway adds no room. With fewer than two such rooms (one-frame sequences, no depth in the
band, a single room, a real open-plan capture) the scene-type segmentation above is used unchanged.
"""
from __future__ import annotations

import bisect
import math
from array import array
from collections import Counter
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from .._validation import check_memory
from ..config import Config, ConfigError, option
from .model import SCENE_TYPES

__all__ = ["RoomConfig", "RoomTracker", "FloorPlan"]


@dataclass
class RoomConfig(Config):
    """Settings of :class:`RoomTracker`."""

    switch_probability: float = option(0.02, gt=0, lt=1, doc="per frame, of moving to a room of another type")
    floor_probability: float = option(0.01, gt=0, lt=1, doc="per-frame scene posteriors are clipped below at this")
    floor_plan: bool = option(True, doc="rooms from the walls the depth shows (FloorPlan) when it finds >= 2, else "
                              "the scene-type segmentation (on 15 held-out apartments: rooms right 13 vs 9, relation "
                              "F1 level; BENCHMARKS.md issue 11)")
    wall_band: tuple[float, float] = option((1.6, 2.4), ge=0, doc="heights above the floor (m) where mostly walls "
                                            "are: above most furniture, below the ceiling")
    cell: float = option(0.1, gt=0, doc="floor-plan grid cell (m)")
    merge_inferred_walls: bool = option(True, doc="neighbouring plan rooms of one scene type parted by mostly "
                                        "inferred wall are one room (floor_plan)")
    door_clearance: float = option(0.5, gt=0, doc="free space this close to a wall is eroded (m): more than half "
                                   "a doorway's width, less than half a room's")
    min_room_area: float = option(1.5, gt=0, doc="eroded free space smaller than this (m^2) is no room of its own")
    pixel_stride: int = option(8, ge=1, doc="every n-th depth pixel (rows and columns) goes into the floor plan")
    door_gap: float = option(1.3, ge=0, doc="gaps in a straight wall narrower than this (m) are closed (doorways "
                             "cut rooms; 0: off)")
    wall_run: float = option(0.4, gt=0, doc="only straight runs of wall at least this long (m) close such a gap")

    def check(self) -> None:
        """``wall_band`` is (low, high) with low <= high."""
        if self.wall_band[0] > self.wall_band[1]:
            raise ConfigError("wall_band", f"must be (low, high) with low <= high, got {self.wall_band}")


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
        self.plan = FloorPlan(self.cfg) if self.cfg.floor_plan else None
        # per floor cell the camera stood in: (first frame there, summed log scene likelihood); bounded by area
        self._stood: dict[tuple[int, int], tuple[int, np.ndarray]] = {}

    def add_frame(self, scene_posterior: dict[str, float] | None, T_world_cam: np.ndarray | None = None,
                  depth: np.ndarray | None = None, K: np.ndarray | None = None) -> int:
        """Add one frame's scene posterior (None: no detections, no evidence) and, when given, its pose and depth
        (metres) for the floor plan; returns the frame's room index (of the scene-type segmentation)."""
        n = len(SCENE_TYPES)
        s = self.cfg.switch_probability
        pred = (1 - s) * self.belief + s * (1 - self.belief) / (n - 1)
        lik = None
        if scene_posterior:
            lik = np.array([max(float(scene_posterior.get(t, 0.0)), self.cfg.floor_probability) for t in SCENE_TYPES])
            pred = pred * lik
        if self.plan is not None and T_world_cam is not None:
            T = _pose(T_world_cam)
            cell = tuple(int(v) for v in np.floor(T[:2, 3] / self.cfg.cell))
            first, ev = self._stood.get(cell, (self.n_frames, np.zeros(n)))
            self._stood[cell] = (first, ev + (np.log(lik) if lik is not None else 0.0))
            if depth is not None and K is not None:
                self.plan.add_depth(depth, np.asarray(K, np.float64), T)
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

    def final_rooms(self, object_frames: list[list[int]], object_centers: list | None = None
                    ) -> tuple[list[int], list[str]]:
        """(room of each object, scene type of each room): from the floor plan when it finds two rooms or more
        and ``object_centers`` (x, y, ...) are given, else after merging same-type rooms of the scene-type
        segmentation that share an object; rooms are renumbered in order of first visit, rooms without objects
        dropped."""
        if object_centers is not None:
            if len(object_centers) != len(object_frames):
                raise ValueError(f"object_centers must hold one centre per object ({len(object_frames)}), got "
                                 f"{len(object_centers)}")
            try:
                xy = np.array([c[:2] for c in object_centers], np.float64).reshape(len(object_centers), 2)
            except (TypeError, ValueError, IndexError):
                xy = None
            if xy is None or not np.isfinite(xy).all():
                raise ValueError("object_centers must be finite (x, y, ...) points")
            planned = self._plan_rooms(object_centers)
            if planned is not None:
                return planned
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

    def _plan_rooms(self, object_centers: list) -> tuple[list[int], list[str]] | None:
        if self.plan is None or not self._stood:
            return None
        labels, n = self.plan.regions()
        if n < 2:
            return None
        cells = list(self._stood)
        where = self.plan.label_points(labels, (np.array(cells, np.float64) + 0.5) * self.cfg.cell)
        first = np.full(n, np.iinfo(np.int64).max)
        evidence = np.zeros((n, len(SCENE_TYPES)))
        for c, r in zip(cells, where):
            if r >= 0:
                f, ev = self._stood[c]
                first[r] = min(first[r], f)
                evidence[r] += ev
        if self.cfg.merge_inferred_walls:
            labels = self._merge_same_type(labels, n, evidence, first)
        centers = np.array([[float(c[0]), float(c[1])] for c in object_centers]).reshape(-1, 2)
        raw = self.plan.label_points(labels, centers) if len(centers) else np.zeros(0, np.int64)
        if (raw < 0).any():
            return None
        used = sorted(set(raw.tolist()), key=lambda r: (first[r], r))  # unvisited rooms (seen only) come last
        order = {r: k for k, r in enumerate(used)}
        # a room the camera never stood in (seen through its door only) has no evidence: MAP on its objects decides
        return [order[int(r)] for r in raw], [SCENE_TYPES[int(np.argmax(evidence[r]))] if evidence[r].any() else None
                                              for r in used]

    def _merge_same_type(self, labels: np.ndarray, n: int, evidence: np.ndarray, first: np.ndarray) -> np.ndarray:
        """Neighbouring plan rooms of one scene type (by the frames stood in them) whose shared boundary is mostly
        inferred wall (a closed line, not wall the depth hit: e.g. a line carried on from a cupboard's front across
        a room seen little) are one room; the merged room keeps the evidence and first visit of both."""
        # the rooms' labels meet somewhere inside a wall's closed band: wall hit within a cell of it counts
        raw_wall = ndimage.binary_dilation((self.plan.hits >= 2) & (self.plan.hits > self.plan.free),
                                           structure=np.ones((3, 3), bool))
        kinds = [int(np.argmax(evidence[r])) if evidence[r].any() else -1 for r in range(n)]
        cross = np.ones((3, 3), bool)
        for a in range(n):
            for b in range(a + 1, n):
                if kinds[a] < 0 or kinds[a] != kinds[b]:
                    continue
                A, B = labels == a, labels == b
                edge = ((A & ndimage.binary_dilation(B, structure=cross))
                        | (B & ndimage.binary_dilation(A, structure=cross)))
                if edge.any() and raw_wall[edge].mean() < 0.5:
                    labels = np.where(B, a, labels)
                    evidence[a] += evidence[b]
                    first[a] = min(first[a], first[b])
        return labels


def _pose(T_world_cam) -> np.ndarray:
    T = np.asarray(T_world_cam, np.float64)
    if T.shape != (4, 4) or not np.isfinite(T).all():
        raise ValueError(f"T_world_cam must be a finite 4x4 pose, got shape {T.shape}"
                         + ("" if T.shape != (4, 4) else " with NaN/inf"))
    return T


class FloorPlan:
    """Wall hits and free floor cells of a 2D grid (z up, floor at z = 0), grown as the camera goes; rooms by
    eroding the free space (module docstring)."""

    def __init__(self, config: RoomConfig | None = None) -> None:
        self.cfg = config or RoomConfig()
        self.origin = np.zeros(2, np.int64)  # grid index of cell (0, 0) of the arrays
        self.hits = np.zeros((0, 0), np.int32)
        self.free = np.zeros((0, 0), np.int32)
        self.stood = np.zeros((0, 0), np.int32)  # frames the camera stood over a cell: free floor too

    def _cells(self, xy: np.ndarray) -> np.ndarray:
        return np.floor(xy / self.cfg.cell).astype(np.int64)

    def _fit(self, ij: np.ndarray) -> np.ndarray:
        """Grow the arrays to hold cells ``ij`` (N, 2); returns the indices into the arrays."""
        lo, hi = ij.min(axis=0), ij.max(axis=0) + 1
        if self.hits.size:
            lo, hi = np.minimum(lo, self.origin), np.maximum(hi, self.origin + self.hits.shape)
        if not self.hits.size or (lo < self.origin).any() or (hi > self.origin + self.hits.shape).any():
            pad = 20  # cells of slack each side, so the arrays grow a few times per room, not every frame
            lo, hi = lo - pad, hi + pad
            shape = tuple(int(v) for v in hi - lo)
            check_memory("FloorPlan: the poses' and depth's extent", 3 * 4 * float(shape[0]) * float(shape[1]))
            h, f, c = (np.zeros(shape, np.int32) for _ in range(3))
            if self.hits.size:
                a = self.origin - lo
                sl = (slice(a[0], a[0] + self.hits.shape[0]), slice(a[1], a[1] + self.hits.shape[1]))
                h[sl], f[sl], c[sl] = self.hits, self.free, self.stood
            self.hits, self.free, self.stood, self.origin = h, f, c, lo
        return ij - self.origin

    def add_depth(self, depth: np.ndarray, K: np.ndarray, T_world_cam: np.ndarray) -> None:
        """Wall hits of one depth image (metres, NaN/0 invalid) and the free cells on the way to them."""
        depth, K, T_world_cam = np.asarray(depth), np.asarray(K, np.float64), _pose(T_world_cam)
        if depth.ndim != 2:
            raise ValueError(f"depth must have shape (H, W), got {depth.shape}")
        if K.shape != (3, 3) or not np.isfinite(K).all() or not (K[0, 0] > 0 and K[1, 1] > 0):
            raise ValueError(f"K must be a finite 3x3 pinhole matrix with fx, fy > 0, got {K.tolist()}")
        st = self.cfg.pixel_stride
        d = np.asarray(depth, np.float64)[::st, ::st]
        v, u = np.mgrid[0:depth.shape[0]:st, 0:depth.shape[1]:st]
        ok = np.isfinite(d) & (d > 0)
        if not ok.any():
            return
        z, u, v = d[ok], u[ok], v[ok]
        pc = np.stack([(u - K[0, 2]) * z / K[0, 0], (v - K[1, 2]) * z / K[1, 1], z], axis=1)
        pw = pc @ T_world_cam[:3, :3].T + T_world_cam[:3, 3]
        lo, hi = self.cfg.wall_band
        wall = pw[(pw[:, 2] >= lo) & (pw[:, 2] <= hi), :2]
        cam = T_world_cam[:2, 3]
        if not len(wall):
            c = self._fit(self._cells(cam[None]))[0]
            self.stood[c[0], c[1]] += 1
            return
        # per frame a cell is hit or crossed once: many pixels see one wall cell, many rays cross the cells near
        # the camera; one ray per hit cell (to its centre) is the frame's free space at this grid's resolution
        hit_ij = np.unique(self._cells(wall), axis=0)
        ends = (hit_ij + 0.5) * self.cfg.cell
        length = np.linalg.norm(ends - cam, axis=1)
        n_steps = math.ceil(max(float(length.max()), self.cfg.cell) / self.cfg.cell)
        check_memory("FloorPlan.add_depth: the rays to the depth's wall hits", 3 * 8 * 2 * float(len(hit_ij)) * n_steps)
        steps = np.arange(0.0, 1.0, self.cfg.cell / max(float(length.max()), self.cfg.cell))
        ray = cam + steps[None, :, None] * (ends - cam)[:, None, :]  # (hit cells, steps, 2)
        before_hit = (steps[None, :] * length[:, None] < length[:, None] - self.cfg.cell).reshape(-1)
        ray_ij = np.unique(self._cells(ray.reshape(-1, 2)[before_hit]), axis=0)
        idx = self._fit(np.concatenate([hit_ij, ray_ij, self._cells(cam[None])]))
        a, b = idx[:len(hit_ij)], idx[len(hit_ij):len(hit_ij) + len(ray_ij)]
        self.hits[a[:, 0], a[:, 1]] += 1
        self.free[b[:, 0], b[:, 1]] += 1
        self.stood[idx[-1, 0], idx[-1, 1]] += 1

    def wall_direction(self, wall: np.ndarray) -> float:
        """The walls' dominant direction (radians in [0, pi/2)): the angle whose two perpendicular projections of
        the wall cells are sharpest (most cells in fewest lines; rooms are mostly rectangles)."""
        ij = np.argwhere(wall).astype(np.float64)
        if len(ij) < 2:
            return 0.0
        best, best_score = 0.0, -1.0
        for a in np.radians(np.arange(0.0, 90.0, 1.0)):
            score = 0.0
            for u in ((math.cos(a), math.sin(a)), (-math.sin(a), math.cos(a))):
                counts = np.bincount(np.floor(ij @ np.array(u) - (ij @ np.array(u)).min()).astype(np.int64))
                score += float((counts.astype(np.float64) ** 2).sum())
            if score > best_score:
                best, best_score = float(a), score
        return best

    def closed_walls(self, wall: np.ndarray, known_free: np.ndarray) -> np.ndarray:
        """``wall`` with its lines closed: along the walls' two directions, a line of cells that holds a
        straight run of wall at least ``wall_run`` long is wall everywhere but where it crosses a stretch of free
        floor at least ``door_gap`` long. A doorway, and the stretch of a dividing wall the camera never faced
        (no hit, no free ray), become wall, so that rooms are cut where the camera passes a doorway; a door
        leaf or a shelf face inside a room closes nothing (free floor on both sides of it is wider)."""
        a = self.wall_direction(wall)
        n = max(int(round(self.cfg.door_gap / self.cfg.cell)), 1)
        m = max(int(round(self.cfg.wall_run / self.cfg.cell)), 1)
        ij = np.indices(wall.shape).reshape(2, -1).T.astype(np.float64)
        out = wall.copy()
        for ang in (a, a + math.pi / 2):
            # the grid resampled so that lines along ``ang`` are rows (nearest cell; identity at 0 and 90 deg)
            pos = np.rint(ij @ np.array([math.cos(ang), math.sin(ang)])).astype(np.int64)
            line = np.rint(ij @ np.array([-math.sin(ang), math.cos(ang)])).astype(np.int64)
            pos -= pos.min()
            line -= line.min()
            shape = (int(line.max()) + 1, int(pos.max()) + 1)
            W, F, hit = np.zeros(shape, bool), np.zeros(shape, bool), np.zeros(shape, bool)
            np.logical_or.at(W, (line, pos), wall.reshape(-1))
            np.logical_or.at(F, (line, pos), known_free.reshape(-1))
            hit[line, pos] = True
            # resampled cells no grid cell fell in (at oblique angles) take their row neighbours' value
            gap = np.ones((1, 3), bool)
            W |= ndimage.binary_closing(W, structure=gap) & ~hit
            F |= ndimage.binary_closing(F, structure=gap) & ~hit
            W |= np.roll(W, 1, axis=0)  # a wall's two faces fall in neighbouring lines (an oblique wall's cells too)
            # an opening is free across the line's width too: a doorway is, while beside an oblique wall seen in
            # part the line's cells alternate between a room's floor and the wall
            F &= ~W
            F &= np.roll(F, 1, axis=0) & np.roll(F, -1, axis=0)
            has_run = ndimage.binary_opening(W, structure=np.ones((1, m), bool)).any(axis=1)
            closed = has_run[:, None] & ~ndimage.binary_opening(F, structure=np.ones((1, n), bool))
            out |= closed[line, pos].reshape(wall.shape)
        return out

    def regions(self) -> tuple[np.ndarray, int]:
        """(room label of every grid cell, -1 where no room reaches; number of rooms)."""
        if not self.hits.size:
            return np.zeros((0, 0), np.int64), 0
        wall = (self.hits >= 2) & (self.hits > self.free)
        if self.cfg.door_gap > 0:
            wall = self.closed_walls(wall, ((self.free > 0) | (self.stood > 0)) & ~wall)
        free = ((self.free > 0) | (self.stood > 0)) & ~wall
        core = ndimage.distance_transform_edt(free) * self.cfg.cell > self.cfg.door_clearance
        labels, n = ndimage.label(core, structure=np.ones((3, 3)))
        if n == 0:
            return np.full(self.hits.shape, -1, np.int64), 0
        area = ndimage.sum(core, labels, index=np.arange(1, n + 1)) * self.cfg.cell ** 2
        keep = np.flatnonzero(area >= self.cfg.min_room_area) + 1
        remap = np.zeros(n + 1, np.int64)
        remap[keep] = np.arange(1, len(keep) + 1)
        labels = remap[labels]
        # a wall seen with gaps is thickened by a cell: free space must not leak through it
        passable = ~ndimage.binary_dilation(wall, structure=np.ones((3, 3)))
        if self.cfg.door_gap > 0:
            # free space the closed walls enclose without a core in it is a room too: a small room, or one
            # furnished along its walls, whose free space erodes away
            parts, k = ndimage.label(free & passable)
            if k:
                size = ndimage.sum(np.ones_like(parts), parts, index=np.arange(1, k + 1)) * self.cfg.cell ** 2
                has_core = np.zeros(k + 1, bool)
                has_core[np.unique(parts[labels > 0])] = True
                for q in np.flatnonzero((size >= self.cfg.min_room_area) & ~has_core[1:]) + 1:
                    labels[parts == q] = labels.max() + 1
        n_rooms = int(labels.max())
        if not n_rooms:
            return np.full(self.hits.shape, -1, np.int64), 0
        # every cell joins the room that reaches it first without crossing a wall, and cells that none reaches
        # the nearest room
        for _ in range(sum(labels.shape)):
            grown = ndimage.grey_dilation(labels, size=(3, 3))
            new = (labels == 0) & passable & (grown > 0)
            if not new.any():
                break
            labels[new] = grown[new]
        _, (ii, jj) = ndimage.distance_transform_edt(labels == 0, return_indices=True)
        return labels[ii, jj] - 1, n_rooms

    def label_points(self, labels: np.ndarray, xy: np.ndarray) -> np.ndarray:
        """Room label of each point (N, 2), from :meth:`regions`' labels; points off the grid take the nearest
        cell's."""
        ij = self._cells(np.asarray(xy, np.float64).reshape(-1, 2)) - self.origin
        ij = np.clip(ij, 0, np.array(labels.shape) - 1)
        return labels[ij[:, 0], ij[:, 1]]

