"""Keyframe group filter on a scripted sequence: a fake detection in 2 of 50 frames goes, a real one stays."""
import numpy as np
import pytest

from holoscene.scenegraph import Box3D
from holoscene.scenegraph.extraction import Observation
from holoscene.scenegraph.keyframes import KeyframeGroupFilter, KGFConfig

K = np.array([[525.0, 0, 319.5], [0, 525.0, 239.5], [0, 0, 1]])


def T_looking_x():
    T = np.eye(4)
    T[:3, :3] = np.array([[0, 0, 1], [-1, 0, 0], [0, -1, 0]], float)  # camera z along world x
    T[2, 3] = 1.2
    return T


def obs(frame, cat, center, size, rng, score=0.8):
    c = np.asarray(center) + rng.normal(0, 0.01, 3)
    return Observation(frame, cat, score, Box3D(tuple(c), size))


def test_fake_removed_real_kept_and_groups_overlap():
    rng = np.random.default_rng(0)
    groups = []
    kgf = KeyframeGroupFilter(K, (640, 480), KGFConfig(group_size=50), on_group=lambda kept, fr: groups.append(
        ([o.category for o in kept], [f.index for f in fr])))
    real, fake = (3.0, 0.0, 0.8), (3.0, 0.6, 0.9)  # both in view of every frame
    depth = np.full((480, 640), 5.0, np.float32)  # a wall behind both: nothing occludes them
    for i in range(50):
        o = [obs(i, "cup", real, (0.08, 0.08, 0.1), rng)] if i % 10 != 3 else []  # real: 45 of 50 frames
        if i in (17, 31):
            o.append(obs(i, "vase", fake, (0.1, 0.1, 0.2), rng))
        out = kgf.add_frame(i, o, T_looking_x(), depth)
    assert out is not None and [ob.category for ob in out] == ["cup"]
    assert out[0].n_frames == 45
    assert np.allclose(out[0].box.center, real, atol=0.01)  # averaged position
    assert kgf.removed == 1
    # The second half stays: the next group starts at frame 25 and completes after 25 more frames.
    assert len(kgf.active) == 25 and kgf.active[0].index == 25
    assert groups[0][1] == list(range(50))


def test_object_out_of_view_is_not_penalised():
    rng = np.random.default_rng(1)
    kgf = KeyframeGroupFilter(K, (640, 480), KGFConfig(group_size=50))
    T = T_looking_x()
    T_away = T.copy()
    T_away[:3, :3] = T[:3, :3] @ np.array([[-1, 0, 0], [0, 1, 0], [0, 0, -1]], float)  # turned around
    for i in range(50):
        pose = T if i < 4 else T_away  # the cup is only in view in the first 4 frames, detected in 3
        o = [obs(i, "cup", (3.0, 0.0, 0.8), (0.08, 0.08, 0.1), rng)] if i in (0, 1, 3) else []
        out = kgf.add_frame(i, o, pose, None)
    assert [ob.category for ob in out] == ["cup"]


def test_short_sequence_is_flushed():
    rng = np.random.default_rng(2)
    kgf = KeyframeGroupFilter(K, (640, 480))
    assert kgf.add_frame(0, [obs(0, "desk", (3.0, 0.0, 0.4), (1.4, 0.7, 0.75), rng)], T_looking_x()) is None
    out = kgf.finish()
    assert [o.category for o in out] == ["desk"]
    assert kgf.finish() is None  # nothing new


def test_views_of_counts_frames_in_view_and_not_hidden():
    rng = np.random.default_rng(3)
    kgf = KeyframeGroupFilter(K, (640, 480), KGFConfig(group_size=50))
    T, T_away = T_looking_x(), T_looking_x()
    T_away[:3, :3] = T_away[:3, :3] @ np.array([[-1, 0, 0], [0, 1, 0], [0, 0, -1]], float)
    open_view = np.full((480, 640), 5.0, np.float32)
    blocked = np.full((480, 640), 1.0, np.float32)  # a wall 1 m in front of the camera hides the point at 3 m
    for i in range(12):
        pose, depth = (T, open_view) if i < 5 else (T, blocked) if i < 8 else (T_away, open_view)
        kgf.add_frame(i, [], pose, depth)
    p = np.array([3.0, 0.0, 1.2])
    assert kgf.views_of(p, 0.1) == 5
    assert kgf.views_of(np.array([-3.0, 0.0, 1.2]), 0.1) == 4  # behind the first 8 frames, before the last 4


