"""Procedural multi-room indoor world sampled from :mod:`holoscene.sim.indoor.grammar`.

World frame: metres, z up, floor at z = 0. Rooms are laid out in a row along +x, consecutive rooms share a wall
with a doorway (an open door leaf carries an AprilTag on each face). Every object has a local frame at the
centre of its footprint on its bottom face (z = 0 local), local +y = back (towards the wall for wall furniture),
front = -y; ``yaw`` rotates local into world about z. Objects are lists of analytic parts (box, cylinder,
sphere, tag quad) in that frame, so the ground-truth box is exactly the union of the parts.

Deterministic: the same (scene types, seed) gives the same world.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ...scenegraph import Box3D, ObjectNode, Relation, RoomNode, SceneGraph
from ...scenegraph.relations import nearest_by_gap
from ..geometry import pose, rot_z
from .grammar import CATEGORIES, SCENE_GRAMMAR, WOOD, normalise_scene_type
from .models import Part, Surface, _box, _shade, build_model, tag_pose

__all__ = ["WorldObject", "Room", "Tag", "IndoorWorld", "build_world", "TAG_FAMILY", "WALL_HEIGHT",
           "WALL_THICKNESS"]

TAG_FAMILY = "tag36h11"
WALL_HEIGHT = 2.8
WALL_THICKNESS = 0.1
DOOR_WIDTH = 0.9
DOOR_HEIGHT = 2.05
ADJACENCY_TIE = 0.02  # m: box gaps this close count as equal (a row of touching books)
WOOD_COLORS = {tuple(c) for c in WOOD}


@dataclass
class Room:
    """An axis-aligned room [x0, x1] x [y0, y1] of a scene type."""
    id: str
    scene_type: str
    x0: float
    x1: float
    y0: float
    y1: float
    height: float = WALL_HEIGHT

    def contains(self, x: float, y: float, margin: float = 0.0) -> bool:
        """Whether (x, y) lies in the room grown by ``margin``."""
        return self.x0 - margin <= x <= self.x1 + margin and self.y0 - margin <= y <= self.y1 + margin

    @property
    def center(self) -> np.ndarray:
        """Centre of the room's volume."""
        return np.array([(self.x0 + self.x1) / 2, (self.y0 + self.y1) / 2, self.height / 2])

    def box(self) -> Box3D:
        """The room's volume as a Box3D."""
        return Box3D(self.center, (self.x1 - self.x0, self.y1 - self.y0, self.height), 0.0)


@dataclass
class Tag:
    """An AprilTag quad: ``T_world_tag`` (quad frame: x = tag right, y = tag down, z = into the face),
    ``size`` = full bitmap side including the white border (metres)."""

    tag_id: int
    object_id: str
    size: float
    T_world_tag: np.ndarray
    family: str = TAG_FAMILY

    def corners_world(self) -> np.ndarray:
        """(4, 3) world corners of the black square in libapriltag's order (bottom-left, bottom-right,
        top-right, top-left of the upright tag), matching AprilTagDetection.corners."""
        b = 0.5 * self.size * 8.0 / 10.0  # tag36h11: black square = 8 of 10 cells
        local = np.array([[-b, b, 0], [b, b, 0], [b, -b, 0], [-b, -b, 0]], dtype=float)
        return local @ self.T_world_tag[:3, :3].T + self.T_world_tag[:3, 3]

    def center_world(self) -> np.ndarray:
        """Tag centre in the world frame."""
        return self.T_world_tag[:3, 3].copy()


