"""The camera path of an indoor sequence: a 2D free-space grid over the building, grid paths between
viewpoints, and the smooth trajectory through all rooms (:func:`camera_trajectory`)."""
from __future__ import annotations

import heapq
import itertools
import math

import numpy as np

from ..._validation import check_memory
from ..geometry import look_at
from .world import WALL_THICKNESS, IndoorWorld

__all__ = ["camera_trajectory", "explore_frames_needed", "occupancy_grid", "grid_path", "clearance_map"]

FRAMES_PER_VIEW = 12  # explore, frame-budget pace: frames one view needs (walk there, turn, stand): views per room
STAND_SHARE = 0.5  # explore, frame-budget pace: standing time at the views, as a share of the walking time
STAND_FRAMES = 5  # explore, hand-held pace: frames the camera stands still at each view
DENSE_STEP = 0.001  # explore: sampling of the path parameter (m) when pacing the frames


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


def _front_normal(o) -> np.ndarray:
    """World xy unit normal of an object's front (its local -y: shelves and cabinets open there, wall-placed
    furniture turns its back to the wall)."""
    return np.array([math.sin(o.yaw), -math.cos(o.yaw)])


def _blocked(free: np.ndarray, cell, a: np.ndarray, b: np.ndarray, stop: float) -> float:
    """Share of the sight line a -> b (xy), up to ``stop`` metres before b, that crosses occupied cells."""
    d = float(np.linalg.norm(b - a))
    n = int(max(d - stop, 0.0) / 0.1)
    if n <= 0:
        return 0.0
    pts = a + (b - a) * (np.arange(1, n + 1) * 0.1 / d)[:, None]
    return float(np.mean([not free[cell(p)] for p in pts]))


def camera_trajectory(world: IndoorWorld, n_frames: int, rng: np.random.Generator, height: float = 1.35,
                      views_per_room: int = 3, mode: str = "furniture", max_step: float | None = None,
                      max_turn_deg: float = 5.0) -> tuple[np.ndarray, np.ndarray]:
    """Smooth camera path through all rooms (room by room, through the doorways), looking at furniture.
    Returns (positions (N, 3), T_world_cam (N, 4, 4)) with N = n_frames.

    ``mode="furniture"`` (default): ``views_per_room`` viewpoints per room, aimed at the largest furniture from
    about 2.3 m, in any direction, frames equally spaced along the path whatever the step (shelves along a wall
    the path never faces stay unseen).

    ``mode="scan"``: in each room an inward-looking walk round an ellipse about the middle (three quarters of
    it), aimed at the furniture across the room, plus a view of each piece it would not face, frames along the
    path as on the furniture path but slower in sharp bends (:mod:`.scan_path`):
    every wall and what stands against it faced from the front, stepping up to 1.8x as far as the furniture
    path for the same frames.

    ``mode="explore"``: a scanning walk that faces the room's door leaves and pieces of furniture from in front
    (where shelves and cabinets open) with a clear line of sight, at 1.6-2.6 m by size, aimed at the middle
    height, standing a while at each - how a person scans an apartment for a map. Its pace:

    - ``max_step=None`` (frame-budget pace, the scene-graph benchmark's): as many views a room as the frames
      allow (``FRAMES_PER_VIEW`` a view, at least ``views_per_room``), frames spread over walking, standing and
      turning time whatever the step (three rooms in 240 frames: up to 0.14-0.21 m and 12-20 deg a frame);
    - ``max_step`` set (hand-held pace): at most ``max_step`` metres and ``max_turn_deg`` degrees between
      frames, ``STAND_FRAMES`` frames standing at each view; when the frames are too few to face everything at
      that pace each room gets only its first k views in priority order (doors - their tags name the rooms -
      then furniture by footprint), the largest k that fits; with even one view a room too many, the walk stops
      where the frames run out (rooms in order). :func:`explore_frames_needed` says how many it needs."""
    if mode not in ("furniture", "explore", "scan"):
        raise ValueError(f"mode must be 'furniture', 'explore' or 'scan', got {mode!r}")
    if isinstance(n_frames, bool) or not isinstance(n_frames, (int, np.integer)) or n_frames < 1:
        raise ValueError(f"n_frames must be an integer >= 1, got {n_frames!r}")
    check_memory("n_frames", n_frames * 19 * 8.0)  # the (N, 3) positions and (N, 4, 4) poses
    if max_step is not None and not (0 < max_step < math.inf and 0 < max_turn_deg <= 180):
        raise ValueError(f"max_step must be finite > 0 and max_turn_deg in (0, 180], got {max_step}, {max_turn_deg}")
    grid = _Grid(world)
    if mode == "scan":
        from .scan_path import scan_path

        return scan_path(world, grid, n_frames, height)
    if mode == "furniture":
        waypoints, views = _waypoints(world, grid, rng, lambda targets: views_per_room, mode)
        return _furniture_path(grid, waypoints, n_frames, height)
    if max_step is None:
        budget = n_frames // (FRAMES_PER_VIEW * len(world.rooms))
        waypoints, views = _waypoints(world, grid, rng,
                                      lambda targets: max(views_per_room, min(len(targets), budget)), mode)
        return _budget_path(grid, waypoints, views, n_frames, height)
    positions, poses, _ = _explore(world, grid, rng, n_frames, height, max_step, max_turn_deg)
    return positions, poses


