"""Procedural urban street world: road geometry, materials and object compositions (boxes, cylinders,
spheres, quads). Used by :mod:`holoscene.sim.street.world`, which composes the street from them.

World frame: x forward along the initial road direction, y left, z up, metres. The road centre line is a
straight segment followed by a circular arc (signed radius: > 0 turns left). A point of the street is
addressed by (s, d): arc length s along the centre line and lateral offset d (positive = left).

Road cross-section (|d|, both sides): lanes 0..3.5 (ego drives in the right lane, d = -1.75), parking lane
3.5..5.7, curb 5.7..5.9 (0.15 m high), sidewalk 5.9..9.3 (0.15 m), grass yard 9.3..16 (0.05 m),
building facades from about 10.5.

Object frame: x forward (vehicles, pedestrians) or along the road (buildings), y left, z up; origin at the
bottom centre of the object's 3D box (pedestrians stand on the surface under them: the sidewalk top).

Pedestrians (:func:`make_pedestrian`) are articulated people of 23-25 primitives (:data:`PEDESTRIAN_PARTS`:
sphere head and hair, cylinder neck and limbs, box chest / waist / pelvis / feet, sphere joints and hands)
with anthropometric proportions, a walking gait (thigh swing, knee flexion in early swing, counter-swinging
arms, body bob so the stance foot stays on the ground) whose phase advances with the distance walked, and
varied height (adults 1.50-1.95 m, children 1.00-1.45 m), build, shirt / trousers / shoe / hair colours,
skin tone, sleeves and shorts. Their 3D box bounds every pose of the gait cycle.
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
SHIRT0 = 60        # tops:     SHIRT0 .. SHIRT0 + len(SHIRT_COLORS) - 1
TROUSERS0 = 72     # trousers: TROUSERS0 .. TROUSERS0 + len(TROUSERS_COLORS) - 1
SKIN0 = 80
HAIR0 = 90
SHOE0 = 96

FACADE_COLORS = [(0.78, 0.70, 0.58), (0.62, 0.38, 0.30), (0.85, 0.83, 0.78), (0.55, 0.55, 0.58),
                 (0.80, 0.62, 0.42), (0.45, 0.50, 0.42)]
VEHICLE_COLORS = [(0.75, 0.10, 0.10), (0.12, 0.22, 0.60), (0.90, 0.90, 0.88), (0.08, 0.08, 0.09),
                  (0.62, 0.63, 0.66), (0.85, 0.70, 0.10), (0.10, 0.40, 0.22), (0.45, 0.28, 0.15)]
SHIRT_COLORS = [(0.88, 0.88, 0.85), (0.55, 0.68, 0.85), (0.12, 0.14, 0.30), (0.08, 0.08, 0.09),
                (0.45, 0.45, 0.47), (0.65, 0.10, 0.12), (0.18, 0.38, 0.20), (0.80, 0.62, 0.18),
                (0.42, 0.28, 0.18), (0.85, 0.55, 0.62), (0.85, 0.42, 0.12), (0.40, 0.22, 0.48)]
TROUSERS_COLORS = [(0.16, 0.22, 0.40), (0.28, 0.36, 0.55), (0.07, 0.07, 0.08), (0.30, 0.30, 0.32),
                   (0.70, 0.62, 0.45), (0.30, 0.22, 0.15), (0.12, 0.13, 0.22), (0.45, 0.42, 0.36)]
SKIN_COLORS = [(0.95, 0.80, 0.68), (0.90, 0.72, 0.58), (0.78, 0.57, 0.42), (0.62, 0.44, 0.30),
               (0.48, 0.32, 0.21), (0.34, 0.22, 0.14)]
HAIR_COLORS = [(0.05, 0.04, 0.04), (0.20, 0.13, 0.08), (0.40, 0.26, 0.14), (0.78, 0.65, 0.40),
               (0.62, 0.60, 0.58)]
SHOE_COLORS = [(0.06, 0.06, 0.06), (0.30, 0.18, 0.10), (0.85, 0.85, 0.85)]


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
    for i, c in enumerate(SHIRT_COLORS):
        m[SHIRT0 + i] = Material(c, "noise", scale=0.3, contrast=0.35, tint=0.08, seed=200 + i)
    for i, c in enumerate(TROUSERS_COLORS):
        m[TROUSERS0 + i] = Material(c, "noise", scale=0.3, contrast=0.35, tint=0.06, seed=220 + i)
    for i, c in enumerate(SKIN_COLORS):
        m[SKIN0 + i] = Material(c, "noise", scale=0.2, contrast=0.2, tint=0.04, seed=240 + i)
    for i, c in enumerate(HAIR_COLORS):
        m[HAIR0 + i] = Material(c, "noise", scale=0.1, contrast=0.4, tint=0.05, seed=250 + i)
    for i, c in enumerate(SHOE_COLORS):
        m[SHOE0 + i] = Material(c, "noise", scale=0.2, contrast=0.3, tint=0.0, seed=260 + i)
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
    name: str = ""             # optional role of the part (pedestrians: see PEDESTRIAN_PARTS)


@dataclass
class SimObject:
    """An object of the street: parts in its own frame, 3D box (bottom-centre origin), motion.

    ``motion(t) -> (s, d, yaw_offset)`` places the object frame on the street at time t (yaw = road
    heading + yaw_offset); ``parts_at(t)`` returns its parts (pedestrians walk: legs and arms swing).
    ``obstacle`` is its footprint for the occupancy grid: ("rect", l, w) centred on the object or
    ("circle", r) (tree trunks, poles). ``on_surface`` objects (pedestrians) stand on the surface at their
    lateral offset (see :func:`surface_height`): their feet are on the sidewalk, not sunk into it."""

    id: int
    cls: str
    size: tuple[float, float, float]          # (length along x, width along y, height)
    parts_at: Callable[[float], list[Part]]
    motion: Callable[[float], tuple[float, float, float]]
    moving: bool = False
    obstacle: tuple = ("rect",)
    attributes: dict = field(default_factory=dict)
    on_surface: bool = False                  # stands on the curb / sidewalk / yard (else at z = 0)

    def pose(self, path: RoadPath, t: float) -> np.ndarray:
        """T_world_obj at time t."""
        s, d, yaw_off = self.motion(t)
        x, y, th = path.point(s, d)
        return pose_xy_yaw(x, y, th + yaw_off, surface_height(d) if self.on_surface else 0.0)


def surface_height(d: float) -> float:
    """Height of the street surface at lateral offset d: road and parking lanes 0, curb and sidewalk
    CURB_H, grass yard 0.05, 0 beyond."""
    a = abs(d)
    if a < CURB_IN:
        return 0.0
    if a <= WALK_OUT:
        return CURB_H
    return 0.05 if a <= YARD_OUT else 0.0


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


# ---- pedestrians ------------------------------------------------------------------------------------
#: Named parts of every pedestrian, in the order :func:`make_pedestrian` returns them (l_/r_: the
#: pedestrian's own left (+y) / right (-y) side). ``hair`` and ``long_hair`` are optional (last).
PEDESTRIAN_PARTS = ("head", "neck", "chest", "waist", "pelvis",
                    "l_shoulder", "l_upper_arm", "l_elbow", "l_forearm", "l_hand",
                    "r_shoulder", "r_upper_arm", "r_elbow", "r_forearm", "r_hand",
                    "l_thigh", "l_knee", "l_shin", "l_foot", "r_thigh", "r_knee", "r_shin", "r_foot")


HIP_FLEX_MEAN = math.radians(6.0)  # the thighs swing about a slightly flexed mean (about +24 / -12 deg)


def _limb(p, d, r: float, length: float, mat: int, name: str) -> Part:
    """Cylinder of radius r from point p along the unit direction d (object frame)."""
    z = np.asarray(d, np.float64)
    x = np.cross((0.0, 1.0, 0.0), z)
    x /= np.linalg.norm(x)
    return Part("cylinder", pose(np.column_stack([x, np.cross(z, x), z]), p), (r, length), mat, name)


def _down(theta: float, side: float = 0.0, spread: float = 0.0) -> np.ndarray:
    """Unit direction of a limb hanging down, swung forward (+x) by theta and outwards by ``spread``."""
    c = math.cos(spread)
    return np.array([math.sin(theta) * c, side * math.sin(spread), -math.cos(theta) * c])


@dataclass
class PedestrianBody:
    """Body measurements (m) and clothes of one pedestrian; :meth:`parts` poses it at a gait phase."""

    height: float              # standing height, top of the head (hair included)
    child: bool
    head_r: float
    leg: float                 # hip joint to sole, standing
    thigh: float
    shin: float
    ankle: float               # ankle joint above the sole
    hip_y: float               # lateral offset of the hip joints
    torso_w: float             # chest width (y)
    torso_d: float             # chest depth (x)
    shoulder_y: float          # lateral offset of the shoulder joints
    upper_arm: float
    forearm: float
    r_thigh: float
    r_shin: float
    r_arm: float
    r_forearm: float
    foot_l: float
    shirt: int
    trousers: int
    skin: int
    hair: int | None           # None: bald
    long_hair: bool
    shoes: int
    long_sleeves: bool
    shorts: bool
    hip_amp: float             # thigh swing amplitude (rad) while walking
    arm_amp: float
    stride: float              # distance (m) per gait cycle (two steps)
    x_offset: float = 0.0      # body shift along x that centres the gait's extent on the object origin

    def pose_angles(self, phase: float | None) -> dict[str, float]:
        """Joint angles (rad, forward = +) at gait ``phase`` (None: standing). The left leg leads at
        phase pi / 2; the arms swing against the legs of their side."""
        if phase is None:
            return {"l_hip": 0.05, "r_hip": -0.05, "l_knee": 0.04, "r_knee": 0.04, "l_shoulder": 0.04,
                    "r_shoulder": -0.02, "l_elbow": 0.12, "r_elbow": 0.15}
        out = {}
        for side, ph in (("l", phase), ("r", phase + math.pi)):
            # Thigh: sinusoid; knee: flexed in early swing (thigh moving forward from behind), almost straight
            # at heel strike and in stance. Arm: counter-swing, elbow bent more when the arm is forward.
            out[f"{side}_hip"] = HIP_FLEX_MEAN + self.hip_amp * math.sin(ph)
            out[f"{side}_knee"] = 0.08 + 0.95 * max(0.0, math.cos(ph + 0.1)) ** 3
            arm = -self.arm_amp * math.sin(ph)
            out[f"{side}_shoulder"] = arm
            out[f"{side}_elbow"] = 0.15 + 0.35 * max(0.0, arm / max(self.arm_amp, 1e-9))
        return out

    def parts(self, phase: float | None) -> list[Part]:
        a = self.pose_angles(phase)
        H = self.height
        legs = {}
        drop = 0.0
        for side in ("l", "r"):
            th1 = a[f"{side}_hip"]
            th2 = th1 - a[f"{side}_knee"]
            legs[side] = (th1, th2)
            drop = max(drop, self.thigh * math.cos(th1) + self.shin * math.cos(th2) + self.ankle)
        zh = drop  # hip joint height: the lower foot stands on the ground (the body bobs while walking)
        dz = zh - self.leg  # vertical shift of the upper body from the standing pose
        sh_z = self.leg + 0.29 * H + dz
        trousers, top, skin = self.trousers, self.shirt, self.skin
        head_c = np.array([0.0, 0.0, H - 1.19 * self.head_r + dz])
        neck_z0 = sh_z - 0.03 * H
        parts = [
            Part("sphere", pose(None, head_c), (self.head_r,), skin, "head"),
            Part("cylinder", pose(None, (0.0, 0.0, neck_z0)), (0.45 * self.head_r, head_c[2] - neck_z0), skin, "neck"),
            Part("box", pose(None, (0.0, 0.0, sh_z - 0.075 * H)), (self.torso_d, self.torso_w, 0.15 * H), top, "chest"),
            Part("box", pose(None, (0.0, 0.0, zh + 0.095 * H)), (0.92 * self.torso_d, 0.88 * self.torso_w, 0.11 * H),
                 top, "waist"),
            Part("box", pose(None, (0.0, 0.0, zh + 0.015 * H)),
                 (0.9 * self.torso_d, 2 * (self.hip_y + self.r_thigh), 0.09 * H), trousers, "pelvis"),
        ]
        for side, s in (("l", 1.0), ("r", -1.0)):
            S = np.array([0.0, s * self.shoulder_y, sh_z - 0.02 * H])
            al = a[f"{side}_shoulder"]
            d1 = _down(al, s, 0.06)
            E = S + self.upper_arm * d1
            d2 = _down(al + a[f"{side}_elbow"], s, 0.04)
            W = E + self.forearm * d2
            fore = top if self.long_sleeves else skin
            parts += [
                Part("sphere", pose(None, S + (0.0, -s * 0.35 * self.r_arm, 0.25 * self.r_arm)), (1.3 * self.r_arm,),
                     top, f"{side}_shoulder"),
                _limb(S, d1, self.r_arm, self.upper_arm, top, f"{side}_upper_arm"),
                Part("sphere", pose(None, E), (0.92 * self.r_arm,), fore, f"{side}_elbow"),
                _limb(E, d2, self.r_forearm, self.forearm, fore, f"{side}_forearm"),
                Part("sphere", pose(None, W + 0.45 * self.r_forearm * 2 * d2), (1.15 * self.r_forearm,), skin,
                     f"{side}_hand"),
            ]
        for side, s in (("l", 1.0), ("r", -1.0)):
            th1, th2 = legs[side]
            P = np.array([0.0, s * self.hip_y, zh])
            d1, d2 = _down(th1), _down(th2)
            Kn = P + self.thigh * d1
            A = Kn + self.shin * d2
            shin_mat = skin if self.shorts else trousers
            fh = 1.25 * self.ankle
            parts += [
                _limb(P, d1, self.r_thigh, self.thigh, trousers, f"{side}_thigh"),
                Part("sphere", pose(None, Kn), (0.95 * self.r_shin + 0.05 * self.r_thigh,), shin_mat, f"{side}_knee"),
                _limb(Kn, d2, self.r_shin, self.shin, shin_mat, f"{side}_shin"),
                Part("box", pose(None, (A[0] + 0.22 * self.foot_l, A[1], A[2] - self.ankle + fh / 2)),
                     (self.foot_l, 2.2 * self.r_shin, fh), self.shoes, f"{side}_foot"),
            ]
        if self.hair is not None:
            parts.append(Part("sphere", pose(None, head_c + (-0.25 * self.head_r, 0.0, 0.15 * self.head_r)),
                              (1.03 * self.head_r,), self.hair, "hair"))
            if self.long_hair:
                hr = self.head_r
                parts.append(Part("box", pose(None, head_c + (-0.62 * hr, 0.0, -0.55 * hr)), (0.6 * hr, 1.75 * hr, 1.7 * hr),
                                  self.hair, "long_hair"))
        if self.x_offset:
            for p in parts:
                p.T_obj_part[0, 3] += self.x_offset
        return parts


def _part_bounds(p: Part) -> tuple[np.ndarray, np.ndarray]:
    """Conservative object-frame axis-aligned bounds of a part."""
    T = p.T_obj_part
    if p.kind == "sphere":
        r = p.params[0]
        return T[:3, 3] - r, T[:3, 3] + r
    if p.kind == "cylinder":
        r, h = p.params
        ends = np.stack([T[:3, 3], T[:3, 3] + h * T[:3, 2]])
        return ends.min(0) - r, ends.max(0) + r
    if p.kind == "box":
        half = np.abs(T[:3, :3]) @ (np.asarray(p.params) / 2)
        return T[:3, 3] - half, T[:3, 3] + half
    half = np.abs(T[:3, :2]) @ (np.asarray(p.params) / 2)  # quad
    return T[:3, 3] - half, T[:3, 3] + half


def fit_pedestrian_box(body: PedestrianBody, walking: bool, samples: int = 96) -> tuple[float, float, float]:
    """Sets ``body.x_offset`` so that the extent of every part over the gait cycle (sampled, or the
    standing pose) is centred on the object origin along x, and returns the (length, width, height) of
    the box (centred on the origin in x and y, from z = 0) that bounds it with a 1 cm margin."""
    phases = [2 * math.pi * i / samples for i in range(samples)] if walking else [None]
    body.x_offset = 0.0
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for ph in phases:
        for p in body.parts(ph):
            a, b = _part_bounds(p)
            lo, hi = np.minimum(lo, a), np.maximum(hi, b)
    body.x_offset = -0.5 * float(lo[0] + hi[0])
    m = 0.01
    return (float(hi[0] - lo[0]) + 2 * m, 2 * max(-lo[1], hi[1]) + 2 * m, max(float(hi[2]), body.height))


def make_pedestrian_body(rng: np.random.Generator, speed: float) -> PedestrianBody:
    """Random adult (1.50-1.95 m) or child (1.00-1.45 m, 15 %): proportions, build, clothes, gait."""
    child = rng.uniform() < 0.15
    H = rng.uniform(1.0, 1.45) if child else rng.uniform(1.5, 1.95)
    young = max(0.0, (1.5 - H) / 0.5)  # 0 adult .. 1 small child: bigger head, shorter legs
    build = rng.uniform(0.9, 1.12) if not child else rng.uniform(0.95, 1.05)
    head_r = H * (0.058 + 0.022 * young)
    leg = H * (0.53 - 0.04 * young)
    ankle = 0.039 * H
    thigh = 0.5 * (leg - ankle)
    r_thigh = 0.043 * H * build
    torso_w = 0.18 * H * build
    r_arm = 0.03 * H * build
    short = rng.uniform() < (0.3 if child else 0.15)
    u = rng.uniform()
    hair = None if (not child and u < 0.07) else HAIR0 + int(rng.integers(len(HAIR_COLORS) - (1 if child else 0)))
    # Stride (two steps) grows with speed and height (about 0.84 H at 1.3 m/s); the thigh swing that
    # makes it with straight legs, capped (knee, ankle and pelvis make the rest of a long step).
    stride = H * (0.45 + 0.3 * min(abs(speed), 2.0)) if speed else 0.84 * H
    hip_amp = min(math.asin(min(stride / (4.0 * (leg - ankle) * math.cos(HIP_FLEX_MEAN)), 1.0)), math.radians(22.0))
    return PedestrianBody(
        height=H, child=child, head_r=head_r, leg=leg, thigh=thigh, shin=leg - ankle - thigh, ankle=ankle,
        hip_y=0.052 * H * build, torso_w=torso_w, torso_d=0.13 * H * build,
        shoulder_y=torso_w / 2 + 0.9 * r_arm, upper_arm=0.186 * H, forearm=0.146 * H + 0.03 * H,
        r_thigh=r_thigh, r_shin=0.033 * H * build, r_arm=r_arm, r_forearm=0.025 * H * build, foot_l=0.15 * H,
        shirt=SHIRT0 + int(rng.integers(len(SHIRT_COLORS))),
        trousers=TROUSERS0 + int(rng.integers(len(TROUSERS_COLORS))),
        skin=SKIN0 + int(rng.integers(len(SKIN_COLORS))),
        hair=hair, long_hair=hair is not None and rng.uniform() < 0.3,
        shoes=SHOE0 + int(rng.integers(len(SHOE_COLORS))),
        long_sleeves=rng.uniform() < 0.55, shorts=short,
        hip_amp=hip_amp, arm_amp=0.75 * hip_amp, stride=stride)


def make_pedestrian(rng: np.random.Generator, speed: float) -> tuple[tuple, Callable[[float], list[Part]], dict]:
    """A person built from limb primitives (head, neck, chest, waist, pelvis, shoulders, upper arms,
    elbows, forearms, hands, thighs, knees, shins, feet, optional hair): see :data:`PEDESTRIAN_PARTS`.

    Walking pedestrians (``speed`` != 0) move their legs and arms with a gait phase that advances by 2 pi
    per stride (distance ``speed * t`` over ``body.stride``), so the feet roughly do not slide; standing
    ones keep a rest pose. Returns (size (l, w, h) bounding every pose, parts_at(t), attributes)."""
    body = make_pedestrian_body(rng, speed)
    phase0 = rng.uniform(0, 2 * math.pi)
    walking = speed != 0
    rate = 2 * math.pi * abs(speed) / body.stride if walking else 0.0

    def parts(t: float) -> list[Part]:
        return body.parts(phase0 + rate * t if walking else None)

    attrs = {"height": body.height, "child": body.child, "stride": body.stride}
    return fit_pedestrian_box(body, walking), parts, attrs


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
