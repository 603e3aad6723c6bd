"""Doors from AprilTags (scenegraph.tag_objects) on a hand-made depth image, and floor-standing boxes."""
import json
import math

import numpy as np
import pytest

from holoscene.scenegraph.assemble import ground_standing
from holoscene.scenegraph.extraction import ExtractedObject
from holoscene.scenegraph.model import Box3D
from holoscene.scenegraph.priors import default_priors
from holoscene.scenegraph.tag_objects import TagObjectConfig, load_tag_map, tag_observation

K = np.array([[500.0, 0, 320], [0, 500.0, 240], [0, 0, 1]])


def camera_looking_along_y(x, y, z):
    # camera z (optical axis) = world +y, camera x = world +x, camera y = world -z
    T = np.eye(4)
    T[:3, :3] = np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]])
    T[:3, 3] = (x, y, z)
    return T


def test_door_box_from_a_tag_on_a_wall_facing_the_camera():
    T = camera_looking_along_y(1.0, 0.0, 1.45)
    depth = np.full((480, 640), 3.0)  # the door's face: the plane y = 3 in the world
    corners = np.array([[280.0, 280], [360, 280], [360, 200], [280, 200]])  # 0.48 m at 3 m, centred
    ob = tag_observation(corners, depth, K, T, "door", 0.8, 7, 5, TagObjectConfig())
    cfg = TagObjectConfig()
    assert ob.category == "door" and ob.tag_id == 5 and ob.frame == 7 and ob.from_tag
    # The face passes through the tag centre (1.0, 3.0); the leaf lies behind it, standing on the floor.
    assert ob.box.center == pytest.approx((1.0, 3.0 + cfg.door_thickness / 2, cfg.door_height / 2), abs=1e-6)
    assert ob.box.size == (cfg.door_width, cfg.door_thickness, cfg.door_height)
    assert math.cos(2 * ob.box.yaw) == pytest.approx(1.0, abs=1e-6)  # width along world x, the wall's direction


def test_tag_without_depth_or_on_a_flat_surface_gives_nothing():
    T = camera_looking_along_y(1.0, 0.0, 1.45)
    corners = np.array([[280.0, 280], [360, 280], [360, 200], [280, 200]])
    assert tag_observation(corners, np.full((480, 640), np.nan), K, T, "door", 0.8, 0, 1, TagObjectConfig()) is None
    # A tag lying on a table seen from above: the points' plane is horizontal, not a door's face.
    T_down = np.eye(4)
    T_down[:3, :3] = np.diag([1.0, -1.0, -1.0])  # optical axis = world -z
    T_down[:3, 3] = (0.0, 0.0, 2.0)
    assert tag_observation(corners, np.full((480, 640), 1.25), K, T_down, "door", 0.8, 0, 1,
                           TagObjectConfig()) is None


def test_tag_map_file(tmp_path):
    p = tmp_path / "tag_map.json"
    p.write_text(json.dumps({"family": "tag36h11", "tags": {"0": "door", "4": "desk"}}))
    assert load_tag_map(p) == ("tag36h11", {0: "door", 4: "desk"})
    p.write_text(json.dumps({"tags": {"x": "door"}}))
    with pytest.raises(ValueError, match="integers"):
        load_tag_map(p)
    p.write_text("[1, 2]")
    with pytest.raises(ValueError, match="tags"):
        load_tag_map(p)
    with pytest.raises(OSError):
        load_tag_map(tmp_path / "missing.json")