def explore_frames_needed(world: IndoorWorld, rng: np.random.Generator, max_step: float = 0.05,
                          max_turn_deg: float = 5.0, height: float = 1.35) -> int:
    """Frames the explore walk needs to face every door leaf and piece of furniture at the capped pace (with
    fewer, :func:`camera_trajectory` drops the least informative views)."""
    return _explore(world, _Grid(world), rng, None, height, max_step, max_turn_deg)[2]


def _explore(world, grid, rng, n_frames, height, max_step, max_turn_deg):
    """The explore walk with the most views a room (k, the same in every room) whose capped pace fits in
    ``n_frames`` (binary search; k = 1 if none fits): (positions, poses, frames that k needs)."""
    state = rng.bit_generator.state
    turn = math.radians(max_turn_deg)

    def walk(k):
        rng.bit_generator.state = state
        waypoints, views = _waypoints(world, grid, rng, lambda targets: min(len(targets), k), "explore")
        return _explore_path(grid, waypoints, views, n_frames, height, max_step, turn)

    lo, hi = 1, max(len(_targets(world, room, "explore")) for room in world.rooms)
    best = walk(hi)
    if n_frames is not None and best[2] > n_frames:
        best_k = 1
        while lo < hi:
            mid = (lo + hi + 1) // 2
            cand = walk(mid)
            if cand[2] <= n_frames:
                lo, best, best_k = mid, cand, mid
            else:
                hi = mid - 1
        if best[2] > n_frames or best_k != lo:
            best = walk(lo)
    return best


class _Grid:
    """The building's free-space grid with its clearance and cell <-> point conversions."""

    def __init__(self, world: IndoorWorld):
        self.free, self.origin, self.res = occupancy_grid(world)
        self.clear = clearance_map(self.free)

    def cell(self, p):
        ny, nx = self.free.shape
        return (int(np.clip((p[1] - self.origin[1]) / self.res, 0, ny - 1)),
                int(np.clip((p[0] - self.origin[0]) / self.res, 0, nx - 1)))

    def centre(self, c):
        return self.origin + (np.array([c[1], c[0]]) + 0.5) * self.res


def _targets(world: IndoorWorld, room, mode: str) -> list:
    """What the views of a room aim at, in priority order (explore: doors first, then by footprint)."""
    furniture = [o for o in world.objects if o.supporter is None and o.category != "door"]
    objs = [o for o in furniture if o.room == room.id] or furniture
    if mode == "explore":  # chairs stand at the tables and desks it faces; door leaves carry AprilTags
        objs = [o for o in objs if o.category != "chair"] or objs
        objs = objs + [o for o in world.objects if o.category == "door" and o.room == room.id]
    targets = sorted(objs, key=lambda o: -(o.box().size[0] * o.box().size[1]))
    if mode == "explore":
        targets = sorted(targets, key=lambda o: o.category != "door")
    return targets


