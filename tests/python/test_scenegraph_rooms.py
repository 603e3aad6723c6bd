"""Rooms from where the camera stands (scenegraph.rooms.FloorPlan) against the simulator's GT rooms, and the
scene-type segmentation it falls back to; room membership of the pipeline's graph (scenegraph.evaluate)."""
import cv2
import numpy as np
import pytest

from holoscene.io.tum_rgbd import decode_depth, read_tum_rgbd
from holoscene.pipelines.scenegraph_indoor import SceneGraphConfig, run_scenegraph
from holoscene.scenegraph import SceneGraph
from holoscene.scenegraph.evaluate import evaluate_rooms, match_objects
from holoscene.scenegraph.model import SCENE_TYPES
from holoscene.scenegraph.rooms import FloorPlan, RoomConfig, RoomTracker
from holoscene.sim.geometry import look_at
from holoscene.sim.indoor import generate_indoor
from holoscene.sim.indoor.config import IndoorConfig
from holoscene.sim.indoor.render import build_render_world
from holoscene.sim.indoor.world import build_world


def gt_room_of(gt: SceneGraph, xy, margin: float = 0.0) -> str | None:
    for r in gt.rooms.values():
        c, s = r.box.center, r.box.size
        if abs(xy[0] - c[0]) <= s[0] / 2 - margin and abs(xy[1] - c[1]) <= s[1] / 2 - margin:
            return r.id
    return None  # in a wall or a doorway


def frames_of(seq_dir):
    seq = read_tum_rgbd(seq_dir)
    for f in seq.frames:
        d = decode_depth(cv2.imread(str(f.depth_path), cv2.IMREAD_UNCHANGED), seq.intrinsics.depth_factor)
        yield seq.intrinsics.K, f.T_world_cam, d


@pytest.fixture(scope="module")
def two_rooms(tmp_path_factory):
    out = tmp_path_factory.mktemp("rooms2")
    generate_indoor(out, ["kitchen", "office"], 48, seed=31, progress=False,
                    config=IndoorConfig(trajectory="explore"))
    return out


@pytest.mark.parametrize("yaw_deg", [0.0, 30.0])
def test_floor_plan_finds_the_simulated_rooms_and_where_the_camera_stands(two_rooms, yaw_deg):
    """Also with the world frame turned by 30 deg about z (walls oblique to the grid: the same depth images,
    every pose turned)."""
    gt = SceneGraph.load(two_rooms / "gt_graph.json")
    a = np.radians(yaw_deg)
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    turn = np.eye(4)
    turn[:2, :2] = R
    plan = FloorPlan()
    cams = []
    for K, T, d in frames_of(two_rooms):
        plan.add_depth(d, K, turn @ T)
        cams.append(T[:2, 3])
    labels, n = plan.regions()
    assert n == len(gt.rooms) == 2
    # each found room is one GT room: camera positions inside a GT room, away from its walls (a doorway is
    # shared), get its label, and nearly all positions the GT room's
    lab = plan.label_points(labels, np.array(cams) @ R.T)
    truth = [gt_room_of(gt, c) for c in cams]
    inner = [gt_room_of(gt, c, margin=0.5) for c in cams]
    to_gt = {}
    for l, t in zip(lab, inner):
        if t is not None:
            to_gt.setdefault(int(l), set()).add(t)
    assert sorted(len(v) for v in to_gt.values()) == [1, 1] and len(set.union(*to_gt.values())) == 2
    name = {l: next(iter(v)) for l, v in to_gt.items()}
    ok = [name[int(l)] == t for l, t in zip(lab, truth) if t is not None]
    assert np.mean(ok) >= 0.95, np.mean(ok)
    objs = list(gt.objects.values())
    got = plan.label_points(labels, np.array([o.box.center[:2] for o in objs]) @ R.T)
    assert np.mean([name.get(int(l)) == o.room for l, o in zip(got, objs)]) >= 0.9


