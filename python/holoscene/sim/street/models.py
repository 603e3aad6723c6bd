"""Procedural urban street world: road geometry, materials and object compositions (boxes, cylinders,
spheres, quads). Used by :mod:`holoscene.sim.street.world`, which composes the street from them.

World frame: x forward along the initial road direction, y left, z up, metres. The road centre line is a
straight segment followed by a circular arc (signed radius: > 0 turns left). A point of the street is
addressed by (s, d): arc length s along the centre line and lateral offset d (positive = left).

Road cross-section (|d|, both sides): lanes 0..3.5 (ego drives in the right lane, d = -1.75), parking lane
3.5..5.7, curb 5.7..5.9 (0.15 m high), sidewalk 5.9..9.3 (0.15 m), grass yard 9.3..16 (0.05 m),
building facades from about 10.5.

Object frame: x forward (vehicles, pedestrians) or along the road (buildings), y left, z up; origin at the
bottom centre of the object's 3D box.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..geometry import pose, pose_xy_yaw, rot_z
from ..textures import Material

# ---- cross-section ---------------------------------------------------------------------------------
LANE_W = 3.5
PARK_W = 2.2
CURB_IN = LANE_W + PARK_W      # 5.7
CURB_W = 0.2
CURB_H = 0.15
WALK_OUT = 9.3
YARD_OUT = 16.0
EGO_D = -LANE_W / 2

# ---- materials --------------------------------------------------------------------------------------
ASPHALT, PAINT, CURB, SIDEWALK, GRASS, TRUNK, LEAVES, POLE, WINDOW, DOOR, TIRE, GLASS, CARGO = range(13)
FACADE0 = 20       # FACADE0 .. FACADE0 + len(FACADE_COLORS) - 1
PAINT0 = 40        # vehicle paints
CLOTH0 = 60        # clothing
SKIN0 = 80

FACADE_COLORS = [(0.78, 0.70, 0.58), (0.62, 0.38, 0.30), (0.85, 0.83, 0.78), (0.55, 0.55, 0.58),
                 (0.80, 0.62, 0.42), (0.45, 0.50, 0.42)]
VEHICLE_COLORS = [(0.75, 0.10, 0.10), (0.12, 0.22, 0.60), (0.90, 0.90, 0.88), (0.08, 0.08, 0.09),
                  (0.62, 0.63, 0.66), (0.85, 0.70, 0.10), (0.10, 0.40, 0.22), (0.45, 0.28, 0.15)]
CLOTH_COLORS = [(0.15, 0.15, 0.35), (0.60, 0.10, 0.12), (0.20, 0.45, 0.20), (0.85, 0.80, 0.70),
                (0.10, 0.10, 0.10), (0.80, 0.50, 0.10), (0.40, 0.40, 0.45), (0.55, 0.25, 0.50)]
SKIN_COLORS = [(0.93, 0.76, 0.62), (0.78, 0.57, 0.42), (0.55, 0.38, 0.26), (0.36, 0.24, 0.16)]


def street_materials() -> dict[int, Material]:
    """Material table of the street world (ids as the module constants)."""
    m: dict[int, Material] = {
        ASPHALT: Material((0.34, 0.34, 0.36), "grain", scale=2.0, contrast=0.55, tint=0.04, octaves=8, seed=11),
        PAINT: Material((0.92, 0.92, 0.88), "noise", scale=0.5, contrast=0.22, tint=0.0, octaves=5, seed=12),
        CURB: Material((0.70, 0.69, 0.66), "noise", scale=0.5, contrast=0.5, tint=0.05, seed=13, space="world"),
        SIDEWALK: Material((0.62, 0.58, 0.55), "grain", scale=1.5, contrast=0.55, tint=0.08, octaves=7, seed=14,
                           space="world"),
        GRASS: Material((0.25, 0.50, 0.18), "grain", scale=1.5, contrast=0.6, tint=0.25, octaves=7, seed=15,
                        space="world"),
        TRUNK: Material((0.38, 0.27, 0.18), "noise", scale=0.3, contrast=0.6, seed=16),
        LEAVES: Material((0.18, 0.42, 0.14), "grain", scale=1.0, contrast=0.75, tint=0.3, octaves=6, seed=17),
        POLE: Material((0.45, 0.47, 0.50), "noise", scale=0.4, contrast=0.4, seed=18),
        WINDOW: Material((0.20, 0.27, 0.35), "noise", scale=0.8, contrast=0.6, tint=0.2, seed=19),
        DOOR: Material((0.35, 0.22, 0.12), "noise", scale=0.6, contrast=0.5, seed=20),
        TIRE: Material((0.10, 0.10, 0.10), "noise", scale=0.2, contrast=0.5, seed=21),
        GLASS: Material((0.12, 0.15, 0.20), "noise", scale=0.6, contrast=0.55, tint=0.2, seed=22),
        CARGO: Material((0.82, 0.80, 0.74), "noise", scale=1.2, contrast=0.5, tint=0.1, octaves=8, seed=23),
    }
    for i, c in enumerate(FACADE_COLORS):
        m[FACADE0 + i] = Material(c, "noise", scale=3.0, contrast=0.5, tint=0.1, octaves=9, seed=30 + i)
    for i, c in enumerate(VEHICLE_COLORS):
        m[PAINT0 + i] = Material(c, "noise", scale=1.5, contrast=0.45, tint=0.08, octaves=8, seed=50 + i)
    for i, c in enumerate(CLOTH_COLORS):
        m[CLOTH0 + i] = Material(c, "noise", scale=0.3, contrast=0.5, tint=0.1, seed=70 + i)
    for i, c in enumerate(SKIN_COLORS):
        m[SKIN0 + i] = Material(c, "noise", scale=0.2, contrast=0.25, tint=0.05, seed=90 + i)
    return m


# ---- geometry helpers -------------------------------------------------------------------------------
# Part frames for cylinders whose axis lies along the object's y (wheels) and quads facing +/-x or +y.
R_AXIS_Y = np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]])     # local z -> object +y
R_QUAD_FACING_Y = np.array([[-1.0, 0, 0], [0, 0, 1.0], [0, 1.0, 0]])  # quad x -> -x, y -> z, normal -> +y
R_QUAD_FACING_X = np.array([[0, 0, 1.0], [1.0, 0, 0], [0, 1.0, 0]])   # quad x -> y, y -> z, normal -> +x
R_QUAD_FLAT = np.eye(3)                                             # normal -> +z


@dataclass
class RoadPath:
    """Centre line: straight for s <= ``straight``, then an arc of signed ``radius`` (> 0: left)."""

    straight: float = 15.0
    radius: float = 90.0

    def heading(self, s: float) -> float:
        return 0.0 if s <= self.straight else (s - self.straight) / self.radius

    def point(self, s: float, d: float = 0.0) -> tuple[float, float, float]:
        """World (x, y, heading) of the street point (s, d)."""
        if s <= self.straight:
            x, y, th = s, 0.0, 0.0
        else:
            th = (s - self.straight) / self.radius
            x = self.straight + self.radius * math.sin(th)
            y = self.radius * (1.0 - math.cos(th))
        return x - d * math.sin(th), y + d * math.cos(th), th

    def scale(self, d: float) -> float:
        """Arc-length ratio at lateral offset d on the curve (1 on the straight)."""
        return (self.radius - d) / self.radius


@dataclass
class Part:
    """One primitive of an object, in the object frame."""

    kind: str                  # "box" | "cylinder" | "sphere" | "quad"
    T_obj_part: np.ndarray     # 4x4 (sphere: only the translation is used)
    params: tuple              # box: (sx, sy, sz); cylinder: (r, h); sphere: (r,); quad: (w, h)
    material: int


@dataclass
class SimObject:
    """An object of the street: parts in its own frame, 3D box (bottom-centre origin), motion.

    ``motion(t) -> (s, d, yaw_offset)`` places the object frame on the street at time t (yaw = road
    heading + yaw_offset); ``parts_at(t)`` returns its parts (pedestrians swing their legs).
    ``obstacle`` is its footprint for the occupancy grid: ("rect", l, w) centred on the object or
    ("circle", r) (tree trunks, poles)."""

    id: int
    cls: str
    size: tuple[float, float, float]          # (length along x, width along y, height)
    parts_at: Callable[[float], list[Part]]
    motion: Callable[[float], tuple[float, float, float]]
    moving: bool = False
    obstacle: tuple = ("rect",)
    attributes: dict = field(default_factory=dict)

    def pose(self, path: RoadPath, t: float) -> np.ndarray:
        """T_world_obj at time t."""
        s, d, yaw_off = self.motion(t)
        x, y, th = path.point(s, d)
        return pose_xy_yaw(x, y, th + yaw_off)


def _static(s: float, d: float, yaw: float = 0.0):
    return lambda t: (s, d, yaw)


def _fixed(parts: list[Part]):
    return lambda t: parts


def _box(cx, cy, cz_bottom, sx, sy, sz, mat, yaw=0.0) -> Part:
    return Part("box", pose(rot_z(yaw), (cx, cy, cz_bottom + sz / 2)), (sx, sy, sz), mat)


def _wheels(xs, w, r, width, mat=TIRE) -> list[Part]:
    parts = []
    for x in xs:
        parts.append(Part("cylinder", pose(R_AXIS_Y, (x, w / 2 - width + 0.03, r)), (r, width), mat))
        parts.append(Part("cylinder", pose(R_AXIS_Y, (x, -w / 2 - 0.03, r)), (r, width), mat))
    return parts


# ---- object builders (all dimensions randomised from rng) ------------------------------------------
def make_car(rng: np.random.Generator, paint: int) -> tuple[tuple, list[Part]]:
    l, w = rng.uniform(3.9, 4.6), rng.uniform(1.7, 1.85)
    h = rng.uniform(1.40, 1.55)
    clear, body_h = 0.28, 0.72
    cabin_h = h - clear - body_h - 0.06
    cabin_l = l * rng.uniform(0.45, 0.55)
    cx = -0.08 * l
    parts = [
        _box(0, 0, clear, l, w, body_h, paint),
        _box(cx, 0, clear + body_h, cabin_l, w * 0.9, cabin_h, GLASS),
        _box(cx, 0, clear + body_h + cabin_h, cabin_l * 0.9, w * 0.86, 0.06, paint),
    ]
    parts += _wheels([l * 0.32, -l * 0.32], w, 0.32, 0.22)
    return (l, w, h), parts


def make_van(rng: np.random.Generator, paint: int) -> tuple[tuple, list[Part]]:
    l, w = rng.uniform(4.8, 5.4), rng.uniform(1.9, 2.05)
    h = rng.uniform(1.95, 2.3)
    clear = 0.33
    hood_l = 0.18 * l
    body_l = l - hood_l
    parts = [
        _box(-hood_l / 2, 0, clear, body_l, w, h - clear, paint),
        _box(l / 2 - hood_l / 2, 0, clear, hood_l, w * 0.97, 0.65, paint),
        # windscreen and side windows of the cab
        Part("quad", pose(R_QUAD_FACING_X, (l / 2 - hood_l + 0.02, 0, clear + 0.65 + (h - clear - 0.65) * 0.45)),
             (w * 0.85, (h - clear - 0.65) * 0.55), GLASS),
        Part("quad", pose(R_QUAD_FACING_Y, (l / 2 - hood_l - 0.6, w / 2 + 0.02, h * 0.7)), (0.9, 0.5), GLASS),
        Part("quad", pose(R_QUAD_FACING_Y, (l / 2 - hood_l - 0.6, -w / 2 - 0.02, h * 0.7)), (0.9, 0.5), GLASS),
    ]
    parts += _wheels([l * 0.33, -l * 0.33], w, 0.34, 0.22)
    return (l, w, h), parts


def make_truck(rng: np.random.Generator, paint: int) -> tuple[tuple, list[Part]]:
    l, w = rng.uniform(7.0, 9.0), 2.45
    h = rng.uniform(3.0, 3.6)
    cab_l, cab_h = 2.2, 2.7
    gap = 0.25
    cargo_l = l - cab_l - gap
    parts = [
        _box(l / 2 - cab_l / 2, 0, 0.55, cab_l, w, cab_h - 0.55, paint),
        Part("quad", pose(R_QUAD_FACING_X, (l / 2 + 0.02, 0, 0.55 + (cab_h - 0.55) * 0.72)),
             (w * 0.85, (cab_h - 0.55) * 0.38), GLASS),
        _box(-l / 2 + cargo_l / 2, 0, 0.65, cargo_l, w, h - 0.65, CARGO),
        _box(0, 0, 0.45, l * 0.95, w * 0.6, 0.2, TIRE),  # chassis
    ]
    parts += _wheels([l / 2 - 1.1, -l / 2 + 1.2, -l / 2 + 2.4], w, 0.5, 0.3)
    return (l, w, h), parts


def make_pedestrian(rng: np.random.Generator, speed: float) -> tuple[tuple, Callable[[float], list[Part]]]:
    H = rng.uniform(1.55, 1.95)
    k = H / 1.75
    shirt = CLOTH0 + int(rng.integers(len(CLOTH_COLORS)))
    pants = CLOTH0 + int(rng.integers(len(CLOTH_COLORS)))
    skin = SKIN0 + int(rng.integers(len(SKIN_COLORS)))
    phase0 = rng.uniform(0, 2 * math.pi)
    leg_h, torso_h = 0.47 * H, 0.35 * H
    step = 0.7 * k

    def parts(t: float) -> list[Part]:
        ph = phase0 + 2 * math.pi * t * abs(speed) / max(2 * step, 1e-6)
        swing = 0.13 * k * math.sin(ph) if speed != 0 else 0.0
        return [
            Part("cylinder", pose(None, (swing, 0.09 * k, 0)), (0.075 * k, leg_h), pants),
            Part("cylinder", pose(None, (-swing, -0.09 * k, 0)), (0.075 * k, leg_h), pants),
            _box(0, 0, leg_h, 0.24 * k, 0.40 * k, torso_h, shirt),
            Part("cylinder", pose(None, (-swing * 0.6, 0.25 * k, leg_h + 0.02)), (0.045 * k, torso_h * 0.95), shirt),
            Part("cylinder", pose(None, (swing * 0.6, -0.25 * k, leg_h + 0.02)), (0.045 * k, torso_h * 0.95), shirt),
            Part("cylinder", pose(None, (0, 0, leg_h + torso_h - 0.01)), (0.05 * k, 0.08 * H), skin),  # neck
            Part("sphere", pose(None, (0, 0, H - 0.115 * k)), (0.115 * k,), skin),
        ]

    return (0.5 * k, 0.6 * k, H), parts


def make_tree(rng: np.random.Generator) -> tuple[tuple, list[Part], float]:
    trunk_r, trunk_h = rng.uniform(0.12, 0.2), rng.uniform(2.2, 3.2)
    parts = [Part("cylinder", pose(None, (0, 0, 0)), (trunk_r, trunk_h), TRUNK)]
    r0 = rng.uniform(1.3, 2.0)
    parts.append(Part("sphere", pose(None, (0, 0, trunk_h + r0 * 0.7)), (r0,), LEAVES))
    ext = r0
    for _ in range(int(rng.integers(1, 3))):
        a = rng.uniform(0, 2 * math.pi)
        r = r0 * rng.uniform(0.55, 0.8)
        off = r0 * 0.6
        parts.append(Part("sphere", pose(None, (off * math.cos(a), off * math.sin(a), trunk_h + r0 * 0.9 + r * 0.3)),
                          (r,), LEAVES))
        ext = max(ext, off + r)
    h = max(p.T_obj_part[2, 3] + p.params[0] for p in parts if p.kind == "sphere")
    return (2 * ext, 2 * ext, h), parts, trunk_r


def make_pole(toward_road: float) -> tuple[tuple, list[Part]]:
    """Street lamp; the arm points along object +y * sign(toward_road)."""
    h = 6.5
    sgn = 1.0 if toward_road >= 0 else -1.0
    parts = [
        Part("cylinder", pose(None, (0, 0, 0)), (0.08, h), POLE),
        _box(0, sgn * 0.8, h - 0.1, 0.1, 1.6, 0.1, POLE),
        _box(0, sgn * 1.5, h - 0.3, 0.35, 0.5, 0.2, POLE),
    ]
    return (0.35, 3.6, h), parts


def make_building(rng: np.random.Generator, length: float, depth: float, height: float) -> list[Part]:
    """Building in a frame whose +y faces the road (facade at y = depth / 2), with window and door quads."""
    facade = FACADE0 + int(rng.integers(len(FACADE_COLORS)))
    parts = [_box(0, 0, 0, length, depth, height, facade)]
    y = depth / 2 + 0.03
    floors = max(1, int((height - 0.5) // 3.0))
    n_cols = max(1, int(length // 2.6))
    pitch = length / n_cols
    win_w, win_h = min(1.3, pitch * 0.55), 1.5
    door_col = int(rng.integers(n_cols))
    for f in range(floors):
        zc = 1.6 + 3.0 * f
        if zc + win_h / 2 > height - 0.3:
            break
        for c in range(n_cols):
            xc = -length / 2 + pitch * (c + 0.5)
            if f == 0 and c == door_col:
                parts.append(Part("quad", pose(R_QUAD_FACING_Y, (xc, y, 1.1)), (1.2, 2.2), DOOR))
                continue
            parts.append(Part("quad", pose(R_QUAD_FACING_Y, (xc, y, zc)), (win_w, win_h), WINDOW))
    return parts