def _waypoints(world: IndoorWorld, grid: _Grid, rng: np.random.Generator, n_views_of, mode: str):
    """Viewpoints per room (``n_views_of(targets)`` of them) in visiting order, and the doorway points between
    the rooms: ([(xy, focus xyz)], [is a view]). """
    free, clear, cell, centre = grid.free, grid.clear, grid.cell, grid.centre
    waypoints: list[tuple[np.ndarray, np.ndarray]] = []  # (xy, focus xyz)
    views: list[bool] = []  # per waypoint: a viewpoint (the explore walk stands there a while), not a doorway
    for i, room in enumerate(world.rooms):
        cells = _room_cells(grid, room)
        chosen: list = []
        targets = _targets(world, room, mode)
        n_views = n_views_of(targets)
        for k in range(n_views):
            tgt = targets[k % len(targets)]
            tb = tgt.box()
            tc = tb.center
            want = 2.3 if mode == "furniture" else float(np.clip(1.4 + 0.5 * max(tb.size[0], tb.size[1]), 1.6, 2.6))
            best, best_s = None, -math.inf
            for j in rng.choice(len(cells), size=min(len(cells), 60), replace=False):
                p = centre(cells[j])
                d = float(np.linalg.norm(p - tc[:2]))
                spread = min([np.linalg.norm(p - q) for q, _ in chosen] + [3.0])
                s = -abs(d - want) + 0.5 * spread + 0.05 * clear[cells[j]]
                if mode == "explore":
                    facing = float(np.dot((p - tc[:2]) / max(d, 1e-6), _front_normal(tgt)))
                    facing = abs(facing) if tgt.category == "door" else facing  # a leaf has two faces
                    s += 1.0 * facing - 3.0 * _blocked(free, cell, p, tc[:2], 0.5 * max(tb.size[0], tb.size[1]) + 0.4)
                if s > best_s:
                    best, best_s = p, s
            focus_z = min(tb.top, 1.1) if mode == "furniture" else float(np.clip(0.5 * tb.top, 0.4, 1.0))
            chosen.append((best, np.array([tc[0], tc[1], focus_z])))
        # Visit order: the shortest tour from where the camera enters (previous doorway) to the next doorway.
        entry = waypoints[-1][0] if waypoints else None
        exit_ = None
        if i + 1 < len(world.rooms):
            d_next = next(d for d in world.doors if d["rooms"] == [room.id, world.rooms[i + 1].id])
            exit_ = np.array([d_next["x"] - 0.7, 0.5 * (d_next["y"][0] + d_next["y"][1])])
        best_order, best_len = None, math.inf
        orders = itertools.permutations(range(len(chosen))) if len(chosen) <= 7 else [_greedy_order(chosen, entry)]
        for order in orders:
            seq = ([entry] if entry is not None else []) + [chosen[j][0] for j in order] + (
                [exit_] if exit_ is not None else [])
            length = sum(float(np.linalg.norm(a - b)) for a, b in zip(seq[:-1], seq[1:]))
            if length < best_len - 1e-9:
                best_order, best_len = order, length
        waypoints += [chosen[j] for j in best_order]
        views += [True] * len(best_order)
        if i + 1 < len(world.rooms):
            door = next(d for d in world.doors if d["rooms"] == [room.id, world.rooms[i + 1].id])
            yc = 0.5 * (door["y"][0] + door["y"][1])
            nxt = world.rooms[i + 1]
            ahead = np.array([nxt.x0 + 0.6 * (nxt.x1 - nxt.x0), 0.5 * (nxt.y0 + nxt.y1), 0.9])
            waypoints.append((np.array([door["x"] - 0.7, yc]), np.array([door["x"] + 2.0, yc, 1.1])))
            waypoints.append((np.array([door["x"] + 0.7, yc]), ahead))
            views += [False, False]
    return waypoints, views


def _room_cells(grid: _Grid, room) -> list:
    """Free cells of a room with 0.3 m clearance at least 0.5 m inside its walls (fewer constraints if none)."""
    free, clear, centre = grid.free, grid.clear, grid.centre
    cells = [(r, c) for r, c in zip(*np.nonzero(free & (clear >= 3))) if room.contains(*centre((r, c)), margin=-0.5)]
    if not cells:
        cells = [(r, c) for r, c in zip(*np.nonzero(free)) if room.contains(*centre((r, c)))]
    return cells or [grid.cell(room.center)]