@dataclass
class WorldObject:
    """One object of the world: category, room, pose, parts and support relations."""
    index: int
    category: str
    room: str
    yaw: float
    position: np.ndarray          # world position of the local origin (footprint centre, bottom)
    parts: list[Part]
    color: tuple[int, int, int]
    surfaces: list[Surface] = field(default_factory=list)
    supporter: str | None = None
    inside: bool = False
    tags: list[int] = field(default_factory=list)
    attributes: dict = field(default_factory=dict)

    @property
    def id(self) -> str:
        """Node id (``obj_<index>``)."""
        return f"obj_{self.index}"

    @property
    def T_world_obj(self) -> np.ndarray:
        """4x4 pose of the object."""
        return pose(rot_z(self.yaw), self.position)

    def local_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned (min, max) corners in the object's frame."""
        los, his = zip(*(p.local_bounds() for p in self.parts if p.shape != "quad"))
        return np.min(los, axis=0), np.max(his, axis=0)

    def box(self) -> Box3D:
        """The object's oriented 3D box in the world."""
        lo, hi = self.local_bounds()
        c_local = 0.5 * (lo + hi)
        center = self.T_world_obj[:3, :3] @ c_local + self.position
        return Box3D(center, hi - lo, self.yaw)

    def footprint(self, margin: float = 0.0) -> "OBB2":
        """The oriented 2D footprint grown by ``margin``."""
        lo, hi = self.local_bounds()
        c = self.T_world_obj[:3, :3] @ (0.5 * (lo + hi)) + self.position
        return OBB2(c[0], c[1], hi[0] - lo[0] + 2 * margin, hi[1] - lo[1] + 2 * margin, self.yaw)


@dataclass
class OBB2:
    """Oriented rectangle in the xy plane."""

    cx: float
    cy: float
    sx: float
    sy: float
    yaw: float

    def corners(self) -> np.ndarray:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        hx, hy = self.sx / 2, self.sy / 2
        loc = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
        return loc @ np.array([[c, s], [-s, c]]) + np.array([self.cx, self.cy])

    def overlaps(self, other: "OBB2") -> bool:
        a, b = self.corners(), other.corners()
        for poly in (a, b):
            for i in range(4):
                e = poly[(i + 1) % 4] - poly[i]
                n = np.array([-e[1], e[0]])
                pa, pb = a @ n, b @ n
                if pa.max() <= pb.min() or pb.max() <= pa.min():
                    return False
        return True



@dataclass
class IndoorWorld:
    """A generated apartment: rooms, objects, structure parts, tags."""
    rooms: list[Room]
    objects: list[WorldObject]
    structure: list[tuple[Part, str]]   # (part in world frame, room id) walls / floors / ceilings
    tags: list[Tag]
    doors: list[dict]
    seed: int
    relations: list[Relation] = field(default_factory=list)

    def object(self, obj_id: str) -> WorldObject:
        """The object of node id ``obj_id``."""
        return self.objects[int(obj_id.split("_")[1])]

    def room_at(self, x: float, y: float) -> Room:
        """The room containing (x, y), else the nearest one."""
        best = min(self.rooms, key=lambda r: max(r.x0 - x, x - r.x1, 0) + max(r.y0 - y, y - r.y1, 0))
        return best

    def compute_relations(self) -> list[Relation]:
        """The ground-truth relations: support (on, inside), nearest same-kind neighbours (next to, near) and
        doors between rooms; also kept in ``relations``."""
        rels: list[Relation] = []
        for o in self.objects:
            if o.supporter is not None:
                rels.append(Relation(o.id, o.supporter, "support", "on"))
                if o.inside:
                    rels.append(Relation(o.id, o.supporter, "parent", "inside"))
        # Adjacency: each object -> its nearest object of the same kind in the same room (pairs once; by the box
        # gap, ties within ADJACENCY_TIE broken by the nearest centre: scenegraph.relations.nearest_by_gap).
        seen = set()
        boxes = {o.id: o.box() for o in self.objects}
        for o in self.objects:
            kind = CATEGORIES.get(o.category, {}).get("kind", "furniture")
            cands = [p for p in self.objects
                     if p is not o and p.room == o.room
                     and CATEGORIES.get(p.category, {}).get("kind", "furniture") == kind
                     and p.id != o.supporter and o.id != p.supporter]
            k, best_d = nearest_by_gap(boxes[o.id], [boxes[p.id] for p in cands], ADJACENCY_TIE)
            if k < 0 or best_d > 1.5:
                continue
            best = cands[k]
            key = frozenset((o.id, best.id))
            if key in seen:
                continue
            seen.add(key)
            rels.append(Relation(o.id, best.id, "adjacency", "next to" if best_d < 0.5 else "near",
                                 attributes={"nearest": True, "distance": round(best_d, 4)}))
        for door in self.doors:
            rels.append(Relation(door["rooms"][0], door["rooms"][1], "adjacency", "next to",
                                 attributes={"door": door["object_id"]}))
        self.relations = rels
        return rels

    def to_scene_graph(self) -> SceneGraph:
        """The world's ground-truth scene graph."""
        g = SceneGraph(attributes={"source": "holoscene.sim.indoor", "seed": self.seed, "frame": "world, z up",
                                   "apriltag_family": TAG_FAMILY})
        for r in self.rooms:
            g.add_room(RoomNode(r.id, r.scene_type, r.box(), {}))
        for o in self.objects:
            attrs = dict(o.attributes)
            attrs["instance"] = o.index + 1
            if o.tags:
                attrs["apriltags"] = list(o.tags)
            if o.surfaces:
                attrs["support_surfaces_z"] = [round(float(o.position[2] + s.z), 6) for s in o.surfaces]
            g.add_object(ObjectNode(o.id, o.category, o.box(), room=o.room, color=o.color, attributes=attrs))
        for rel in self.relations or self.compute_relations():
            g.add_relation(rel)
        g.validate()
        return g


