"""Co-visibility duplicates in the global graph (``merge.covisible``): one chair whose detections the merge split
between two nodes goes, two real chairs detected together stay, and so do two never seen together because each
hides the other (BENCHMARKS.md sgdup10)."""
import numpy as np
import pytest

from holoscene.scenegraph import Box3D
from holoscene.scenegraph.extraction import Observation
from holoscene.scenegraph.keyframes import KeyframeGroupFilter, KGFConfig
from holoscene.scenegraph.merge import GlobalGraphBuilder, MergeConfig

K = np.array([[525.0, 0, 319.5], [0, 525.0, 239.5], [0, 0, 1]])
SIZE = (0.5, 0.5, 0.9)
A, B = (3.25, 0.0, 0.45), (3.25, 0.6, 0.45)  # two chair boxes 0.1 m apart (side by side, seen from x = 0)


def pose(x: float, towards_plus_x: bool = True) -> np.ndarray:
    T = np.eye(4)
    R = np.array([[0, 0, 1], [-1, 0, 0], [0, -1, 0]], float)  # camera z along world +x
    T[:3, :3] = R if towards_plus_x else R @ np.array([[-1, 0, 0], [0, 1, 0], [0, 0, -1]], float)
    T[:3, 3] = (x, 0.3, 1.2)
    return T


def box2d(box: Box3D, T: np.ndarray) -> tuple:
    c = np.linalg.inv(T) @ np.c_[box.corners(), np.ones(8)].T
    uv = (K @ c[:3]) / c[2]
    return (float(uv[0].min()), float(uv[1].min()), float(uv[0].max()), float(uv[1].max()))


def chair(frame: int, T: np.ndarray, center, size=SIZE, category: str = "chair") -> Observation:
    n = np.random.default_rng([frame, int(100 * (center[1] + 10))]).normal(0, 0.005, 3)
    b = Box3D(tuple(np.asarray(center) + n), size)
    return Observation(frame, category, 0.9, b, None, None, box2d(b, T))


def run(frames: list[tuple[np.ndarray, np.ndarray, list]], covisible: bool = True, **merge) -> GlobalGraphBuilder:
    """The full variant's path: the keyframe group filter, eq. 10-12 per group, the joins with the frames each
    box was in view of (``KeyframeGroupFilter.frames_in_view``). A frame's objects: chair centres, or
    (centre, size, category)."""
    builder = GlobalGraphBuilder(MergeConfig(covisible=covisible, **merge))
    kgf = KeyframeGroupFilter(K, (640, 480), KGFConfig(group_size=50, occlusion_by_box=True),
                              lambda kept, fr: builder.add_local(kept))
    for i, (T, depth, objs) in enumerate(frames):
        kgf.add_frame(i, [chair(i, T, *o) if isinstance(o[0], tuple) else chair(i, T, o) for o in objs], T, depth)
    kgf.finish()
    builder.join_overlapping(visible=kgf.frames_in_view)
    return builder


OPEN = np.full((480, 640), 6.0, np.float32)  # a wall 6 m away: nothing before the chairs


def test_one_chair_split_between_two_nodes_is_one_chair():
    """A chair whose box is fitted at A in some frames and 0.6 m off at B in others, one detection a frame (eq. 12
    keeps the two apart, their boxes do not overlap): B's place was in view whenever A was detected and the
    reverse, and never were both detected, so the node seen in fewer frames is a duplicate."""
    frames = [(pose(0.0), OPEN, [A] if i % 5 < 3 else [B]) for i in range(120)]
    assert len(run(frames, covisible=False).nodes) == 2  # the merge alone leaves the duplicate
    b = run(frames)
    assert [n.category for n in b.nodes] == ["chair"]
    assert np.allclose(b.objects()[0].box.center[:2], A[:2], atol=0.05)  # the node seen more often stays
    assert b.nodes[0].frames_seen() == set(range(120))  # the duplicate's frames count as the chair's