def _connect(grid: _Grid, waypoints: list):
    """The waypoints joined by grid paths, smoothed: (points (M, 2), arc length at each, waypoint indices)."""
    free, cell = grid.free, grid.cell
    pts, focus_at = [waypoints[0][0]], [0]
    for (a, _), (b, _) in zip(waypoints[:-1], waypoints[1:]):
        path = grid_path(free, cell(a), cell(b), grid.clear) if free[cell(a)] and free[cell(b)] else []
        seg = [grid.centre(c) for c in path[1:-1]] if path else []
        pts += seg + [b]
        focus_at.append(len(pts) - 1)
    pts = _smooth(np.asarray(pts), 3.0)
    pts[0], pts[-1] = waypoints[0][0], waypoints[-1][0]
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    return pts, s, focus_at


def _poses(s_frames, s, pts, s_knots, f_knots, z, sig: float, z_aim=None):
    """Camera positions (height ``z``) and poses at the path parameters ``s_frames``, looking at the
    interpolated focus (yaw/pitch smoothed over ``sig`` frames; the pitch as seen from ``z_aim``, default z)."""
    xy = np.column_stack([np.interp(s_frames, s, pts[:, 0]), np.interp(s_frames, s, pts[:, 1])])
    foc = np.stack([np.interp(s_frames, s_knots, [f[j] for f in f_knots]) for j in range(3)], axis=1)
    dx, dy = foc[:, 0] - xy[:, 0], foc[:, 1] - xy[:, 1]
    yaw = np.unwrap(np.arctan2(dy, dx))
    pitch = np.arctan2(foc[:, 2] - (z if z_aim is None else z_aim), np.hypot(dx, dy) + 1e-6)
    yaw, pitch = _smooth(yaw, sig), np.clip(_smooth(pitch, sig), -0.6, 0.1)
    positions = np.column_stack([xy, z])
    poses = np.stack([look_at(p, p + np.array([math.cos(a) * math.cos(b), math.sin(a) * math.cos(b), math.sin(b)]))
                      for p, a, b in zip(positions, yaw, pitch)])
    return positions, poses


def _furniture_path(grid: _Grid, waypoints: list, n_frames: int, height: float):
    """The original path: frames equally spaced along it, whatever the step."""
    pts, s, focus_at = _connect(grid, waypoints)
    s_knots, f_knots = list(s[focus_at]), [f for _, f in waypoints]
    s_frames = np.linspace(0.0, s[-1] if s[-1] > 0 else 1.0, n_frames)
    z = height + 0.02 * np.sin(np.linspace(0, 6 * math.pi, n_frames))
    return _poses(s_frames, s, pts, s_knots, f_knots, z, max(1.0, n_frames / 25.0))


def _budget_path(grid: _Grid, waypoints: list, views: list, n_frames: int, height: float):
    """The explore walk at the frame-budget pace: standing at each view for a share of the walking time,
    frames spread over walking, standing and turning time (:func:`_turn_paced`), whatever the step."""
    pts, s, focus_at = _connect(grid, waypoints)
    s_knots, f_knots = list(s[focus_at]), [f for _, f in waypoints]
    z = height + 0.02 * np.sin(np.linspace(0, 6 * math.pi, n_frames))
    if not any(views):
        return _poses(np.linspace(0.0, s[-1] if s[-1] > 0 else 1.0, n_frames), s, pts, s_knots, f_knots, z,
                      max(1.0, n_frames / 25.0))
    dwell = STAND_SHARE * s[-1] / sum(views)
    pts, s, s_knots, f_knots = _with_standing(pts, s, focus_at, waypoints, views, dwell)
    s_frames = _turn_paced(s, pts, s_knots, f_knots, n_frames)
    sig = max(1.0, min(max(1.0, n_frames / 25.0), 0.25 * n_frames * dwell / (s[-1] if s[-1] > 0 else 1.0)))
    return _poses(s_frames, s, pts, s_knots, f_knots, z, sig)


