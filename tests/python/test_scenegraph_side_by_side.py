"""Two objects of one category seen side by side in one frame whose image boxes overlap (touching books seen at
an angle) stay two through the keyframe group filter and the global merge with ``side_by_side`` /
``merge.side_by_side_joins`` (0.5 each; off by default: conference chairs, BENCHMARKS.md sgroom9); a duplicate box
the NMS kept (nested in the object's own) does not split an object."""
import numpy as np

from holoscene.scenegraph import Box3D
from holoscene.scenegraph.extraction import ExtractionConfig, Observation, _apart, extract_objects
from holoscene.scenegraph.keyframes import KeyframeGroupFilter, KGFConfig
from holoscene.scenegraph.merge import GlobalGraphBuilder, MergeConfig, seen_apart

K = np.array([[525.0, 0, 319.5], [0, 525.0, 239.5], [0, 0, 1]])
T = np.eye(4)
T[:3, :3] = np.array([[0, 0, 1], [-1, 0, 0], [0, -1, 0]], float)  # camera at (0, 0, 1.2) looking along world x
T[2, 3] = 1.2
GT_Y = (-0.0115, 0.0115)  # two 2.2 cm books touching (1 mm apart) on a shelf board at x = 2.5, z = 1.0


def test_apart_by_the_share_of_the_smaller_box():
    a, b = (100.0, 100.0, 120.0, 200.0), (114.0, 100.0, 134.0, 200.0)  # 30 % of either box shared
    assert not _apart(a, b) and _apart(a, b, 0.5) and not _apart(a, b, 0.3)
    assert _apart(a, (121.0, 100.0, 140.0, 200.0))  # not overlapping: apart whatever the share
    nested = (102.0, 105.0, 118.0, 195.0)  # a duplicate box inside the object's own
    assert not _apart(a, nested, 0.5) and not _apart(a, None, 0.5)
    assert seen_apart({1: [a], 2: [a]}, {1: [b], 2: [b]}, 2, 0.5) and not seen_apart({1: [a]}, {1: [b]}, 1)


def book_obs(frame: int, k: int, rng) -> Observation:
    """Book k seen in ``frame``: its box fitted with 5 mm noise and 2.8 cm too thick (the two boxes share more
    than half of either, as fits of touching books do: the global join's ``overlap``), its image box as a detector
    draws it at an angle (the spine and a part of the cover: 30 % of it overlaps its neighbour's)."""
    n = rng.normal(0, 0.005, 3)
    box = Box3D((2.6 + n[0], GT_Y[k] + n[1], 1.12 + n[2]), (0.2, 0.05, 0.24))
    u0 = 300.0 + 14.0 * k + rng.normal(0, 0.5)
    return Observation(frame, "book", 0.9, box, None, None, (u0, 150.0, u0 + 20.0, 250.0))


def run(extraction: ExtractionConfig, merge: MergeConfig, duplicate_frames=()) -> list:
    """The full variant's path on 200 frames: both books in frames 0-119, the right one alone in 120-199 (the
    left hidden); in ``duplicate_frames`` the detector adds a second box nested in the right book's."""
    rng = np.random.default_rng(3)
    frames = {}
    for i in range(200):
        obs = [book_obs(i, k, rng) for k in ((0, 1) if i < 120 else (1,))]
        if i in duplicate_frames:
            b = obs[-1]
            x0, y0, x1, y1 = b.box2d
            obs.append(Observation(i, "book", 0.6, b.box, None, None, (x0 + 2, y0 + 8, x1 - 1, y1 - 5)))
        frames[i] = obs
    builder = GlobalGraphBuilder(merge)
    depth = np.full((480, 640), 6.0, np.float32)
    kgf = KeyframeGroupFilter(K, (640, 480), KGFConfig(group_size=50, extraction=extraction),
                              lambda kept, fr: builder.add_local(kept))
    for i in range(200):
        kgf.add_frame(i, frames[i], T, depth)
    kgf.finish()
    builder.join_overlapping()
    return sorted(o.box.center[1] for o in builder.objects())


ON = (ExtractionConfig(side_by_side=0.5), MergeConfig(side_by_side_joins=0.5))  # the rules under test
OFF = (ExtractionConfig(side_by_side=0.0), MergeConfig(side_by_side_joins=0.0))  # the defaults: boxes must not overlap


def test_touching_books_with_overlapping_image_boxes_stay_two():
    ys = run(*ON)
    assert len(ys) == 2
    assert all(abs(y - g) < 0.01 for y, g in zip(ys, GT_Y))  # each where its book is
    # with the rules off (image boxes must not overlap; the default) the two are one book between them
    assert len(run(*OFF)) == 1 and len(run(ExtractionConfig(), MergeConfig())) == 1
    # the group filter alone keeps them apart, the global merge joins their overlapping boxes
    assert len(run(ON[0], OFF[1])) == 1


def test_a_nested_duplicate_box_does_not_split_a_book():
    ys = run(*ON, duplicate_frames=range(120, 200, 3))
    assert len(ys) == 2 and all(abs(y - g) < 0.01 for y, g in zip(ys, GT_Y))


def test_extraction_keeps_two_detections_of_one_frame_apart():
    rng = np.random.default_rng(0)
    obs = [book_obs(f, k, rng) for f in range(5) for k in (0, 1)]
    assert len(extract_objects(obs)) == 1
    assert len(extract_objects(obs, ON[0])) == 2
