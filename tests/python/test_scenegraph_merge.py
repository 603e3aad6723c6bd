"""Eq. 10-12 merge of local scene graph nodes into the global graph, on hand-made nodes."""
import math

import numpy as np

import pytest

from holoscene.scenegraph import Box3D
from holoscene.scenegraph.extraction import ExtractedObject, Observation
from holoscene.scenegraph.merge import GlobalGraphBuilder, MergeConfig, merge_score


def node(cat, center, size, frames=5, score=0.9):
    box = Box3D(center, size)
    obs = [Observation(f, cat, score, box) for f in range(frames)]
    return ExtractedObject(cat, box, score, None, list(range(frames)), obs)


def test_score_formula():
    cfg = MergeConfig()
    s = merge_score("cup", (0, 0, 0), 0.15, "cup", (0.03, 0, 0), 0.15, cfg)
    assert s == pytest.approx(0.2 + 0.8 * math.exp(-2.0 / 0.15 * 0.03))
    # Another category: only the position term counts.
    assert merge_score("cup", (0, 0, 0), 0.15, "bowl", (0.03, 0, 0), 0.15, cfg) == pytest.approx(
        0.8 * math.exp(-2.0 / 0.15 * 0.03))


def test_alpha_grows_for_smaller_objects():
    # The same 10 cm offset: two beds are one, two cups are not.
    assert merge_score("bed", (0, 0, 0), 2.5, "bed", (0.1, 0, 0), 2.5) > 0.5
    assert merge_score("cup", (0, 0, 0), 0.15, "cup", (0.1, 0, 0), 0.15) < 0.5


def test_builder_merges_overlapping_groups_and_keeps_distinct_objects():
    b = GlobalGraphBuilder(MergeConfig())
    g1 = [node("desk", (1, 1, 0.37), (1.4, 0.7, 0.74)), node("cup", (1.2, 1.1, 0.8), (0.08, 0.08, 0.1))]
    g2 = [node("desk", (1.05, 0.98, 0.37), (1.4, 0.7, 0.74)), node("cup", (1.21, 1.1, 0.8), (0.08, 0.08, 0.1)),
          node("cup", (0.7, 1.0, 0.8), (0.08, 0.08, 0.1))]
    assert b.add_local(g1) == [0, 1]
    assert b.add_local(g2) == [0, 1, 2]
    objs = b.objects()
    assert [o.category for o in objs] == ["desk", "cup", "cup"]
    assert objs[0].box.center[0] == pytest.approx(1.025)  # averaged over both groups' observations


def test_builder_relabels_by_votes():
    b = GlobalGraphBuilder()
    b.add_local([node("cup", (0, 0, 0.8), (0.08, 0.08, 0.1), frames=10)])
    b.add_local([node("bowl", (0.002, 0, 0.8), (0.08, 0.08, 0.1), frames=2)])  # a relabelled view, very close
    assert len(b.nodes) == 1 and b.nodes[0].category == "cup"


def test_nodes_of_one_local_graph_never_merge():
    b = GlobalGraphBuilder()
    b.add_local([node("book", (0, 0, 0.5), (0.03, 0.2, 0.24))])
    idx = b.add_local([node("book", (0.0, 0.0, 0.5), (0.03, 0.2, 0.24)), node("book", (0.01, 0.0, 0.5), (0.03, 0.2, 0.24))])
    assert idx[0] != idx[1]


def test_global_fake_rule_over_the_whole_sequence():
    # Seen in 2 frames although 40 frames had it in view: a fake; seen in 2 of 3: real (glimpsed); 6 frames: real.
    b = GlobalGraphBuilder()
    b.add_local([node("chair", (0, 0, 0.4), (0.5, 0.5, 0.9), frames=2), node("cup", (3, 0, 0.8), (0.08, 0.08, 0.1),
                 frames=2), node("desk", (6, 0, 0.4), (1.4, 0.7, 0.75), frames=6)])
    views = {"chair": 40, "cup": 3, "desk": 50}
    at = {0: "chair", 3: "cup", 6: "desk"}
    removed = b.drop_fakes(3, 0.25, lambda c, near: views[at[int(round(c[0]))]])
    assert removed == 1 and sorted(n.category for n in b.nodes) == ["cup", "desk"]
    # The views are those of the node's centre with half its diagonal as the near margin.
    calls = []
    GlobalGraphBuilder().drop_fakes(3, 0.25, lambda c, near: calls.append((tuple(c), near)) or 0)
    assert calls == []
    b2 = GlobalGraphBuilder()
    b2.add_local([node("desk", (6, 0, 0.4), (1.4, 0.7, 0.75), frames=1)])
    b2.drop_fakes(3, 0.25, lambda c, near: calls.append((tuple(c), near)) or 1)
    assert calls[0][0] == pytest.approx((6, 0, 0.4)) and calls[0][1] == pytest.approx(0.5 * math.hypot(1.4, 0.7, 0.75))
    assert len(b2.nodes) == 1  # seen in its only view