def _with_standing(pts, s, focus_at, waypoints, views, dwell: float):
    """The path with a stop of ``dwell`` (path parameter) at each view: (points, parameter, focus knots, foci)."""
    stand = sorted({focus_at[k] for k, v in enumerate(views) if v})
    shift = np.array([dwell * np.searchsorted(stand, j, side="left") for j in range(len(pts))])
    s_arrive = s + shift  # walking parameter plus the standing before reaching point j
    idx = sorted(list(range(len(pts))) + stand)
    tau = np.sort(np.array([s_arrive[j] for j in range(len(pts))] + [s_arrive[j] + dwell for j in stand]))
    s_knots, f_knots = [], []
    for k, (j, (_, f)) in enumerate(zip(focus_at, waypoints)):
        s_knots.append(s_arrive[j])
        f_knots.append(f)
        if views[k]:
            s_knots.append(s_arrive[j] + dwell)
            f_knots.append(f)
    return pts[np.array(idx)], tau, s_knots, f_knots


def _turn_paced(s, pts, s_knots, f_knots, n_frames: int, metres_per_radian: float = 0.5) -> np.ndarray:
    """Frame parameters along the path with the time of turning counted: a turn of one radian takes as long as
    ``metres_per_radian`` of walking, so the frames fall evenly in walking, standing and turning time."""
    dense = np.linspace(0.0, s[-1], 20 * n_frames)
    xy = np.column_stack([np.interp(dense, s, pts[:, 0]), np.interp(dense, s, pts[:, 1])])
    foc = np.stack([np.interp(dense, s_knots, [f[j] for f in f_knots]) for j in range(2)], axis=1)
    yaw = np.unwrap(np.arctan2(foc[:, 1] - xy[:, 1], foc[:, 0] - xy[:, 0]))
    t = np.concatenate([[0.0], np.cumsum(np.diff(dense) + metres_per_radian * np.abs(np.diff(yaw)))])
    return np.interp(np.linspace(0.0, t[-1], n_frames), t, dense)


def _explore_path(grid: _Grid, waypoints: list, views: list, n_frames: int, height: float, max_step: float,
                  max_turn: float):
    """The scanning walk at a capped pace: (positions, poses, frames it needs). Standing at a view counts as
    ``STAND_FRAMES`` capped steps of the path parameter (the camera still, looking at the view)."""
    pts, s, focus_at = _connect(grid, waypoints)
    pts, s, s_knots, f_knots = _with_standing(pts, s, focus_at, waypoints, views, STAND_FRAMES * max_step)
    # Pace: each frame advances the parameter by at most max_step and turns the view by at most max_turn.
    dense = np.linspace(0.0, s[-1], max(int(math.ceil(s[-1] / DENSE_STEP)) + 1, 2))
    xy = np.column_stack([np.interp(dense, s, pts[:, 0]), np.interp(dense, s, pts[:, 1])])
    foc = np.stack([np.interp(dense, s_knots, [f[j] for f in f_knots]) for j in range(3)], axis=1)
    yaw = np.arctan2(foc[:, 1] - xy[:, 1], foc[:, 0] - xy[:, 0])
    pitch = np.clip(np.arctan2(foc[:, 2] - height, np.hypot(*(foc[:, :2] - xy).T) + 1e-6), -0.6, 0.1)
    view = np.column_stack([np.cos(yaw) * np.cos(pitch), np.sin(yaw) * np.cos(pitch), np.sin(pitch)])
    turn = np.arccos(np.clip(np.sum(view[1:] * view[:-1], axis=1), -1.0, 1.0))
    effort = np.concatenate([[0.0], np.cumsum(np.maximum(np.diff(dense) / max_step, turn / max_turn))])
    need = int(math.ceil(effort[-1] - 1e-9)) + 1
    if n_frames is None:  # only the frames it needs
        return None, None, need
    if need <= n_frames:  # spread evenly: slower than the cap
        s_frames = np.interp(np.linspace(0.0, effort[-1], n_frames), effort, dense)
    else:  # at the cap until the frames run out
        s_frames = np.interp(np.arange(n_frames, dtype=float), effort, dense)
    # A gentle bob (2 s period at 30 fps) that moves the camera, not its aim (which keeps the turn in the cap).
    z = height + 0.02 * np.sin(2 * math.pi * np.arange(n_frames) / 60.0)
    positions, poses = _poses(s_frames, s, pts, s_knots, f_knots, z, 0.0, z_aim=height)  # paced: no smoothing
    return positions, poses, need


