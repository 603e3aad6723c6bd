"""The generated street world (:class:`StreetWorld`: road, scenery, objects, ego trajectory) and its
procedural generation (:func:`build_world`) from the object models of :mod:`holoscene.sim.street.models`."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import models as W
from ..render import Scene
from .config import StreetConfig

__all__ = ["StreetWorld", "build_world"]


@dataclass
class StreetWorld:
    """The generated world: road path, static scenery parts (world frame), objects, ego trajectory."""

    path: W.RoadPath
    scenery: list[W.Part]          # T_obj_part is the world pose here
    objects: list[W.SimObject]
    ego_s0: float
    config: StreetConfig
    s_range: tuple[float, float]
    crosswalk_s: float

    def time(self, k: int) -> float:
        """Time (s) of frame ``k``."""
        return k / self.config.fps

    def ego_pose(self, t: float) -> np.ndarray:
        """GT T_world_base at time t."""
        x, y, th = self.path.point(self.ego_s0 + self.config.ego_speed * t, W.EGO_D)
        return W.pose_xy_yaw(x, y, th)

    def scene_at(self, t: float, only: int | None = None) -> Scene:
        """Ray-casting scene at time t (``only``: just the object with this id, for visibility tests)."""
        sc = Scene()
        if only is None:
            sc.add_plane([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], W.ASPHALT)
            for p in self.scenery:
                _add_part(sc, np.eye(4), p, -1)
        for ob in self.objects:
            if only is not None and ob.id != only:
                continue
            T = ob.pose(self.path, t)
            for p in ob.parts_at(t):
                _add_part(sc, T, p, ob.id)
        return sc


def _add_part(sc: Scene, T_world_obj: np.ndarray, p: W.Part, object_id: int) -> int:
    T = T_world_obj @ p.T_obj_part
    if p.kind == "box":
        return sc.add_box(T, p.params, p.material, object_id)
    if p.kind == "cylinder":
        return sc.add_cylinder(T, p.params[0], p.params[1], p.material, object_id)
    if p.kind == "sphere":
        return sc.add_sphere(T[:3, 3], p.params[0], p.material, object_id)
    if p.kind == "quad":
        return sc.add_quad(T, p.params[0], p.params[1], p.material, object_id)
    raise ValueError(f"unknown part kind {p.kind!r}")


# ---- world generation ---------------------------------------------------------------------------------
def _child_rng(rng: np.random.Generator) -> np.random.Generator:
    """Independent generator seeded by one draw of ``rng`` (an object's appearance then never shifts the
    draws of the rest of the world)."""
    return np.random.default_rng(int(rng.integers(2**62)))


def build_world(cfg: StreetConfig) -> StreetWorld:
    """Generate the street for ``cfg.seed`` (deterministic)."""
    cfg.validate()
    rng = np.random.default_rng(cfg.seed)
    path = W.RoadPath(cfg.straight, cfg.curve_radius)
    duration = (cfg.frames - 1) / cfg.fps
    ego_s0 = 0.0
    travel = cfg.ego_speed * duration
    s_lo, s_hi = ego_s0 - 15.0, ego_s0 + travel + 75.0
    crosswalk_s = ego_s0 + travel + rng.uniform(10.0, 16.0)
    scenery: list[W.Part] = []

    def strip(d_in: float, d_out: float, z0: float, h: float, mat: int, seg: float = 4.0) -> None:
        """Boxes covering lateral [d_in, d_out] (either side sign) along the whole street."""
        dm, width = (d_in + d_out) / 2, abs(d_out - d_in)
        s = s_lo
        while s < s_hi:
            sc = s + seg / 2
            x, y, th = path.point(sc, dm)
            length = seg * (path.scale(dm) if sc > path.straight else 1.0) + 0.08
            scenery.append(W.Part("box", W.pose_xy_yaw(x, y, th, z0 + h / 2), (length, width, h), mat))
            s += seg

    for side in (1.0, -1.0):
        strip(side * W.CURB_IN, side * (W.CURB_IN + W.CURB_W), 0.0, W.CURB_H, W.CURB)
        strip(side * (W.CURB_IN + W.CURB_W), side * W.WALK_OUT, 0.0, W.CURB_H, W.SIDEWALK)
        strip(side * W.WALK_OUT, side * W.YARD_OUT, 0.0, 0.05, W.GRASS, seg=6.0)

    def flat_quad(s: float, d: float, length: float, width: float, mat: int, z: float = 0.004) -> None:
        x, y, th = path.point(s, d)
        scenery.append(W.Part("quad", W.pose_xy_yaw(x, y, th, z), (length, width), mat))

    # Lane markings: dashed centre line (3 m on 9 m), solid edge lines, zebra crossing.
    s = s_lo
    while s < s_hi:
        if abs(s - crosswalk_s) > 4.0:
            flat_quad(s + 1.5, 0.0, 3.0, 0.15, W.PAINT)
        s += 9.0
    s = s_lo
    while s < s_hi:
        for side in (1.0, -1.0):
            if abs(s + 1.5 - crosswalk_s) > 3.5:
                flat_quad(s + 1.5, side * (W.LANE_W - 0.1), 3.0 * path.scale(side * W.LANE_W) + 0.05, 0.15,
                          W.PAINT)
        s += 3.0
    for k in range(-3, 4):
        flat_quad(crosswalk_s, k * 1.0, 3.0, 0.5, W.PAINT)

    objects: list[W.SimObject] = []

    def add(cls, size, parts_at, motion, moving=False, obstacle=("rect",), **attr) -> W.SimObject:
        ob = W.SimObject(len(objects), cls, tuple(float(v) for v in size), parts_at, motion, moving, obstacle,
                         attr, on_surface=cls == "pedestrian")
        objects.append(ob)
        return ob

    def vehicle(kind: str):
        paint = W.PAINT0 + int(rng.integers(len(W.VEHICLE_COLORS)))
        maker = {"car": W.make_car, "van": W.make_van, "truck": W.make_truck}[kind]
        size, parts = maker(rng, paint)
        return size, parts, paint

    def vehicle_kind(p_truck: float = 0.08, p_van: float = 0.2) -> str:
        u = rng.uniform()
        return "truck" if u < p_truck else ("van" if u < p_truck + p_van else "car")

    # Buildings (both sides), with their facade towards the road.
    for side in (1.0, -1.0):
        s = s_lo - rng.uniform(0, 8)
        while s < s_hi + 10:
            length = rng.uniform(8.0, 20.0)
            depth = rng.uniform(9.0, 14.0)
            height = rng.uniform(6.5, 22.0)
            setback = rng.uniform(10.5, 13.0)
            parts = W.make_building(rng, length, depth, height)
            sc = s + length / 2
            d = side * (setback + depth / 2)
            yaw = 0.0 if side < 0 else math.pi
            add("building", (length, depth, height), W._fixed(parts), W._static(sc, d, yaw))
            s += length + rng.uniform(0.5, 4.0)

    # Trees and street lamps on the sidewalks near the curb.
    for side in (1.0, -1.0):
        s = s_lo + rng.uniform(0, 6)
        while s < s_hi:
            if abs(s - crosswalk_s) > 4.0:
                size, parts, trunk_r = W.make_tree(rng)
                add("tree", size, W._fixed(parts), W._static(s, side * (W.CURB_IN + 0.9 + rng.uniform(0, 0.3))),
                    obstacle=("circle", trunk_r))
            s += rng.uniform(9.0, 15.0)
        s = s_lo + rng.uniform(0, 10)
        while s < s_hi:
            size, parts = W.make_pole(toward_road=-1.0)
            yaw = 0.0 if side > 0 else math.pi  # arm (object -y) towards the road
            add("pole", size, W._fixed(parts), W._static(s, side * (W.CURB_IN + 0.45), yaw),
                obstacle=("circle", 0.08))
            s += rng.uniform(22.0, 30.0)

    # Parked vehicles in both parking lanes (none on the crossing).
    for side in (1.0, -1.0):
        s = s_lo + rng.uniform(0, 3)
        while s < s_hi:
            kind = vehicle_kind(0.05, 0.2)
            size, parts, paint = vehicle(kind)
            sc = s + size[0] / 2
            if rng.uniform() < cfg.n_parked_fill and abs(sc - crosswalk_s) > size[0] / 2 + 3.0:
                d = side * (W.LANE_W + W.PARK_W / 2 + rng.uniform(-0.1, 0.1))
                yaw = (0.0 if side < 0 else math.pi) + rng.uniform(-0.03, 0.03)
                add(kind, size, W._fixed(parts), W._static(sc, d, yaw), color=W.VEHICLE_COLORS[paint - W.PAINT0])
            s += size[0] + rng.uniform(1.0, 3.5)

    # Moving vehicles: lead vehicle(s) in the ego lane, oncoming traffic in the left lane.
    s_next = ego_s0 + rng.uniform(14.0, 22.0)
    for _ in range(cfg.n_lead):
        kind = vehicle_kind(0.1, 0.25)
        size, parts, paint = vehicle(kind)
        v = cfg.ego_speed * rng.uniform(0.9, 1.1)
        s0 = s_next + size[0] / 2
        add(kind, size, W._fixed(parts), (lambda t, s0=s0, v=v: (s0 + v * t, W.EGO_D, 0.0)), moving=True,
            color=W.VEHICLE_COLORS[paint - W.PAINT0], speed=v)
        s_next = s0 + size[0] / 2 + rng.uniform(12.0, 20.0)
    s_next = ego_s0 + rng.uniform(15.0, 25.0)
    for _ in range(cfg.n_oncoming):
        kind = vehicle_kind(0.12, 0.25)
        size, parts, paint = vehicle(kind)
        v = rng.uniform(7.0, 11.0)
        s0 = s_next + size[0] / 2
        add(kind, size, W._fixed(parts), (lambda t, s0=s0, v=v: (s0 - v * t, -W.EGO_D, math.pi)), moving=True,
            color=W.VEHICLE_COLORS[paint - W.PAINT0], speed=v)
        s_next = s0 + size[0] / 2 + rng.uniform(10.0, 30.0)

    # Pedestrians: walking along the sidewalks, and some on the zebra crossing.
    for i in range(cfg.n_pedestrians):
        side = 1.0 if rng.uniform() < 0.5 else -1.0
        d = side * rng.uniform(W.CURB_IN + 1.6, W.WALK_OUT - 0.5)
        s0 = rng.uniform(ego_s0 + 3.0, s_hi - 10.0)
        direction = 1.0 if rng.uniform() < 0.5 else -1.0
        v = rng.uniform(0.9, 1.6) if rng.uniform() < 0.85 else 0.0
        size, parts_at, attrs = W.make_pedestrian(_child_rng(rng), v)
        yaw = 0.0 if direction > 0 else math.pi
        add("pedestrian", size, parts_at, (lambda t, s0=s0, d=d, v=v * direction, yaw=yaw: (s0 + v * t, d, yaw)),
            moving=v > 0, speed=v, **attrs)
    for i in range(int(rng.integers(1, 3))):
        v = rng.uniform(1.1, 1.5)
        d0 = -(W.CURB_IN + rng.uniform(-1.0, 2.0))
        s0 = crosswalk_s + rng.uniform(-1.0, 1.0)
        size, parts_at, attrs = W.make_pedestrian(_child_rng(rng), v)
        add("pedestrian", size, parts_at, (lambda t, s0=s0, d0=d0, v=v: (s0, d0 + v * t, math.pi / 2)),
            moving=True, speed=v, **attrs)

    return StreetWorld(path, scenery, objects, ego_s0, cfg, (s_lo, s_hi), crosswalk_s)