def _shelf_behind_a_wall(kgf, rng, n_front=12, n_behind=40):
    """A 1.8 m shelf with its back to a 0.1 m wall: detected in ``n_front`` frames from its front (a camera at
    x = 7.5 looking at -x), then ``n_behind`` frames from the next room (x = 0, looking at +x) whose depth shows
    the wall's far face at x = 4.0, the shelf's back at x = 4.1 behind it."""
    shelf_c, shelf_s = (4.275, 0.0, 0.9), (0.35, 0.9, 1.8)
    T_front = T_looking_x()
    T_front[:3, :3] = T_front[:3, :3] @ np.array([[-1, 0, 0], [0, 1, 0], [0, 0, -1]], float)
    T_front[0, 3] = 7.5
    front_depth = np.full((480, 640), 7.5 - 4.45, np.float32)  # the shelf's front face fills the view
    wall_depth = np.full((480, 640), 4.0, np.float32)
    for i in range(n_front):
        kgf.add_frame(i, [obs(i, "shelf", shelf_c, shelf_s, rng)], T_front, front_depth)
    for i in range(n_front, n_front + n_behind):
        kgf.add_frame(i, [], T_looking_x(), wall_depth)
    return np.asarray(shelf_c), Box3D(shelf_c, shelf_s)


def test_a_wall_just_before_an_object_hides_it():
    """The sight line from the next room meets the wall 0.1 m before it enters the shelf's box: those frames do
    not have the shelf in view (half the box diagonal as the near side, 1.0 m here, counted them: 12 of 52 views,
    under the global rule's 25 %, and a real shelf seen from its front in 12 frames was removed as a fake)."""
    from holoscene.scenegraph.merge import GlobalGraphBuilder

    rng = np.random.default_rng(4)
    cfg = KGFConfig(group_size=50, global_view_distance=0.0, occlusion_by_box=True)
    b = GlobalGraphBuilder()
    kgf = KeyframeGroupFilter(K, (640, 480), cfg, on_group=lambda kept, frames: b.add_local(kept))
    c, box = _shelf_behind_a_wall(kgf, rng)
    kgf.finish()
    assert kgf.views_of(c, 0.5 * float(np.linalg.norm(box.size)), box) == 12
    assert kgf.views_of(c, 0.5 * float(np.linalg.norm(box.size))) == 52  # the old near side
    assert [n.category for n in b.nodes] == ["shelf"]  # kept by the group rule (12 of 12 frames in view there)
    assert b.drop_fakes(cfg.global_min_frames, cfg.global_min_rate, kgf.views_of, by_box=True) == 0
    assert [n.category for n in b.nodes] == ["shelf"]
    assert b.drop_fakes(cfg.global_min_frames, cfg.global_min_rate, kgf.views_of) == 1  # main's rule removed it
    # A cup 0.5 m before the wall is in view of the 40 frames of its room, hidden behind the shelf from the other.
    assert kgf.views_of(np.array([3.5, 0.0, 1.2]), 0.05, Box3D((3.5, 0.0, 1.2), (0.08, 0.08, 0.1))) == 40