def test_tracker_rooms_follow_the_floor_plan_not_scene_type_flips(two_rooms):
    """Scene-type evidence that flips for 3 frames of every 10 (a look through the doorway) must not add rooms: with the
    floor plan the camera's position decides; without depth the flips do split the sequence."""
    gt = SceneGraph.load(two_rooms / "gt_graph.json")
    rt, blind = RoomTracker(RoomConfig(floor_plan=True)), RoomTracker(RoomConfig(floor_plan=False))
    kinds = {r.id: r.scene_type for r in gt.rooms.values()}
    for k, (K, T, d) in enumerate(frames_of(two_rooms)):
        here = kinds.get(gt_room_of(gt, T[:2, 3]), "office")
        other = "living_room"
        post = {here: 0.9, other: 0.1} if k % 10 < 7 else {here: 0.05, other: 0.95}
        rt.add_frame(post, T, d, K)
        blind.add_frame(post)
    objs = list(gt.objects.values())
    seen = {o.attributes["instance"]: [] for o in objs}  # the frames each GT object is in (instance images)
    for k, f in enumerate(read_tum_rgbd(two_rooms).frames):
        im = cv2.imread(str(two_rooms / "gt" / "instances" / f"{f.rgb_path.stem}.png"), cv2.IMREAD_UNCHANGED)
        for v in np.unique(im):
            if int(v) in seen:
                seen[int(v)].append(k)
    rooms, types = rt.final_rooms([seen[o.attributes["instance"]] for o in objs], [o.box.center for o in objs])
    assert len(types) == 2 and sorted(types) == sorted(kinds.values())
    for r in set(rooms):  # each room holds the objects of one GT room, named by its scene type
        members = [o for o, rr in zip(objs, rooms) if rr == r]
        assert np.mean([kinds[o.room] == types[r] for o in members]) >= 0.85  # small things at a wall may stray
    assert len(blind.room_type) > 2  # the flips split the scene-type segmentation


def test_one_room_and_no_depth_keep_the_scene_type_segmentation():
    assert RoomTracker().plan is not None and RoomTracker(RoomConfig(floor_plan=False)).plan is None  # the default
    rt = RoomTracker(RoomConfig(floor_plan=True))
    T = np.eye(4)
    T[:3, 3] = (1.0, 1.0, 1.35)
    rt.add_frame({SCENE_TYPES[2]: 0.9}, T, np.full((48, 64), np.nan), np.array([[50, 0, 32], [0, 50, 24], [0, 0, 1.0]]))
    assert rt.final_rooms([[0], [0]], [(1, 1, 0.5), (2, 1, 0.5)]) == ([0, 0], [SCENE_TYPES[2]])
    assert FloorPlan().regions()[1] == 0


def test_pipeline_puts_every_object_in_its_gt_room(two_rooms):
    gt = SceneGraph.load(two_rooms / "gt_graph.json")
    cfg = SceneGraphConfig().updated({"rooms.floor_plan": True})
    g = run_scenegraph(two_rooms, cfg, variants=("full",), progress=False).graphs["full"]
    m = evaluate_rooms(g, gt)
    assert m["predicted"] == m["gt"] == 2
    assert m["matched"] >= 10 and m["wrong_room"] == 0, m
    # the door (from its tags) is among them: a door belongs to the room its open leaf stands in, the one it opens
    # into (docs/scene_graph_schema.md), on both sides; the tracker alone puts it where the camera saw it most
    door = next(o for o in gt.objects.values() if o.category == "door")
    assert door.room == door.attributes["connects"][1] == gt_room_of(gt, door.box.center)
    pred = match_objects(g, gt)
    assert door.id in pred.values()


def test_looking_through_a_doorway_without_crossing_it_adds_no_room():
    """A camera that walks a small loop in the kitchen and looks through the doorway into the office every third
    frame (scripted scene evidence says office then): it stands in one room all along, and the kitchen's objects
    make one kitchen; the scene-type segmentation alone splits at the first look through the doorway."""
    world = build_world(["kitchen", "office"], 5)
    rw = build_render_world(world)
    a, b = world.rooms
    y_door = sum(world.doors[0]["y"]) / 2
    K = np.array([[131.25, 0, 80], [0, 131.25, 60], [0, 0, 1.0]])  # 160 x 120, the simulator's field of view
    rt, blind = RoomTracker(RoomConfig(floor_plan=True)), RoomTracker(RoomConfig(floor_plan=False))
    cams = []
    for k in range(36):
        ang = 2 * np.pi * k / 36
        p = np.array([(a.x0 + a.x1) / 2 + 0.6 * np.cos(ang), (a.y0 + a.y1) / 2 + 0.6 * np.sin(ang), 1.35])
        through = k % 3 == 0
        T = look_at(p, (b.x1 - 0.5, y_door, 1.2) if through else (p[0] + np.cos(2 * ang), p[1] + np.sin(2 * ang), 1.2))
        depth = rw.scene.cast_camera(K, T, 160, 120).depth.astype(np.float64)
        post = {b.scene_type: 0.9, a.scene_type: 0.1} if through else {a.scene_type: 0.9, b.scene_type: 0.1}
        rt.add_frame(post, T, depth, K)
        blind.add_frame(post)
        cams.append(p[:2])
    labels, n = rt.plan.regions()
    assert n >= 2  # the office's floor seen through the doorway is a room of its own, not the kitchen's
    assert len(set(rt.plan.label_points(labels, np.array(cams)).tolist())) == 1
    kitchen = [o for o in world.objects if o.room == a.id]
    rooms, types = rt.final_rooms([list(range(36))] * len(kitchen), [tuple(o.box().center) for o in kitchen])
    assert set(rooms) == {0} and types == ["kitchen"]
    assert len(blind.room_type) > 1


