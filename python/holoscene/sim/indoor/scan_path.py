"""The ``scan`` camera path (:func:`scan_path`, ``camera_trajectory(mode="scan")``): in each room an
inward-looking walk round an ellipse about the middle, aimed at the furniture across the room, plus a view of
each piece it would not face; frames along the path, slower in sharp bends."""
from __future__ import annotations

import math

import numpy as np

from .trajectory import _connect, _front_normal, _Grid, _poses, _room_cells, _smooth, _targets
from .world import IndoorWorld

__all__ = ["scan_path"]

ORBIT_SCALE = 0.45  # scan: the ellipse's half-axes as a share of the room's free half-widths
ORBIT_SCALES = (0.3, 0.375, 0.45, 0.525, 0.6, 0.675)  # scan: the shares tried where furniture blocks the ellipse
ORBIT_SNAP = 0.3  # scan: an ellipse point further than this (m) from free space is left out
ORBIT_STEP = math.radians(40.0)  # scan: angle between the ellipse's waypoints
ORBIT_FOCUS_Z = 0.8  # scan: height of the aim point across the room
SHARP_BEND = 2.5  # scan: curvature (1/m) above which the walk slows down (radius under 0.4 m)
BEND_SLOWDOWN = 1.0  # scan: extra walking time per metre, per 1/m of curvature above SHARP_BEND
ORBIT_CONE = math.radians(40.0)  # scan: furniture this far off the inward direction draws the aim
FACED_WITHIN = math.radians(30.0)  # scan: a piece this far off an orbit point's aim counts as faced


def scan_path(world: IndoorWorld, grid: _Grid, n_frames: int, height: float) -> tuple[np.ndarray, np.ndarray]:
    """The scan walk through all rooms: (positions (N, 3), T_world_cam (N, 4, 4))."""
    return _scan_path(grid, _orbit_waypoints(world, grid), n_frames, height)


def _orbit_waypoints(world: IndoorWorld, grid: _Grid) -> list:
    """The scan path's waypoints [(xy, focus xyz)]: in each room an ellipse around the middle (``ORBIT_SCALE``
    of the free half-widths, smaller where furniture stands on it), walked sideways while the camera looks
    inwards across the room (:func:`_orbit_aim`), so every wall - and what stands against it, front on - and
    the furniture in the middle are faced. The walk enters at the side of the door it came through, goes
    three quarters round (all four walls; seven eighths in the last room) to end at the side of the next door,
    then through that door looking ahead."""
    waypoints: list[tuple[np.ndarray, np.ndarray]] = []
    for i, room in enumerate(world.rooms):
        cells = np.array([grid.centre(c) for c in _room_cells(grid, room)])
        c = room.center[:2]
        half = np.array([max((room.x1 - room.x0) / 2 - 0.35, 0.3), max((room.y1 - room.y0) / 2 - 0.35, 0.3)])
        nxt = next((d for d in world.doors if i + 1 < len(world.rooms)
                    and d["rooms"] == [room.id, world.rooms[i + 1].id]), None)
        # From the long side at the entry door's side, round so that the first step heads away from the door.
        sense = 1.0 if nxt is None or 0.5 * (nxt["y"][0] + nxt["y"][1]) >= c[1] else -1.0  # end at the door's side
        sweep = 1.75 * math.pi if nxt is None else 1.5 * math.pi
        ang = math.pi + sense * np.linspace(0.0, sweep, int(math.ceil(sweep / ORBIT_STEP)) + 1)
        unit = np.column_stack([np.cos(ang), np.sin(ang)])

        def snapped(scale):  # the ellipse's points moved to the nearest free cells, and how far they moved
            ideal = c + scale * half * unit
            d = np.linalg.norm(cells[None, :, :] - ideal[:, None, :], axis=2)
            j = np.argmin(d, axis=1)
            return cells[j], d[np.arange(len(j)), j]

        # The ellipse that free space allows with the least snapping (central furniture), nearest ORBIT_SCALE;
        # points far from free space are left out (the grid path would detour round the furniture).
        scale = min(ORBIT_SCALES, key=lambda sc: (round(snapped(sc)[1].mean() / 0.1), abs(sc - ORBIT_SCALE)))
        pts, moved = snapped(scale)
        keep = moved <= ORBIT_SNAP if np.count_nonzero(moved <= ORBIT_SNAP) >= 2 else np.ones(len(pts), bool)
        orbit = [(p, _orbit_aim(world, room, p, -u, c - 1.5 * scale * half * u)) for p, u in zip(pts[keep], unit[keep])]
        waypoints += _with_missed_views(world, grid, room, orbit, cells)
        if nxt is not None:
            yc = 0.5 * (nxt["y"][0] + nxt["y"][1])
            waypoints.append((np.array([nxt["x"] - 0.7, yc]), np.array([nxt["x"] + 2.0, yc, 1.1])))
            waypoints.append((np.array([nxt["x"] + 0.7, yc]), np.array([nxt["x"] + 2.5, yc, ORBIT_FOCUS_Z])))
    return waypoints


