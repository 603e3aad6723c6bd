"""Keyframe group filter on a scripted sequence: a fake detection in 2 of 50 frames goes, a real one stays."""
import numpy as np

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
