"""Objects of one category side by side, told apart by their per-frame 3D boxes (scenegraph.rows): a row of books
whose image boxes overlap (so the extraction's per-frame rule lets them into one object) is split into its books
by the keyframe group filter (``kgf.split_rows``) and kept apart by eq. 10-12 and the joins (``merge.rows_apart``);
one book seen with noise, with a duplicate box the NMS kept, a chair detected with its back as a second box and a
long table detected in halves stay one object."""
import numpy as np
import pytest

from holoscene.scenegraph import Box3D
from holoscene.scenegraph.extraction import Observation
from holoscene.scenegraph.keyframes import KeyframeGroupFilter, KGFConfig
from holoscene.scenegraph.merge import GlobalGraphBuilder, MergeConfig
from holoscene.scenegraph.rows import RowConfig, held_apart, row_evidence_frames, side_by_side, split_rows

BOOK = (0.2, 0.032, 0.24)  # a 3.2 cm book standing on a shelf board, spine facing -x
ROW_Y = (0.0, 0.0325, 0.065)  # three of them touching (5 mm gaps), in a row along world y


def book(frame: int, k: int, rng, score: float = 0.9) -> Observation:
    """Book k seen in ``frame``: centre noise 4 mm (2 cm along its long side: partial views), its box 1.5 cm
    too thick (a fit of touching books), its image box overlapping its neighbour's by ~30 %."""
    n = rng.normal(0, 0.004, 3)
    box = Box3D((2.5 + 5 * n[0], ROW_Y[k] + n[1], 1.12 + n[2]), (BOOK[0], BOOK[1] + 0.015, BOOK[2]))
    u0 = 300.0 + 14.0 * k + rng.normal(0, 0.5)
    return Observation(frame, "book", score, box, None, None, (u0, 150.0, u0 + 20.0, 250.0))


def pan(rng, n_frames: int = 100) -> list[list[Observation]]:
    """A camera panning along the row: frames 0-39 see books 0 and 1, 40-59 all three, 60-99 books 1 and 2;
    each book in view detected with probability 0.8."""
    frames = []
    for f in range(n_frames):
        view = (0, 1) if f < 40 else (0, 1, 2) if f < 60 else (1, 2)
        frames.append([book(f, k, rng) for k in view if rng.random() < 0.8])
    return frames


def run_kgf(frames, split: bool, rows_apart: bool):
    """The full variant's path: keyframe groups of 50 -> eq. 10-12 -> joins; returns the global objects."""
    builder = GlobalGraphBuilder(MergeConfig(rows_apart=rows_apart))
    kgf = KeyframeGroupFilter(np.eye(3), (640, 480), KGFConfig(split_rows=split),
                              lambda kept, _: builder.add_local(kept))
    for f, obs in enumerate(frames):
        kgf.add_frame(f, obs, np.eye(4))  # no depth: every object counts as in view
    kgf.finish()
    builder.join_overlapping()
    return builder.objects()


def test_a_row_of_three_books_is_three_nodes_each_where_its_book_is():
    frames = pan(np.random.default_rng(1))
    assert len(run_kgf(frames, False, False)) < 3  # the problem: image boxes overlap, so the row is fused
    objs = run_kgf(frames, True, True)
    assert len(objs) == 3
    ys = sorted(o.box.center[1] for o in objs)
    assert np.allclose(ys, ROW_Y, atol=0.008)
    for o in objs:  # each node's box is one book's, not the row's
        assert min(o.box.size[:2]) < BOOK[1] + 0.02


def test_split_rows_finds_three_when_seen_two_at_a_time():
    rng = np.random.default_rng(2)
    obs = [o for f in pan(rng) for o in f if o.frame < 40 or o.frame >= 60]  # never all three in one frame
    parts = split_rows(obs)
    assert len(parts) == 3
    assert np.allclose(sorted(np.mean([o.box.center[1] for o in p]) for p in parts), ROW_Y, atol=0.008)
    truth = {(o.frame, o.box2d): int(round((o.box2d[0] - 300) / 14)) for o in obs}  # which book
    for p in parts:  # each part holds one book's observations only
        assert len({truth[(o.frame, o.box2d)] for o in p}) == 1


def test_one_book_with_noise_and_a_duplicate_box_stays_one():
    rng = np.random.default_rng(3)
    frames = []
    for f in range(150):
        obs = [book(f, 1, rng)]
        if f % 4 == 0:  # the NMS kept a second box, nested in the book's: it lifts to the same depth cluster
            o = obs[0]
            dup = Box3D(tuple(np.add(o.box.center, rng.normal(0, 0.003, 3))), o.box.size, o.box.yaw)
            b = o.box2d
            obs.append(Observation(f, "book", 0.6, dup, None, None, (b[0] + 2, b[1] + 5, b[2] - 2, b[3] - 5)))
        frames.append(obs)
    assert split_rows([o for f in frames for o in f]) == [[o for f in frames for o in f]]
    objs = run_kgf(frames, True, True)
    assert len(objs) == 1
    assert abs(objs[0].box.center[1] - ROW_Y[1]) < 0.005