def test_floor_standing_categories_reach_the_floor():
    pri = default_priors()
    assert pri.supported_fraction("chair") < 0.05 < pri.supported_fraction("cup")
    assert pri.supported_fraction("spaceship") is None
    chair_back = ExtractedObject("chair", Box3D((1.0, 1.0, 0.7), (0.45, 0.05, 0.4)), 0.9, None)  # z 0.5..0.9
    cup = ExtractedObject("cup", Box3D((0.0, 0.0, 0.8), (0.08, 0.08, 0.1)), 0.9, None)
    unknown = ExtractedObject("spaceship", Box3D((0.0, 0.0, 0.8), (0.5, 0.5, 0.5)), 0.9, None)
    chair, cup2, unk = ground_standing([chair_back, cup, unknown], pri, 0.05)
    assert chair.box.bottom == pytest.approx(0.0) and chair.box.top == pytest.approx(0.9)
    assert chair.box.center[:2] == (1.0, 1.0) and chair.box.size[:2] == (0.45, 0.05)
    assert cup2.box == cup.box and unk.box == unknown.box
    assert ground_standing([chair_back], pri, 0.0)[0].box == chair_back.box


def test_a_partial_counter_grows_under_what_it_carries():
    from holoscene.scenegraph.assemble import grow_supporters

    counter = ExtractedObject("counter", Box3D((0.0, 0.45, 0.45), (2.0, 0.3, 0.9)), 0.9, None)  # front half seen
    cup = ExtractedObject("cup", Box3D((0.5, 0.15, 0.95), (0.08, 0.08, 0.1)), 0.9, None)  # on the back half
    far_cup = ExtractedObject("cup", Box3D((0.0, -1.0, 0.95), (0.08, 0.08, 0.1)), 0.9, None)  # floating, no reach
    grown, cup2, far2 = grow_supporters([counter, cup, far_cup])
    lo_y = grown.box.center[1] - grown.box.size[1] / 2
    assert lo_y == pytest.approx(0.15) and grown.box.center[1] + grown.box.size[1] / 2 == pytest.approx(0.6)
    assert grown.box.size[0] == pytest.approx(2.0) and grown.box.size[2] == pytest.approx(0.9)
    assert cup2.box == cup.box and far2.box == far_cup.box


@pytest.fixture(scope="module")
def tagged_seq(tmp_path_factory):
    """Three rooms joined by doors that carry registered AprilTags."""
    from holoscene.sim.indoor import generate_indoor

    out = tmp_path_factory.mktemp("tag_seq")
    generate_indoor(out, ["kitchen", "office", "living_room"], 40, seed=31, progress=False)
    return out


def _serial_and_worker_observations(seq):
    from holoscene.io.tum_rgbd import read_tum_rgbd
    from holoscene.scenegraph.tag_objects import TagObjectDetector

    s = read_tum_rgbd(seq)
    family, tags = load_tag_map(seq / "tag_map.json")
    frames = [(s.rgb(i), s.depth(i), s.frames[i].T_world_cam) for i in range(len(s.frames))]
    serial = TagObjectDetector(tags, family, s.intrinsics.K, TagObjectConfig(every=1, background=False))
    want = [serial.observations(i, *f) for i, f in enumerate(frames)]
    worker = TagObjectDetector(tags, family, s.intrinsics.K, TagObjectConfig(every=1, background=True))
    jobs = [worker.start(rgb) for rgb, _, _ in frames]  # all queued at once: the worker runs far ahead
    got = [worker.finish(j, i, d, T) for i, (j, (_, d, T)) in enumerate(zip(jobs, frames))]
    worker.close()
    return want, got


def test_worker_thread_gives_the_serial_observations_in_frame_order(tagged_seq):
    want, got = _serial_and_worker_observations(tagged_seq)
    assert sum(len(o) for o in want) > 0, "the sequence shows no tagged door: the test would prove nothing"
    assert got == want


def test_scene_graph_json_is_the_same_with_the_tag_worker_on_and_off(tagged_seq):
    from holoscene.pipelines.scenegraph_indoor import VARIANTS, SceneGraphConfig, run_scenegraph

    runs = [run_scenegraph(tagged_seq, SceneGraphConfig().updated({"tags.background": bg}), variants=VARIANTS,
                           progress=False) for bg in (False, True)]
    assert any(o.category == "door" for o in runs[0].graphs["base"].objects.values())
    for k in VARIANTS:
        assert runs[1].graphs[k].to_json() == runs[0].graphs[k].to_json()