def test_overlapping_nodes_of_one_category_are_joined():
    # A counter seen in two parts: local nodes 0.9 m apart (too far for eq. 12) whose boxes mostly overlap.
    b = GlobalGraphBuilder()
    b.add_local([node("counter", (0.0, 0.0, 0.45), (2.0, 0.6, 0.9))])
    b.add_local([node("counter", (0.9, 0.0, 0.45), (0.4, 0.6, 0.9)),  # inside the first one's box
                 node("cabinet", (0.9, 0.05, 0.45), (0.4, 0.5, 0.9)),  # another category: kept apart
                 node("counter", (3.0, 0.0, 0.45), (1.0, 0.6, 0.9))])  # touching end to end: another counter
    assert len(b.nodes) == 4
    assert b.join_overlapping() == 1
    assert sorted(n.category for n in b.nodes) == ["cabinet", "counter", "counter"]
    assert max(len(n.members) for n in b.nodes) == 2


def test_box_iou_matches_the_analytic_overlap():
    from holoscene.scenegraph.merge import box_iou

    a, b = Box3D((0, 0, 0.5), (1, 1, 1)), Box3D((0.3, 0.2, 0.5), (1, 1, 1))
    assert box_iou(a, b) == pytest.approx(0.56 / 1.44, abs=0.03)
    assert box_iou(a, a) == pytest.approx(1.0, abs=0.01)
    # A unit square turned 45 degrees over itself: the octagon 2 (sqrt 2 - 1).
    o = 2 * (math.sqrt(2) - 1)
    assert box_iou(a, Box3D((0, 0, 0.5), (1, 1, 1), math.pi / 4)) == pytest.approx(o / (2 - o), abs=1e-4)
    assert box_iou(Box3D((0, 0, 0.5), (2, 1, 1)), Box3D((0, 0, 0.5), (1, 2, 1), math.pi / 2)) == pytest.approx(1.0)
    assert box_iou(a, Box3D((3, 0, 0.5), (1, 1, 1))) == 0.0


def test_a_box_labelled_two_ways_is_one_object_under_the_most_voted_category():
    # The detector called one tv "monitor" in a few frames (from another side: the box 20 cm off): two global
    # nodes of two categories on one place.
    b = GlobalGraphBuilder(MergeConfig())
    b.add_local([node("tv", (1.0, 1.0, 1.0), (0.6, 0.3, 0.5), frames=20)])
    b.add_local([node("monitor", (1.2, 1.0, 1.0), (0.6, 0.3, 0.5), frames=4)])
    assert len(b.nodes) == 2  # eq. 10-12 alone keeps them apart (another category, 20 cm off)
    assert b.join_overlapping() == 1
    assert [o.category for o in b.objects()] == ["tv"]


def test_objects_on_or_in_another_are_not_joined_across_categories():
    b = GlobalGraphBuilder(MergeConfig())
    b.add_local([node("shelf", (0, 0, 0.9), (0.9, 0.35, 1.8), frames=20), node("book", (0.1, 0, 1.0),
                 (0.2, 0.2, 0.25)), node("desk", (2, 0, 0.37), (1.4, 0.7, 0.74)),
                 node("laptop", (2, 0, 0.76), (0.35, 0.25, 0.04))])
    assert b.join_overlapping() == 0
    assert sorted(o.category for o in b.objects()) == ["book", "desk", "laptop", "shelf"]
    off = GlobalGraphBuilder(MergeConfig(relabel_iou=1.0))
    off.add_local([node("tv", (1.0, 1.0, 1.0), (0.6, 0.3, 0.5), frames=20)])
    off.add_local([node("monitor", (1.2, 1.0, 1.0), (0.6, 0.3, 0.5), frames=4)])
    assert off.join_overlapping() == 0


def test_default_global_fake_rule_goes_by_the_share_of_views():
    # Defaults (kgf.global_min_frames 50, global_min_rate 0.25): 3 detections in 30 frames of view is a fake,
    # 10 in 30 real, and a node seen in a group's worth of frames is real whatever its share.
    from holoscene.scenegraph.keyframes import KGFConfig

    cfg = KGFConfig()
    b = GlobalGraphBuilder()
    b.add_local([node("chair", (0, 0, 0.4), (0.5, 0.5, 0.9), frames=3), node("cup", (3, 0, 0.8), (0.08, 0.08, 0.1),
                 frames=10), node("desk", (6, 0, 0.4), (1.4, 0.7, 0.75), frames=50)])
    views = {0: 30, 3: 30, 6: 400}
    removed = b.drop_fakes(cfg.global_min_frames, cfg.global_min_rate, lambda c, near: views[int(round(c[0]))])
    assert removed == 1 and sorted(n.category for n in b.nodes) == ["cup", "desk"]