def test_a_chair_with_its_back_detected_as_a_second_box_stays_one():
    rng = np.random.default_rng(4)
    obs = []
    for f in range(60):
        n = rng.normal(0, 0.01, 3)
        obs.append(Observation(f, "chair", 0.9, Box3D((1.0 + n[0], 1.0 + n[1], 0.45), (0.5, 0.5, 0.9)), None, None,
                               (200.0, 100.0, 300.0, 300.0)))
        if f % 3 == 0:  # its back alone: 0.05 m deep, 0.4 m tall, 0.22 m behind the centre (a part, not a chair)
            obs.append(Observation(f, "chair", 0.7, Box3D((1.22, 1.0, 0.7), (0.05, 0.45, 0.4)), None, None,
                                   (210.0, 100.0, 290.0, 190.0)))
    assert len(split_rows(obs)) == 1


def test_side_by_side_on_hand_made_boxes():
    cfg = RowConfig()
    a = Observation(0, "book", 0.9, Box3D((0, 0, 1), (0.2, 0.04, 0.24)), box2d=(0, 0, 10, 10))
    b = Observation(0, "book", 0.9, Box3D((0, 0.04, 1), (0.2, 0.04, 0.24)), box2d=(5, 0, 15, 10))
    same = Observation(0, "book", 0.9, Box3D((0, 0.005, 1), (0.2, 0.04, 0.24)), box2d=(1, 1, 9, 9))
    part = Observation(0, "book", 0.9, Box3D((0, 0.04, 1), (0.05, 0.04, 0.1)), box2d=(5, 0, 15, 10))
    whole = 0.2 * 0.04 * 0.24
    assert side_by_side(a, b, whole, cfg)
    assert not side_by_side(a, same, whole, cfg)  # 5 mm apart: one object's two boxes
    assert not side_by_side(a, part, whole, cfg)  # a twentieth of the object's volume: a part of it
    # across two nodes: frames in which the two have side-by-side detections; a shared detection is not one
    b1 = Observation(1, "book", 0.9, Box3D((0, 0.04, 1), (0.2, 0.04, 0.24)), box2d=(5, 0, 15, 10))
    a1 = Observation(1, "book", 0.9, Box3D((0, 0, 1), (0.2, 0.04, 0.24)), box2d=(0, 0, 10, 10))
    assert row_evidence_frames([a, a1], [b, b1], cfg) == 2
    assert row_evidence_frames([a, b], [b], cfg) == 0  # b is in both nodes (overlapping groups): no evidence
    assert row_evidence_frames([a], [a], cfg) == 0


def test_rows_config_rejects_bad_values():
    with pytest.raises(ValueError):
        RowConfig(volume_share=0.0)
    with pytest.raises(ValueError):
        RowConfig(max_objects=1)


def test_a_long_table_detected_in_halves_stays_one():
    # a 2.4 m conference table: in 12 frames two detections, each a half (1.2 m, its centre 0.6 m off), in the
    # other 36 one detection of the whole table: the boxes that cover both halves' centres say it is one object
    rng = np.random.default_rng(5)
    obs = []
    for f in range(48):
        n = rng.normal(0, 0.02, 3)
        if f % 4 == 0:
            for s in (-1, 1):
                obs.append(Observation(f, "table", 0.8, Box3D((3.0 + s * 0.6 + n[0], 2.0 + n[1], 0.37),
                                                              (1.2, 1.0, 0.75)), box2d=(300.0 + 150 * s, 200.0, 460.0 + 150 * s, 300.0)))
        else:
            obs.append(Observation(f, "table", 0.9, Box3D((3.0 + n[0], 2.0 + n[1], 0.37), (2.4, 1.0, 0.75)),
                                   box2d=(150.0, 200.0, 610.0, 300.0)))
    assert len(split_rows(obs)) == 1
    # the same halves as two global nodes: side by side in 12 frames, but not held apart
    left = [o for o in obs if o.box.center[0] < 2.7]
    rest = [o for o in obs if o.box.center[0] >= 2.7]
    assert row_evidence_frames(left, rest, RowConfig()) == 12 and not held_apart(left, rest, RowConfig())
    # without the whole-table views the halves would be two objects side by side
    halves = [o for o in obs if o.frame % 4 == 0]
    assert len(split_rows(halves)) == 2