def _greedy_order(chosen: list, entry) -> tuple[int, ...]:
    """Nearest-neighbour visiting order of the viewpoints (for rooms with too many for every permutation)."""
    left = list(range(len(chosen)))
    at = entry if entry is not None else chosen[0][0]
    order = []
    while left:
        j = min(left, key=lambda k: float(np.linalg.norm(chosen[k][0] - at)))
        order.append(j)
        left.remove(j)
        at = chosen[j][0]
    return tuple(order)


# ---- free space / paths (used by the camera trajectory) --------------------------------------------
def occupancy_grid(world: IndoorWorld, resolution: float = 0.1, inflate: float = 0.35):
    """2D free-space grid over the building: returns (free bool (ny, nx), origin (x, y), resolution).
    Walls are obstacles except in doorways; furniture footprints are inflated by ``inflate``."""
    x0 = min(r.x0 for r in world.rooms) - WALL_THICKNESS
    x1 = max(r.x1 for r in world.rooms) + WALL_THICKNESS
    y0 = min(r.y0 for r in world.rooms) - WALL_THICKNESS
    y1 = max(r.y1 for r in world.rooms) + WALL_THICKNESS
    nx, ny = int(math.ceil((x1 - x0) / resolution)), int(math.ceil((y1 - y0) / resolution))
    xs = x0 + (np.arange(nx) + 0.5) * resolution
    ys = y0 + (np.arange(ny) + 0.5) * resolution
    X, Y = np.meshgrid(xs, ys)
    free = np.zeros((ny, nx), bool)
    for r in world.rooms:
        free |= (X >= r.x0 + inflate) & (X <= r.x1 - inflate) & (Y >= r.y0 + inflate) & (Y <= r.y1 - inflate)
    for d in world.doors:
        ya, yb = d["y"]
        free |= (np.abs(X - d["x"]) <= WALL_THICKNESS / 2 + inflate + 0.05) & (Y >= ya + 0.3) & (Y <= yb - 0.3)
    for o in world.objects:
        if o.supporter is not None:
            continue
        fp = o.footprint(inflate if o.category != "door" else 0.15)
        c, s = math.cos(fp.yaw), math.sin(fp.yaw)
        dx, dy = X - fp.cx, Y - fp.cy
        lx, ly = c * dx + s * dy, -s * dx + c * dy
        free &= ~((np.abs(lx) <= fp.sx / 2) & (np.abs(ly) <= fp.sy / 2))
    return free, np.array([x0, y0]), resolution


def grid_path(free: np.ndarray, start: tuple[int, int], goal: tuple[int, int], clearance: np.ndarray) -> list:
    """Dijkstra on the 8-connected grid (cells (row, col)), cost favouring clearance; [] if unreachable."""
    ny, nx = free.shape
    dist = {start: 0.0}
    prev: dict = {}
    heap = [(0.0, start)]
    steps = [(-1, 0, 1.0), (1, 0, 1.0), (0, -1, 1.0), (0, 1, 1.0), (-1, -1, 1.414), (-1, 1, 1.414), (1, -1, 1.414),
             (1, 1, 1.414)]
    while heap:
        dcur, cur = heapq.heappop(heap)
        if cur == goal:
            break
        if dcur > dist.get(cur, math.inf):
            continue
        for dr, dc, w in steps:
            nr, nc = cur[0] + dr, cur[1] + dc
            if not (0 <= nr < ny and 0 <= nc < nx) or not free[nr, nc]:
                continue
            nd = dcur + w * (1.0 + 2.0 / (1.0 + clearance[nr, nc]))
            if nd < dist.get((nr, nc), math.inf):
                dist[(nr, nc)] = nd
                prev[(nr, nc)] = cur
                heapq.heappush(heap, (nd, (nr, nc)))
    if goal not in dist:
        return []
    path = [goal]
    while path[-1] != start:
        path.append(prev[path[-1]])
    return path[::-1]


def clearance_map(free: np.ndarray) -> np.ndarray:
    """Chamfer distance (cells) from each free cell to the nearest obstacle."""
    import cv2

    return cv2.distanceTransform(free.astype(np.uint8), cv2.DIST_L2, 3).astype(np.float64)