def _faces(p: np.ndarray, focus: np.ndarray, o, room) -> bool:
    """Whether a camera at ``p`` aiming at ``focus`` has the object ``o`` near the middle of its view, at least
    1 m away, and - if it stands at a wall (its back to it: shelves, cabinets) - from its front (a door leaf
    from either face)."""
    b = o.box()
    v = b.center[:2] - p
    d = float(np.linalg.norm(v))
    aim = focus[:2] - p
    if d < 1.0 or float(np.dot(v, aim)) < math.cos(FACED_WITHIN) * d * float(np.linalg.norm(aim)):
        return False
    x, y = b.center[:2]
    at_wall = min(x - room.x0, room.x1 - x, y - room.y0, room.y1 - y) < 0.5 * max(b.size[0], b.size[1]) + 0.3
    front = float(np.dot(-v / d, _front_normal(o)))
    return abs(front) > 0.2 if o.category == "door" else (front > 0.2 or not at_wall)


def _with_missed_views(world: IndoorWorld, grid: _Grid, room, orbit: list, cells: np.ndarray) -> list:
    """The orbit with a view added for each piece of furniture (chairs excepted) and door leaf of the room that
    no orbit point faces (furniture in the middle can push the ellipse against a wall, which it then never
    faces): a free cell in front of it at 1.6-2.6 m by size, aiming at it, put where it lengthens the walk
    least."""
    out = list(orbit)
    for o in _targets(world, room, "explore"):
        if o.room != room.id or any(_faces(p, f, o, room) for p, f in out):
            continue
        b = o.box()
        want = float(np.clip(1.4 + 0.5 * max(b.size[0], b.size[1]), 1.6, 2.6))
        v = cells - b.center[:2]
        d = np.linalg.norm(v, axis=1)
        facing = (v @ _front_normal(o)) / np.maximum(d, 1e-6)
        facing = np.abs(facing) if o.category == "door" else facing
        p = cells[int(np.argmax(-np.abs(d - want) + facing))]
        view = (p, np.array([b.center[0], b.center[1], float(np.clip(0.5 * b.top, 0.4, 1.0))]))
        cost = [float(np.linalg.norm(out[k - 1][0] - p) + np.linalg.norm(p - out[k][0])
                      - np.linalg.norm(out[k - 1][0] - out[k][0])) for k in range(1, len(out))]
        k = int(np.argmin(cost)) + 1 if cost else len(out)
        out.insert(k, view)
    return out


def _orbit_aim(world: IndoorWorld, room, p: np.ndarray, inward: np.ndarray, across: np.ndarray) -> np.ndarray:
    """Where the orbit looks from ``p``: towards the furniture within ``ORBIT_CONE`` of the inward direction
    (directions weighted by footprint and closeness to inward), so the camera faces pieces rather than bare
    wall between them; straight across (``across``, at ``ORBIT_FOCUS_Z``) where nothing stands."""
    acc, dist, z, wsum = 0.1 * inward, 0.0, 0.0, 0.0
    for o in world.objects:
        if o.supporter is not None or o.room != room.id:
            continue
        b = o.box()
        v = b.center[:2] - p
        d = float(np.linalg.norm(v))
        cos = float(np.dot(v, inward)) / max(d, 1e-6)
        if d < 0.8 or cos < math.cos(ORBIT_CONE):
            continue
        w = b.size[0] * b.size[1] * cos ** 2
        acc, dist, z, wsum = acc + w * v / d, dist + w * d, z + w * float(np.clip(0.5 * b.top, 0.4, 1.0)), wsum + w
    if wsum == 0.0:
        return np.array([*across, ORBIT_FOCUS_Z])
    u = acc / np.linalg.norm(acc)
    return np.array([*(p + u * dist / wsum), z / wsum])


def _scan_path(grid: _Grid, waypoints: list, n_frames: int, height: float):
    """The scan walk: like the furniture path (frames along it, aim smoothed over frames), but slower where the
    walk bends (a person slows down to turn back): frame spacing ~ 1 / (1 + ``BEND_SLOWDOWN`` x curvature), so
    the velocity changes gradually, as the odometry's constant-velocity guess expects."""
    pts, s, focus_at = _connect(grid, waypoints)
    s_knots, f_knots = list(s[focus_at]), [f for _, f in waypoints]
    total = s[-1] if s[-1] > 0 else 1.0
    dense = np.linspace(0.0, total, max(int(math.ceil(total / 0.01)) + 1, 2))
    xy = np.column_stack([np.interp(dense, s, pts[:, 0]), np.interp(dense, s, pts[:, 1])])
    d = np.diff(xy, axis=0)
    heading = np.unwrap(np.arctan2(d[:, 1], d[:, 0])) if len(d) else np.zeros(0)
    bend = np.abs(np.diff(heading)) / 0.01 if len(heading) > 1 else np.zeros(0)  # curvature (1/m)
    bend = _smooth(np.concatenate([[0.0], bend, [0.0]]), 20.0)  # over about 0.2 m
    slow = 1.0 + BEND_SLOWDOWN * np.clip(bend - SHARP_BEND, 0.0, 20.0)
    effort = np.concatenate([[0.0], np.cumsum(0.01 * slow)])[:len(dense)]
    s_frames = np.interp(np.linspace(0.0, effort[-1], n_frames), effort, dense)
    z = height + 0.02 * np.sin(np.linspace(0, 6 * math.pi, n_frames))
    return _poses(s_frames, s, pts, s_knots, f_knots, z, max(1.0, n_frames / 25.0))