def cupboard_room(kinds: tuple[str, str], merge: bool = True) -> RoomTracker:
    """A 4 x 3 m room (0.1 m cells) walled all round, whose floor was seen in pieces, with a 0.7 m cupboard front
    on the line i = 25: the closed line crosses the whole room. The camera stood on both sides of it, with scene
    evidence ``kinds`` (side i < 25, side i > 25)."""
    rt = RoomTracker(RoomConfig(floor_plan=True, merge_inferred_walls=merge))
    plan = rt.plan
    shape = (50, 40)
    plan.hits, plan.free, plan.stood = (np.zeros(shape, np.int32) for _ in range(3))
    plan.origin = np.zeros(2, np.int64)
    plan.free[5:45, 5:35] = 3
    plan.free[24:27, [15, 25]] = 0  # floor never seen: the free stretches on the line stay short
    for sl in ((4, slice(4, 36)), (45, slice(4, 36)), (slice(4, 46), 4), (slice(4, 46), 35)):
        plan.hits[sl], plan.free[sl] = 5, 0
    plan.hits[25, 5:12], plan.free[25, 5:12] = 5, 0  # the cupboard's front
    for k, (i, kind) in enumerate(((12, kinds[0]), (38, kinds[1]))):
        ev = np.log(np.array([0.9 if t == kind else 0.01 for t in SCENE_TYPES]))
        for j in (12, 20, 28):
            rt._stood[(i, j)] = (3 * k, ev)
            plan.stood[i, j] = 1
    rt.n_frames = 6
    return rt


def test_rooms_parted_only_by_an_inferred_line_merge_when_of_one_type():
    centres = [((i + 0.5) * 0.1, 2.0, 0.5) for i in (10, 15, 33, 40)]  # two objects on each side
    assert cupboard_room(("kitchen", "kitchen"), merge=False).final_rooms([[0]] * 4, centres)[1] == ["kitchen"] * 2
    assert cupboard_room(("kitchen", "kitchen")).final_rooms([[0]] * 4, centres) == ([0, 0, 0, 0], ["kitchen"])
    # two rooms of different scene types stay apart, whatever parts them
    assert cupboard_room(("kitchen", "office")).final_rooms([[0]] * 4, centres) == ([0, 0, 1, 1], ["kitchen", "office"])


@pytest.mark.parametrize("band", [(2.4, 1.6), (float("nan"), 2.0), (-1.0, 2.0), (1.0, float("inf"))])
def test_wall_band_must_be_a_finite_low_high_pair(band):
    with pytest.raises(ValueError, match="wall_band"):
        RoomConfig.from_dict({"wall_band": list(band)})
    assert RoomConfig(wall_band=(2.0, 2.0)).wall_band == (2.0, 2.0)


def _level_camera(height: float = 1.5) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = [[1, 0, 0], [0, 0, 1], [0, -1, 0]]  # camera looking along +y, image down = world -z
    T[2, 3] = height
    return T


@pytest.mark.parametrize("what,bad", [("T_world_cam", np.full((4, 4), np.nan)), ("T_world_cam", np.eye(3)),
                                      ("K", np.zeros((3, 3))), ("K", np.full((3, 3), np.inf)),
                                      ("depth", np.ones(10))])
def test_room_tracker_rejects_bad_pose_intrinsics_and_depth(what, bad):
    args = {"T_world_cam": _level_camera(), "K": np.array([[500.0, 0, 80], [0, 500, 60], [0, 0, 1]]),
            "depth": np.full((120, 160), 3.0, np.float32)}
    args[what] = bad
    with pytest.raises(ValueError, match=what):
        RoomTracker().add_frame({"office": 1.0}, **args)


def test_floor_plan_refuses_rays_to_absurdly_far_wall_hits():
    # the row through the principal point sees the wall band (camera at 2 m) 1e7 m away: 1e8 cells per ray
    K = np.array([[500.0, 0, 80], [0, 500, 56], [0, 0, 1]])
    with pytest.raises(ValueError, match="FloorPlan.add_depth"):
        FloorPlan().add_depth(np.full((120, 160), 1e7, np.float32), K, _level_camera(2.0))


@pytest.mark.parametrize("centres", [[(1.0, 1.0, 0.5)], [(np.nan, 1.0, 0.5), (2.0, 1.0, 0.5)],
                                     [(1.0,), (2.0, 1.0)], [(np.inf, 1.0), (2.0, 1.0)]])
def test_final_rooms_rejects_missing_or_non_finite_object_centres(centres):
    with pytest.raises(ValueError, match="object_centers"):
        RoomTracker().final_rooms([[0], [0]], centres)