def test_box_visibility_keeps_open_views_and_removes_fakes():
    """In open view (nothing before the object) every frame counts by the box rule too, so a fake seen in 3 of
    40 frames still goes, by the group rule and by the global rule."""
    from holoscene.scenegraph.merge import GlobalGraphBuilder

    rng = np.random.default_rng(5)
    cfg = KGFConfig(group_size=50, global_view_distance=0.0, occlusion_by_box=True)
    kgf = KeyframeGroupFilter(K, (640, 480), cfg)
    depth = np.full((480, 640), 6.0, np.float32)
    for i in range(40):
        o = [obs(i, "vase", (3.0, 0.5, 1.0), (0.12, 0.12, 0.25), rng)] if i in (5, 17, 30) else []
        o.append(obs(i, "chair", (3.0, -0.5, 0.45), (0.5, 0.5, 0.9), rng))
        kgf.add_frame(i, o, T_looking_x(), depth)
    c = np.array([3.0, 0.5, 1.0])
    assert kgf.views_of(c, 0.1, Box3D(tuple(c), (0.12, 0.12, 0.25))) == 40
    assert [o.category for o in kgf.finish()] == ["chair"]  # the group rule: 3 of 40 < 25 %
    from holoscene.scenegraph.extraction import extract_objects

    b2 = GlobalGraphBuilder()  # the global rule on the unfiltered objects
    b2.add_local(extract_objects([o for f in kgf.active for o in f.observations]))
    assert b2.drop_fakes(cfg.global_min_frames, cfg.global_min_rate, kgf.views_of, by_box=True) == 1
    assert [n.category for n in b2.nodes] == ["chair"]


def test_entry_fraction_against_a_ray_march():
    """Where the segment camera -> box centre enters the box: the slab method against a fine march."""
    from holoscene.scenegraph.keyframes import entry_fraction

    rng = np.random.default_rng(6)
    for _ in range(50):
        box = Box3D(tuple(rng.uniform(-1, 1, 3)), tuple(rng.uniform(0.1, 1.5, 3)), float(rng.uniform(-3, 3)))
        o = rng.uniform(-4, 4, 3)
        t = np.linspace(0, 1, 20001)
        pts = o[None] + t[:, None] * (np.asarray(box.center) - o)[None]
        c, s = np.cos(box.yaw), np.sin(box.yaw)
        d = pts - np.asarray(box.center)
        local = np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], d[:, 2]], 1)
        inside = np.all(np.abs(local) <= 0.5 * np.asarray(box.size), axis=1)
        assert entry_fraction(o, box)[0] == pytest.approx(t[np.argmax(inside)], abs=1e-3)


def test_a_view_cut_by_the_image_edge_counts_by_the_share_inside():
    """The global rule counts a frame by the share of the object's projected box inside the image: a fridge whose
    box the image edge halves counts half a view (a detector misses what it cannot see), one fully inside one."""
    cfg = KGFConfig(group_size=50, global_view_distance=0.0, occlusion_by_box=True, truncation_weight=True)
    kgf = KeyframeGroupFilter(K, (640, 480), cfg)
    fridge = Box3D((3.0, 0.0, 1.2), (0.6, 0.6, 1.0))
    # frame 0: the fridge straight ahead; frame 1: the camera moved sideways until the fridge's centre is 5 px
    # inside the image's left edge, so about half of its box projects outside.
    kgf.add_frame(0, [], T_looking_x(), np.full((480, 640), 6.0, np.float32))
    T_side = T_looking_x()
    T_side[1, 3] = -(319.5 - 5.0) / 525.0 * 3.0
    kgf.add_frame(1, [], T_side, np.full((480, 640), 6.0, np.float32))
    assert kgf.views_of(np.asarray(fridge.center), 0.5, fridge) == pytest.approx(1.0 + kgf._inside_share(
        np.stack([T_side]), fridge)[0])
    share = kgf._inside_share(np.stack([T_side]), fridge)[0]
    assert 0.4 < share < 0.6  # about half of the box projects left of the image
    cfg_off = KGFConfig(group_size=50, global_view_distance=0.0, occlusion_by_box=True, truncation_weight=False)
    off = KeyframeGroupFilter(K, (640, 480), cfg_off)
    off.add_frame(0, [], T_looking_x(), np.full((480, 640), 6.0, np.float32))
    off.add_frame(1, [], T_side, np.full((480, 640), 6.0, np.float32))
    assert off.views_of(np.asarray(fridge.center), 0.5, fridge) == 2