class _Builder:
    def __init__(self, scene_types: list[str], seed: int) -> None:
        self.rng = np.random.default_rng(seed)
        self.seed = seed
        self.scene_types = scene_types
        self.rooms: list[Room] = []
        self.objects: list[WorldObject] = []
        self.structure: list[tuple[Part, str]] = []
        self.tags: list[Tag] = []
        self.doors: list[dict] = []
        self.reserved: dict[str, list[OBB2]] = {}

    # -- layout --
    def layout(self) -> None:
        rng = self.rng
        depths = [rng.uniform(*SCENE_GRAMMAR[s]["room_size"][1]) for s in self.scene_types]
        D = float(np.round(max(depths), 2))
        x = 0.0
        for i, s in enumerate(self.scene_types):
            W = float(np.round(rng.uniform(*SCENE_GRAMMAR[s]["room_size"][0]), 2))
            self.rooms.append(Room(f"room_{i}", s, x, x + W, 0.0, D))
            self.reserved[f"room_{i}"] = []
            x += W + WALL_THICKNESS
        t, H = WALL_THICKNESS, WALL_HEIGHT
        wall_colors = [(214, 208, 196), (196, 206, 214), (220, 214, 200), (205, 214, 200), (226, 222, 216)]
        for i, r in enumerate(self.rooms):
            wc = wall_colors[int(rng.integers(len(wall_colors)))]
            floor_tex = "tiles" if r.scene_type in ("kitchen", "bathroom") else "floor"
            floor_col = (200, 200, 196) if floor_tex == "tiles" else (150, 110, 75)
            if r.scene_type in ("office", "conference_room"):
                floor_tex, floor_col = "carpet", (110, 112, 120)
            self.structure.append((_box((r.x1 - r.x0 + t, r.y1 - r.y0 + 2 * t, 0.05),
                                        ((r.x0 + r.x1) / 2, (r.y0 + r.y1) / 2, -0.025), floor_col, floor_tex), r.id))
            self.structure.append((_box((r.x1 - r.x0 + t, r.y1 - r.y0 + 2 * t, 0.05),
                                        ((r.x0 + r.x1) / 2, (r.y0 + r.y1) / 2, H + 0.025), (245, 245, 242)), r.id))
            for y in (r.y0 - t / 2, r.y1 + t / 2):
                self.structure.append((_box((r.x1 - r.x0 + 2 * t, t, H), ((r.x0 + r.x1) / 2, y, H / 2), wc, "wall"),
                                       r.id))
            if i == 0:
                self.structure.append((_box((t, r.y1 - r.y0, H), (r.x0 - t / 2, (r.y0 + r.y1) / 2, H / 2), wc,
                                            "wall"), r.id))
            if i == len(self.rooms) - 1:
                self.structure.append((_box((t, r.y1 - r.y0, H), (r.x1 + t / 2, (r.y0 + r.y1) / 2, H / 2), wc,
                                            "wall"), r.id))
            else:
                self._door_wall(r, self.rooms[i + 1], wc)

    def _door_wall(self, a: Room, b: Room, color) -> None:
        t, H = WALL_THICKNESS, WALL_HEIGHT
        xw = a.x1 + t / 2
        yd0 = float(np.round(self.rng.uniform(a.y0 + 0.4, a.y1 - 0.4 - DOOR_WIDTH - 0.1), 3))
        yd1 = yd0 + DOOR_WIDTH
        self.structure.append((_box((t, yd0 - a.y0, H), (xw, (a.y0 + yd0) / 2, H / 2), color, "wall"), a.id))
        self.structure.append((_box((t, a.y1 - yd1, H), (xw, (yd1 + a.y1) / 2, H / 2), color, "wall"), a.id))
        self.structure.append((_box((t, DOOR_WIDTH, H - DOOR_HEIGHT), (xw, (yd0 + yd1) / 2, (H + DOOR_HEIGHT) / 2),
                                    color, "wall"), a.id))
        # Door leaf, opened 90 degrees into room b, hinged at (b.x0, yd1).
        leaf_t = 0.04
        col = (170, 130, 90)
        parts = [_box((DOOR_WIDTH - 0.02, leaf_t, DOOR_HEIGHT - 0.01), (0, 0, (DOOR_HEIGHT - 0.01) / 2), col, "wood")]
        obj = WorldObject(len(self.objects), "door", b.id, 0.0,
                          np.array([b.x0 + 0.01 + (DOOR_WIDTH - 0.02) / 2, yd1 + leaf_t / 2 + 0.005, 0.0]),
                          parts, col, attributes={"connects": [a.id, b.id]})
        for normal in ((0, -1, 0), (0, 1, 0)):
            self._add_tag(obj, ((0.0, normal[1] * leaf_t / 2, 1.45), normal, (0, 0, 1), 0.24))
        self.objects.append(obj)
        self.doors.append({"object_id": obj.id, "rooms": [a.id, b.id], "x": xw, "y": (yd0, yd1)})
        clear = 1.0
        for room, x_in in ((a, a.x1 - clear / 2), (b, b.x0 + clear / 2)):
            self.reserved[room.id].append(OBB2(x_in, (yd0 + yd1) / 2, clear, DOOR_WIDTH + 0.3, 0.0))
        self.reserved[b.id].append(obj.footprint(0.05))

    def _add_tag(self, obj: WorldObject, slot) -> None:
        center, normal, up, size = slot
        tag_id = len(self.tags)
        T_local = tag_pose(np.eye(4), center, normal, up)
        obj.parts.append(Part("quad", T_local, (float(size), float(size)), (255, 255, 255), "tag", tag_id))
        self.tags.append(Tag(tag_id, obj.id, float(size), obj.T_world_obj @ T_local))
        obj.tags.append(tag_id)

    # -- furniture --
    def _new_object(self, category: str, room: Room, yaw: float, position, size=None, standing=False,
                    supporter=None, inside=False) -> WorldObject:
        spec = CATEGORIES[category]
        if size is None:
            size = np.array([self.rng.uniform(*r) for r in spec["size"]])
        palette = tuple(spec["colors"][int(self.rng.integers(len(spec["colors"])))])
        color = _shade(palette, self.rng.uniform(0.92, 1.08))
        parts, surfaces, slots = build_model(category, size, color, self.rng, standing, palette in WOOD_COLORS)
        obj = WorldObject(len(self.objects), category, room.id, float(yaw), np.asarray(position, float), parts,
                          color, surfaces, supporter, inside)
        obj.attributes["slots"] = slots
        return obj

    def _fits(self, room: Room, obj: "WorldObject", placed: list[OBB2]) -> bool:
        fp = obj.footprint(0.03)
        c = obj.footprint(0.0).corners()
        if c[:, 0].min() < room.x0 + 0.005 or c[:, 0].max() > room.x1 - 0.005:
            return False
        if c[:, 1].min() < room.y0 + 0.005 or c[:, 1].max() > room.y1 - 0.005:
            return False
        return not any(fp.overlaps(o) for o in placed + self.reserved[room.id])

    def furnish(self, room: Room) -> None:
        rng = self.rng
        g = SCENE_GRAMMAR[room.scene_type]
        wanted: list[str] = []
        for cat, rule in g["furniture"].items():
            if rng.random() < rule["p"]:
                lo, hi = rule["count"]
                wanted += [cat] * int(rng.integers(lo, hi + 1))
        # Big things first, chairs last (they go to tables/desks).
        order = {"bed": 0, "sofa": 0, "counter": 0, "refrigerator": 1, "table": 1, "desk": 1, "bathtub": 1,
                 "shelf": 2, "cabinet": 2, "sink": 2, "toilet": 2, "coffee_table": 3, "nightstand": 4, "chair": 5}
        wanted.sort(key=lambda c: order.get(c, 3))
        placed: list[OBB2] = []
        room_objs: list[WorldObject] = []
        chair_slots: list[tuple[np.ndarray, float]] = []
        for cat in wanted:
            spec = CATEGORIES[cat]
            obj = None
            for attempt in range(150):
                size = np.array([rng.uniform(*r) for r in spec["size"]])
                if cat == "chair" and chair_slots and attempt < 60:
                    k = int(rng.integers(len(chair_slots)))
                    (px, py), yaw = chair_slots[k]
                elif cat == "nightstand" and attempt < 60:
                    beds = [o for o in room_objs if o.category == "bed"]
                    if not beds:
                        continue
                    bed = beds[0]
                    bw = bed.local_bounds()[1][0] - bed.local_bounds()[0][0]
                    bd = bed.local_bounds()[1][1]
                    side = 1 if rng.random() < 0.5 else -1
                    local = np.array([side * (bw / 2 + size[0] / 2 + 0.04), bd - size[1] / 2, 0.0])
                    p = bed.T_world_obj[:3, :3] @ local + bed.position
                    px, py, yaw = p[0], p[1], bed.yaw
                elif cat == "coffee_table" and attempt < 60 and any(o.category == "sofa" for o in room_objs):
                    sofa = next(o for o in room_objs if o.category == "sofa")
                    sd = sofa.local_bounds()[0][1]
                    local = np.array([rng.normal(0, 0.05), sd - 0.45 - size[1] / 2, 0.0])
                    p = sofa.T_world_obj[:3, :3] @ local + sofa.position
                    px, py, yaw = p[0], p[1], sofa.yaw
                elif spec.get("wall"):
                    px, py, yaw = self._wall_pose(room, size)
                elif cat in ("table", "coffee_table"):
                    cx, cy = (room.x0 + room.x1) / 2, (room.y0 + room.y1) / 2
                    px, py = cx + rng.normal(0, 0.35), cy + rng.normal(0, 0.35)
                    yaw = (0.0 if room.x1 - room.x0 >= room.y1 - room.y0 else math.pi / 2) + rng.normal(0, 0.03)
                else:
                    px, py = rng.uniform(room.x0 + 0.4, room.x1 - 0.4), rng.uniform(room.y0 + 0.4, room.y1 - 0.4)
                    yaw = rng.uniform(-math.pi, math.pi)
                cand = self._new_object(cat, room, yaw, (px, py, 0.0), size)
                if self._fits(room, cand, placed):
                    obj = cand
                    break
            if obj is None:
                continue
            placed.append(obj.footprint(0.03))
            room_objs.append(obj)
            for slot in obj.attributes.get("slots", []):
                self._add_tag(obj, slot)
            self.objects.append(obj)
            if cat in ("desk", "table"):
                chair_slots += self._chair_slots(obj)
        self.furnish_small(room, room_objs)

    def _wall_pose(self, room: Room, size) -> tuple[float, float, float]:
        rng = self.rng
        w, d = size[0], size[1]
        wall = int(rng.integers(4))
        m = 0.02
        if wall in (0, 1):
            L0, L1 = room.x0 + w / 2 + m, room.x1 - w / 2 - m
            s = rng.uniform(L0, L1) if L1 > L0 else (L0 + L1) / 2
            return (s, room.y0 + d / 2 + 0.01, math.pi) if wall == 0 else (s, room.y1 - d / 2 - 0.01, 0.0)
        L0, L1 = room.y0 + w / 2 + m, room.y1 - w / 2 - m
        s = rng.uniform(L0, L1) if L1 > L0 else (L0 + L1) / 2
        return (room.x0 + d / 2 + 0.01, s, math.pi / 2) if wall == 2 else (room.x1 - d / 2 - 0.01, s, -math.pi / 2)

    def _chair_slots(self, obj: WorldObject) -> list[tuple[np.ndarray, float]]:
        lo, hi = obj.local_bounds()
        w, d = hi[0] - lo[0], hi[1] - lo[1]
        R = obj.T_world_obj[:3, :3]
        off = 0.3
        slots = []
        sides = [(-1, math.pi)] if obj.category == "desk" else [(-1, math.pi), (1, 0.0)]
        for sy, dyaw in sides:
            n = max(1, int(w // 0.7)) if obj.category == "table" else 1
            for k in range(n):
                x = (k + 0.5) * w / n - w / 2 if n > 1 else (-0.15 if obj.category == "desk" else 0.0)
                p = R @ np.array([x, sy * (d / 2 + off), 0.0]) + obj.position
                slots.append((p[:2], obj.yaw + dyaw))
        if obj.category == "table":
            for sx, dyaw in ((-1, -math.pi / 2), (1, math.pi / 2)):
                p = R @ np.array([sx * (w / 2 + off), 0.0, 0.0]) + obj.position
                slots.append((p[:2], obj.yaw + dyaw))
        return slots

    # -- small objects --
    def furnish_small(self, room: Room, furniture: list[WorldObject]) -> None:
        rng = self.rng
        rules = SCENE_GRAMMAR[room.scene_type]["objects"]
        for sup in furniture:
            if sup.category not in rules or not sup.surfaces:
                continue
            occupied: dict[int, list[OBB2]] = {i: [] for i in range(len(sup.surfaces))}
            for cat, rule in rules[sup.category].items():
                if rng.random() >= rule["p"]:
                    continue
                lo, hi = rule["count"]
                for _ in range(int(rng.integers(lo, hi + 1))):
                    self._place_small(room, sup, cat, occupied)

    def _place_small(self, room: Room, sup: WorldObject, cat: str, occupied) -> None:
        rng = self.rng
        spec = CATEGORIES[cat]
        for _ in range(40):
            si = int(rng.integers(len(sup.surfaces)))
            s = sup.surfaces[si]
            size = np.array([rng.uniform(*r) for r in spec["size"]])
            standing = cat == "book" and s.inside
            if standing:
                ext = np.array([size[2], size[0], size[1]])
                yaw_rel = 0.0 if rng.random() < 0.9 else math.pi
            else:
                ext = size
                yaw_rel = float(rng.integers(4)) * math.pi / 2 + (rng.normal(0, 0.2) if cat not in ("plate",) else 0)
                if cat in ("monitor", "tv", "laptop", "keyboard"):
                    yaw_rel = rng.normal(0, 0.15)  # screens face the front
            if ext[2] > s.clearance - 0.01:
                continue
            x0, x1, y0, y1 = s.rect
            rx, ry = abs(math.cos(yaw_rel)) * ext[0] + abs(math.sin(yaw_rel)) * ext[1], \
                abs(math.sin(yaw_rel)) * ext[0] + abs(math.cos(yaw_rel)) * ext[1]
            if rx > x1 - x0 or ry > y1 - y0:
                continue
            lx = rng.uniform(x0 + rx / 2, x1 - rx / 2)
            ly = rng.uniform(y0 + ry / 2, y1 - ry / 2)
            if cat in ("monitor", "tv") and not s.inside:
                ly = y1 - ry / 2  # against the back edge
            fp = OBB2(lx, ly, ext[0] + 0.01, ext[1] + 0.01, yaw_rel)
            if any(fp.overlaps(o) for o in occupied[si]):
                continue
            if any(fp.overlaps(OBB2((a + b) / 2, (c + e) / 2, b - a, e - c, 0.0)) for a, b, c, e in s.reserved):
                continue
            p = sup.T_world_obj[:3, :3] @ np.array([lx, ly, s.z]) + sup.position
            obj = self._new_object(cat, room, sup.yaw + yaw_rel, p, size, standing, sup.id, s.inside)
            obj.attributes.pop("slots", None)
            self.objects.append(obj)
            occupied[si].append(fp)
            return


def build_world(scene_types: list[str], seed: int) -> IndoorWorld:
    """Sample a building with one room per entry of ``scene_types`` (S-AOG scene type names)."""
    if not scene_types:
        raise ValueError("scene_types must name at least one room, got an empty list")
    types = [normalise_scene_type(s) for s in scene_types]
    b = _Builder(types, int(seed))
    b.layout()
    for r in b.rooms:
        b.furnish(r)
    for o in b.objects:
        o.attributes.pop("slots", None)
    w = IndoorWorld(b.rooms, b.objects, b.structure, b.tags, b.doors, int(seed))
    w.compute_relations()
    return w