def test_a_top_cut_by_the_image_edge_is_a_lower_bound():
    """A 1.8 m shelf seen in 8 frames: 6 whose 2D box starts at the image's top row (its top cut off, so the
    fitted top is 1.2-1.75 m) and 2 full views (1.79-1.80 m). Mean centre + median height put the merged top at
    1.58 m; the cut frames' tops are lower bounds, so the top rises to their upper quartile (1.65 m), and the
    bottom stays. Without cut frames the merge is the mean-centre, median-height one."""
    from holoscene.scenegraph.extraction import merge_observations

    def ob(frame, top, row):
        return Observation(frame, "shelf", 0.9, Box3D((1.0, 2.0, top / 2), (1.0, 0.35, top), 0.0),
                           box2d=(100.0, row, 300.0, 470.0))

    cut_tops, full_tops = [1.2, 1.3, 1.4, 1.5, 1.7, 1.75], [1.79, 1.8]
    tops = cut_tops + full_tops
    median_rule_top = float(np.mean(tops)) / 2 + float(np.median(tops)) / 2
    median_rule_bottom = float(np.mean(tops)) / 2 - float(np.median(tops)) / 2
    merged = merge_observations([ob(k, t, 0.0) for k, t in enumerate(cut_tops)] +
                                [ob(6 + k, t, 40.0) for k, t in enumerate(full_tops)])
    assert median_rule_top == pytest.approx(1.5775)
    assert merged.box.top == pytest.approx(float(np.quantile(cut_tops, 0.75)))  # 1.65, nearer the GT 1.8
    assert merged.box.bottom == pytest.approx(median_rule_bottom)
    uncut = merge_observations([ob(k, t, 20.0) for k, t in enumerate(tops)])
    assert uncut.box.top == pytest.approx(median_rule_top)


def test_fake_rule_rescue_keeps_the_carrier_of_what_would_float():
    """``drop_fakes(..., rescue=carriers_of_floating)``: a shelf counted "in view" through a wall (seen in 8 of 40
    counted frames) carries two books seen in 30 frames each, which nothing else carries; the rule alone removes
    the shelf and leaves the books in the air, the rescue keeps it. A duplicate desk under a cup that the kept
    desk carries, and a one-look vase on the floor, carry nothing of what stays: both go either way; nor does a
    lamp's second box under it (a pair the priors never saw; without priors geometry alone rescues it)."""
    from holoscene.scenegraph.assemble import carriers_of_floating
    from holoscene.scenegraph.priors import default_priors

    pri = default_priors()

    def build():
        b = GlobalGraphBuilder()
        b.add_local([node("shelf", (0.0, 0.0, 0.9), (0.9, 0.35, 1.8), frames=8),
                     node("book", (-0.2, 0.0, 1.17), (0.04, 0.22, 0.24), frames=30),
                     node("book", (0.2, 0.0, 0.57), (0.04, 0.22, 0.24), frames=30),
                     node("desk", (4.0, 0.0, 0.37), (1.4, 0.7, 0.74), frames=60),
                     node("cup", (4.2, 0.1, 0.79), (0.08, 0.08, 0.1), frames=30),
                     node("desk", (4.3, 0.1, 0.37), (1.4, 0.7, 0.74), frames=5),
                     node("vase", (2.0, 2.0, 0.15), (0.15, 0.15, 0.3), frames=1),
                     # a lamp fitted twice: the 3-frame lower box "carries" the upper one, whose cabinet was
                     # never detected; the priors never saw a lamp on a lamp
                     node("lamp", (8.0, 0.0, 1.06), (0.2, 0.2, 0.12), frames=60),
                     node("lamp", (8.05, 0.05, 0.91), (0.16, 0.16, 0.18), frames=3)])
        return b

    views = lambda c, near: 40  # noqa: E731 - every node counted in view of 40 frames
    plain = build()
    assert plain.drop_fakes(50, 0.25, views) == 4
    assert sorted(n.category for n in plain.nodes) == ["book", "book", "cup", "desk", "lamp"]
    rescued = build()
    assert rescued.drop_fakes(50, 0.25, views, rescue=lambda k, r: carriers_of_floating(k, r, None, pri)) == 3
    assert [n.category for n in rescued.nodes] == ["shelf", "book", "book", "desk", "cup", "lamp"]  # order kept
    # Geometry alone (no priors) reads the books as inside the shelf too: the same rescue.
    assert carriers_of_floating(plain.objects(), [o for o in build().objects() if o.category in ("shelf", "vase")]) \
        == [0]
    assert carriers_of_floating(plain.objects(), build().objects()[-1:]) == [0]
    # Nothing floats, nothing is rescued; no candidates, nothing either.
    assert carriers_of_floating([o for o in plain.objects() if o.category != "book"], build().objects()[:1]) == []
    assert carriers_of_floating(plain.objects(), []) == []
