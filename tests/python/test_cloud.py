"""holoscene.cloud on rendered simulator frames: gravity from a pitched camera, boxes against the GT boxes."""
import math

import numpy as np
import pytest

from holoscene.cloud import GravityConfig, ObjectBoxConfig, estimate_gravity, fit_object_boxes, gravity_pose
from holoscene.sim.indoor.config import DepthNoise
from holoscene.sim.indoor.render import build_render_world
from holoscene.sim.indoor.world import build_world

K = np.array([[525.0, 0, 319.5], [0, 525.0, 239.5], [0, 0, 1]])


@pytest.fixture(scope="module")
def office():
    world = build_world(["office"], 5)
    return world, build_render_world(world)


def camera(position, yaw, pitch_deg):
    """T_world_cam of a camera at ``position`` looking along ``yaw`` (about z), pitched down by ``pitch_deg``."""
    f = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    p = math.radians(pitch_deg)
    z = math.cos(p) * f + np.array([0, 0, -math.sin(p)])
    x = np.cross(z, [0, 0, 1.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, :3] = np.stack([x, y, z], axis=1)
    T[:3, 3] = position
    return T


def render(rw, T, seed=0):
    hits = rw.scene.cast_camera(K, T, 640, 480)
    rng = np.random.default_rng(seed)
    return hits, rw.shade(hits, T, rng), rw.sensor_depth(hits, T, K, DepthNoise(), rng)


def desk_view(world):
    desk = next(o for o in world.to_scene_graph().objects.values() if o.category == "desk")
    c = np.asarray(desk.box.center)
    room = world.room_at(c[0], c[1])
    mid = np.array([(room.x0 + room.x1) / 2, (room.y0 + room.y1) / 2, 1.35])
    return desk, mid, math.atan2(c[1] - mid[1], c[0] - mid[0])


@pytest.mark.parametrize("pitch", [20.0, 35.0])
def test_gravity_from_a_pitched_camera(office, pitch):
    world, rw = office
    _, mid, yaw = desk_view(world)
    T = camera(mid, yaw, pitch)
    _, _, depth = render(rw, T)
    g = estimate_gravity(depth, K, config=GravityConfig(seed=1))
    assert g.valid
    truth = T[:3, :3].T @ np.array([0, 0, 1.0])
    assert math.degrees(math.acos(min(1.0, float(g.up_cam @ truth)))) < 1.5
    assert g.floor_height == pytest.approx(1.35, abs=0.05)
    # The gravity pose puts the floor at z = 0 and keeps the camera's pitch.
    Tg = gravity_pose(g)
    assert Tg[2, 3] == pytest.approx(1.35, abs=0.05)
    np.testing.assert_allclose(Tg[:3, :3].T @ [0, 0, 1], truth, atol=0.03)


def test_gravity_is_seeded_and_checks_input(office):
    world, rw = office
    _, mid, yaw = desk_view(world)
    _, _, depth = render(rw, camera(mid, yaw, 20))
    a = estimate_gravity(depth, K, config=GravityConfig(seed=3))
    b = estimate_gravity(depth, K, config=GravityConfig(seed=3))
    assert np.array_equal(a.up_cam, b.up_cam)
    with pytest.raises(ValueError, match="depth"):
        estimate_gravity(depth.astype(np.float64)[None], K)
    assert not estimate_gravity(np.full((48, 64), np.nan, np.float32), K).valid


def test_boxes_match_the_simulator_boxes(office):
    world, rw = office
    desk, mid, yaw = desk_view(world)
    T = camera(mid, yaw, 25)
    hits, rgb, depth = render(rw, T)
    gt2d = rw.ground_truth_2d(hits, T, K)
    g = world.to_scene_graph()
    boxes = [d["box"] for d in gt2d if d["occlusion"] < 0.3 and d["truncation"] < 0.1]
    ids = [d["gt_id"] for d in gt2d if d["occlusion"] < 0.3 and d["truncation"] < 0.1]
    assert "obj_1" in ids or desk.id in ids
    fitted = fit_object_boxes(depth, rgb, K, T, np.array(boxes))
    errs = []
    for gid, fb in zip(ids, fitted):
        assert fb.valid
        gb = g.objects[gid].box
        errs.append(np.linalg.norm(fb.center - gb.center) / max(np.linalg.norm(gb.size), 0.2))
        # Upright boxes: the fitted top is at the GT top within noise.
        assert fb.center[2] + fb.size[2] / 2 == pytest.approx(gb.top, abs=0.08), g.objects[gid].category
    assert np.median(errs) < 0.25


def test_box_inputs_are_checked():
    d = np.ones((48, 64), np.float32)
    with pytest.raises(ValueError, match="boxes"):
        fit_object_boxes(d, None, K, np.eye(4), [[10, 10, 5, 5]])
    with pytest.raises(ValueError, match="rgb"):
        fit_object_boxes(d, np.zeros((10, 10, 3), np.uint8), K, np.eye(4), [[0, 0, 5, 5]])
    with pytest.raises(ValueError, match="T_world_cam"):
        fit_object_boxes(d, None, K, np.eye(3), [[0, 0, 5, 5]])
    empty = fit_object_boxes(np.full((48, 64), np.nan, np.float32), None, K, np.eye(4), [[0, 0, 20, 20]])
    assert not empty[0].valid


def test_small_objects_on_a_desk_keep_their_size():
    """Keyboards, mice, cups and books on rendered office desks, each in a detector-like 2D box 4 % larger than
    its GT box a side: the fitted footprint sides are the GT's within a few cm (a depth-relative clustering
    tolerance joined the desk top and the neighbours around them: median error ~0.2 m; a thin object was then the
    densest z band of its box, so the desk under it was never removed)."""
    errs = []
    for seed in range(5, 13):
        world = build_world(["office"], seed)
        rw = build_render_world(world)
        g = world.to_scene_graph()
        _, mid, yaw = desk_view(world)
        T = camera(mid, yaw, 30)
        hits, rgb, depth = render(rw, T)
        small = [(d, g.objects[d["gt_id"]]) for d in rw.ground_truth_2d(hits, T, K)
                 if d["occlusion"] < 0.3 and d["truncation"] < 0.05]
        small = [(d, o) for d, o in small if max(o.box.size[:2]) <= 0.5 and 0.02 <= o.box.size[2] <= 0.3]
        boxes = []
        for d, _ in small:
            x0, y0, x1, y1 = d["box"]
            w, h = x1 - x0, y1 - y0
            boxes.append([max(0, x0 - 0.04 * w), max(0, y0 - 0.04 * h), min(640, x1 + 0.04 * w), min(480, y1 + 0.04 * h)])
        for (d, o), fb in zip(small, fit_object_boxes(depth, rgb, K, T, np.array(boxes).reshape(-1, 4))):
            assert fb.valid, o.category
            gs, fs = sorted(o.box.size[:2]), sorted(fb.size[:2])
            errs.append(max(abs(fs[0] - gs[0]), abs(fs[1] - gs[1])))
    errs = np.array(errs)
    assert len(errs) >= 15  # the eight desks hold this many small objects in view
    assert np.median(errs) < 0.05
    assert np.mean(errs < 0.1) >= 0.75


def test_a_desk_behind_a_chair_is_not_fitted_to_the_chair():
    """One pixel, one object: on ten rendered office desks (GT 2D boxes of everything in view), the desk's box
    lands on the desk, also where the chair in front of it is the nearest, most central cluster of the desk's
    2D box (seeds 8 and 10: 0.7-0.8 m off, on the chair, with the rule off)."""
    errs = {True: [], False: []}
    for seed in range(5, 15):
        world = build_world(["office"], seed)
        rw = build_render_world(world)
        desk, mid, yaw = desk_view(world)
        T = camera(mid, yaw, 25)
        hits, rgb, depth = render(rw, T)
        gt2d = [d for d in rw.ground_truth_2d(hits, T, K) if d["truncation"] < 0.05]
        ids = [d["gt_id"] for d in gt2d]
        assert desk.id in ids
        boxes = np.array([d["box"] for d in gt2d])
        for on in (True, False):
            fb = fit_object_boxes(depth, rgb, K, T, boxes, ObjectBoxConfig(one_owner=on))[ids.index(desk.id)]
            errs[on].append(float(np.linalg.norm(np.subtract(fb.center[:2], desk.box.center[:2]))))
    assert max(errs[True]) < 0.4 and np.median(errs[True]) < 0.1
    assert max(errs[False]) > 0.5  # the scenes hold the case the rule is for


def _world_extent(size, yaw):
    c, s = abs(math.cos(yaw)), abs(math.sin(yaw))
    return np.array([size[0] * c + size[1] * s, size[0] * s + size[1] * c])


def _furniture_in_full_view(rooms, categories, seeds=range(5, 11)):
    """(GT object, (rgb, depth, T, GT 2D boxes of the frame, the object's row)) for every object of
    ``categories`` in rendered flats of ``rooms``, seen from its room's middle at 1.35 m, pitched 25 deg down,
    when it is in the frame with at most 5 % truncated and 30 % occluded."""
    for seed in seeds:
        world = build_world(list(rooms), seed)
        rw = build_render_world(world)
        for o in world.to_scene_graph().objects.values():
            if o.category not in categories:
                continue
            c = np.asarray(o.box.center)
            room = world.room_at(c[0], c[1])
            mid = np.array([(room.x0 + room.x1) / 2, (room.y0 + room.y1) / 2, 1.35])
            T = camera(mid, math.atan2(c[1] - mid[1], c[0] - mid[0]), 25)
            hits, rgb, depth = render(rw, T)
            gt2d = rw.ground_truth_2d(hits, T, K)
            ids = [d["gt_id"] for d in gt2d]
            if o.id not in ids or gt2d[ids.index(o.id)]["truncation"] > 0.05 or gt2d[ids.index(o.id)]["occlusion"] > 0.3:
                continue
            yield o, (rgb, depth, T, np.array([d["box"] for d in gt2d]), ids.index(o.id))


def test_furniture_against_a_wall_keeps_its_extent():
    """Room walls: desks and cabinets of six rendered offices, seen from the room's centre with GT 2D boxes of
    everything in view; the wall in a box's margins is contiguous with the furniture standing against it. With
    the walls left out the world extents are the GT's within a few cm (median); without (``max_walls=0``, the
    earlier fit) the wall joined the box: median 0.4-0.5 m too large."""
    errs = {2: [], 0: []}
    for o, (rgb, depth, T, boxes, i) in _furniture_in_full_view(["office"], ("desk", "cabinet")):
        for walls in errs:
            fb = fit_object_boxes(depth, rgb, K, T, boxes, ObjectBoxConfig(max_walls=walls))[i]
            assert fb.valid
            errs[walls].append(np.abs(_world_extent(fb.size, fb.yaw) - _world_extent(o.box.size, o.box.yaw)).max())
    assert len(errs[2]) >= 8  # the six offices hold this many desks and cabinets in full view
    assert np.median(errs[2]) < 0.08
    assert np.median(errs[0]) > 0.2  # the scenes hold the case the rule is for


def test_wall_settings_are_checked():
    depth = np.full((48, 64), 2.0, np.float32)
    with pytest.raises(ValueError, match="wall"):
        fit_object_boxes(depth, None, K, np.eye(4), np.array([[0, 0, 10, 10]]), ObjectBoxConfig(max_walls=-1))
    with pytest.raises(ValueError, match="max_walls"):  # bounded: each wall costs plane searches
        ObjectBoxConfig(max_walls=2**31 - 1)


def test_a_refit_keeps_the_supporter_of_the_things_on_it():
    """The demo's first view (office + conference room, seed 0): a chair stands in front of a desk with a
    pedestal; keyboard, mouse, book, bottle and monitor stand on it. The desk's first fit is the chair, so the
    one-owner refit runs without the chair's pixels; those pixels and the nested boxes' split the desk's own
    into the top above the chair and the pedestal beside it, and the refit used to keep only the pedestal
    (0.33 x 0.6 m, 0.5 m off: the desk then vanished from the demo's graph and its contents lost their supporter).
    Linking across the held cells (``refit_bridge``) keeps the desk: its footprint holds the contents."""
    from scipy.spatial.transform import Rotation

    world = build_world(["office", "conference_room"], 0)
    rw = build_render_world(world)
    g = world.to_scene_graph()
    T = np.eye(4)
    T[:3, :3] = Rotation.from_quat([-0.647405820, 0.452960615, -0.351380229, 0.502219394]).as_matrix()
    T[:3, 3] = [1.15, 1.15, 1.35]  # frame 0 of `holoscene sim indoor` with the demo's settings
    hits, rgb, depth = render(rw, T)
    gt2d = rw.ground_truth_2d(hits, T, K)
    ids = [d["gt_id"] for d in gt2d]
    desk = g.objects["obj_1"]
    assert desk.category == "desk" and {"chair", "keyboard", "bottle"} <= {g.objects[i].category for i in ids}
    on_desk = [g.objects[i] for i in ids if g.objects[i].category in ("keyboard", "mouse", "book", "bottle")]
    boxes = np.array([d["box"] for d in gt2d])

    def holds(fb) -> int:  # contents whose GT centre lies on the fitted desk's footprint
        c, s = math.cos(fb.yaw), math.sin(fb.yaw)
        n = 0
        for o in on_desk:
            d = np.subtract(o.box.center[:2], fb.center[:2])
            n += abs(c * d[0] + s * d[1]) <= fb.size[0] / 2 and abs(-s * d[0] + c * d[1]) <= fb.size[1] / 2
        return n

    new = fit_object_boxes(depth, rgb, K, T, boxes)[ids.index(desk.id)]
    old = fit_object_boxes(depth, rgb, K, T, boxes, ObjectBoxConfig(refit_bridge=0))[ids.index(desk.id)]
    assert len(on_desk) >= 3
    assert holds(new) == len(on_desk) and holds(old) <= 1
    assert np.linalg.norm(np.subtract(new.center[:2], desk.box.center[:2])) < 0.2
    assert max(new.size[:2]) == pytest.approx(max(desk.box.size[:2]), abs=0.1)
    assert new.center[2] + new.size[2] / 2 == pytest.approx(desk.box.top, abs=0.03)
    with pytest.raises(ValueError, match="refit_bridge"):
        ObjectBoxConfig(refit_bridge=-1)


def test_the_floor_is_left_out_of_large_furniture():
    """Sofas, cabinets and counters of six rendered living rooms + kitchens, seen from the room's centre with GT
    2D boxes of everything in view. Around large furniture the floor is too small a share of the 2D box to be
    found as its supporting plane, and it joined the object's base; the frame's floor (``floor_fraction``) is
    now left out of every box above it. Measured: median world-extent error 0.49 -> 0.35 m, better on 14 of 24."""
    errs = {0.05: [], 0.0: []}
    for o, (rgb, depth, T, boxes, i) in _furniture_in_full_view(["living_room", "kitchen"],
                                                                ("sofa", "cabinet", "counter")):
        for ff in errs:
            fb = fit_object_boxes(depth, rgb, K, T, boxes, ObjectBoxConfig(floor_fraction=ff))[i]
            assert fb.valid
            errs[ff].append(np.abs(_world_extent(fb.size, fb.yaw) - _world_extent(o.box.size, o.box.yaw)).max())
    on, off = np.array(errs[0.05]), np.array(errs[0.0])
    assert len(on) >= 15  # the six flats hold this many such objects in full view
    assert np.median(on) <= np.median(off) - 0.1
    assert np.sum(on < off - 0.02) >= 3 * np.sum(on > off + 0.02)
    assert np.sum((off > 0.3) & (on < 0.15)) >= 2  # boxes the floor inflated now match the GT
    with pytest.raises(ValueError, match="floor_fraction"):
        ObjectBoxConfig(floor_fraction=1.5)