def test_two_real_chairs_detected_together_stay_two():
    """Two chairs side by side, each detected in 80 % of the frames (misses independent): together in ~65 %."""
    rng = np.random.default_rng(3)
    frames = [(pose(0.0), OPEN, [c for c in (A, B) if rng.random() < 0.8]) for _ in range(120)]
    b = run(frames)
    assert len(b.nodes) == 2
    assert sorted(round(o.box.center[1], 1) for o in b.objects()) == [0.0, 0.6]
    # old members folded into summaries whose reservoirs keep a few image boxes: the frames without them are
    # no evidence of a duplicate, and the rest still show the two together
    folded = run(frames, max_members=2, reservoir=4)
    assert any(n.summaries for n in folded.nodes) and len(folded.nodes) == 2


def test_chairs_that_hide_each_other_are_no_evidence():
    """One chair behind the other on the sight line (x = 3.0 and 3.6): seen from x = 0 only the front one, from
    x = 7 looking back only the rear one. Never detected together, but the other was never in view either (depth
    before where the sight line enters its box), so nothing says they are one: both stay."""
    front, rear = (3.0, 0.3, 0.45), (3.6, 0.3, 0.45)
    depth_front = np.full((480, 640), 2.75, np.float32)  # the front chair's face fills the view
    depth_back = np.full((480, 640), 7.0 - 3.85, np.float32)  # the rear chair's back fills it
    frames = [(pose(0.0), depth_front, [front]) for _ in range(60)] + \
        [(pose(7.0, towards_plus_x=False), depth_back, [rear]) for _ in range(50)]
    b = run(frames)
    assert len(b.nodes) == 2
    # the same frames with open views: each was in view while only the other was detected -> one
    frames_open = [(T, OPEN, c) for T, _, c in frames]
    assert len(run(frames_open).nodes) == 1


def test_a_sofa_seen_in_halves_from_two_sides_is_one_sofa():
    """Each half of a sofa seen from where the other half is out of view (no co-visibility evidence either
    way), the two boxes sharing 29 % of the smaller one's volume (under the 50 % join, eq. 12 too far) and never
    detected as two in one frame: one sofa. Two sofas end to end, boxes apart, stay two."""
    def halves(y_left: float, y_right: float, width: float):
        left, right = pose(1.5), pose(1.5)
        left[1, 3], right[1, 3] = -1.0, 1.0
        size = (0.9, width, 0.8)
        return [(left, OPEN, [((3.5, y_left, 0.4), size, "sofa")]) for _ in range(60)] + \
            [(right, OPEN, [((3.5, y_right, 0.4), size, "sofa")]) for _ in range(60)]

    frames = halves(-0.5, 0.5, 1.4)
    assert len(run(frames, covisible_overlap=1.0).nodes) == 2  # the overlap rule off: two
    assert [n.category for n in run(frames).nodes] == ["sofa"]
    assert len(run(halves(-0.75, 0.75, 1.4)).nodes) == 2  # end to end, 0.1 m apart


def test_frames_in_view():
    """Per frame: in the image and not hidden by depth before where the sight line enters the box; frames never
    added are not in view; a box half out of the image counts only with a low ``share``."""
    kgf = KeyframeGroupFilter(K, (640, 480), KGFConfig(global_view_distance=0.0))
    for i in range(30):
        T = pose(0.0) if i < 20 else pose(0.0, towards_plus_x=False)
        kgf.add_frame(i, [], T, OPEN if i < 10 else np.full((480, 640), 1.0, np.float32))
    box = Box3D(A, SIZE)
    assert kgf.frames_in_view(range(40), box) == set(range(10))  # 10-19 hidden by a wall at 1 m, 20-29 turned
    edge = Box3D((3.0, -1.6, 0.45), (0.5, 1.6, 0.9))  # 4 of its 9 points in the image (its centre out)
    assert kgf.frames_in_view(range(10), edge) == set()
    assert kgf.frames_in_view(range(10), edge, share=0.3) == set(range(10))
    assert kgf.frames_in_view(range(100, 110), box) == set()  # only frames never added
    for bad in (0.0, 1.5, float("nan")):
        with pytest.raises(ValueError, match="share"):
            kgf.frames_in_view(range(10), box, share=bad)
