"""Eq. 10-12 merge of local scene graph nodes into the global graph, on hand-made nodes."""
import math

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
