"""Bounded memory per global node (MergeConfig.max_members, scenegraph.summary): hand-made local nodes of one
object seen again and again, against the same builder that never compacts and against merge_observations of
every observation (the uncompacted definition)."""
import numpy as np
import pytest

from holoscene.scenegraph import Box3D
from holoscene.scenegraph.extraction import ExtractedObject, Observation, merge_observations
from holoscene.scenegraph.merge import GlobalGraphBuilder, MergeConfig
from holoscene.scenegraph.summary import expand_ranges, thin_evenly, to_ranges

NEVER = 10**9  # max_members that is never reached: the uncompacted peer


def local_node(rng, group, cat="desk", per=5, centre=(1.0, 2.0, 0.37), size=(1.4, 0.7, 0.74), tag=None):
    """One local node of ``per`` noisy observations in frames of group ``group`` (frames 10*group ...)."""
    obs = []
    for k in range(per):
        c = tuple(np.add(centre, rng.normal(0, 0.04, 3)))
        s = tuple(np.add(size, rng.normal(0, 0.02, 3)))
        col = tuple(float(v) for v in rng.uniform(80, 160, 3))
        box = Box3D(c, s, float(rng.normal(0, 0.05)))
        obs.append(Observation(10 * group + 2 * k, cat, float(rng.uniform(0.5, 1.0)), box, col, tag))
    return merge_observations(obs)


def build(groups, max_members, reservoir=64, seed=3, extra=None):
    rng = np.random.default_rng(seed)
    b = GlobalGraphBuilder(MergeConfig(max_members=max_members, reservoir=reservoir))
    every = []
    for g in range(groups):
        tag = 7 if g == 3 else (9 if g == groups - 1 else None)
        objs = [local_node(rng, g, tag=tag)]
        if extra and g % extra == 1 and g != groups - 1:  # a relabelled view now and then
            objs = [local_node(rng, g, cat="table", per=2, centre=(1.005, 2.0, 0.37), tag=tag)]
        every += [o for ob in objs for o in ob.observations]
        b.add_local(objs)
    return b, every


def held(node):
    """Observations and member objects one node holds."""
    n_obs = sum(len(m.observations) for m in node.members) + sum(len(s.observations) for s in node.summaries.values())
    n_diag = sum(len(s.diags) for s in node.summaries.values())
    return len(node.members), n_obs, n_diag


@pytest.mark.parametrize("extra", [None, 3])
def test_below_k_nothing_changes(extra):
    b, _ = build(12, 16, extra=extra)
    ref, _ = build(12, NEVER, extra=extra)
    assert len(b.nodes) == len(ref.nodes) == 1
    n, r = b.nodes[0], ref.nodes[0]
    assert not n.summaries and len(n.members) == len(r.members) > 12 - 1
    assert n.merged() == r.merged()  # exact: boxes, colour, frames, tags, observations
    assert np.array_equal(n.center(), r.center()) and n.diag() == r.diag()
    assert n.frames_seen() == r.frames_seen() and n.votes == r.votes


@pytest.mark.parametrize("extra", [None, 3])
def test_above_k_memory_bounded_and_close(extra):
    held_at = {}
    for groups in (40, 200):
        b, every = build(groups, 16, reservoir=64, extra=extra)
        ref, _ = build(groups, NEVER, extra=extra)
        assert len(b.nodes) == len(ref.nodes) == 1
        n, r = b.nodes[0], ref.nodes[0]
        members, n_obs, n_diag = held(n)
        assert members <= 16 and n_diag <= 64 * len(n.summaries)
        assert n_obs <= 16 * 5 + 64 * len(n.summaries)
        assert held(r)[1] == len(every) > n_obs  # the peer keeps everything
        held_at[groups] = held(n)
        m, mr = n.merged(), r.merged()
        # The uncompacted merge is merge_observations of every observation of the winning category.
        full = merge_observations([o for o in every if o.category == "desk"])
        assert mr.box == full.box
        assert m.category == mr.category == "desk"
        assert np.linalg.norm(np.subtract(m.box.center, mr.box.center)) < 0.02
        assert np.abs(np.subtract(m.box.size, mr.box.size)).max() < 0.01
        assert abs(m.box.yaw - mr.box.yaw) < 0.02
        assert np.abs(np.subtract(m.color, mr.color)).max() <= 8
        assert m.frames == mr.frames and m.tag_ids == mr.tag_ids == [7, 9] and m.score == mr.score  # exact
        assert n.frames_seen() == r.frames_seen()
        assert np.linalg.norm(n.center() - r.center()) < 1e-9  # running sums: exact up to rounding
        assert abs(n.diag() - r.diag()) < 0.01
        assert n.votes == pytest.approx(r.votes)
    assert held_at[200] == held_at[40] or held_at[200][1] <= held_at[40][1] + 64  # no growth with the sequence


def test_joined_nodes_keep_exact_frames_and_bounded_members():
    rng = np.random.default_rng(5)
    cfg = MergeConfig(max_members=16, reservoir=32, overlap=0.3)
    b, ref = GlobalGraphBuilder(cfg), GlobalGraphBuilder(MergeConfig(max_members=NEVER, overlap=0.3))
    for g in range(60):
        # Two halves of one long table, too far apart for eq. 10-12 but overlapping: joined at the end.
        objs = [local_node(rng, g, "table", centre=(0.0, 0, 0.4), size=(2.0, 1.0, 0.8)),
                local_node(rng, g, "table", centre=(1.1, 0, 0.4), size=(2.0, 1.0, 0.8))]
        b.add_local(objs)
        ref.add_local(objs)
    assert len(b.nodes) == len(ref.nodes) == 2
    assert b.join_overlapping() == ref.join_overlapping() == 1
    n, r = b.nodes[0], ref.nodes[0]
    assert len(n.members) <= 16 and len(n.summaries["table"].observations) <= 32
    assert n.merged().frames == r.merged().frames and n.frames_seen() == r.frames_seen()
    assert np.linalg.norm(n.center() - r.center()) < 1e-9
    assert np.linalg.norm(np.subtract(n.merged().box.center, r.merged().box.center)) < 0.05


def test_helpers():
    assert thin_evenly(list(range(10)), 4) == [0, 3, 6, 9] and thin_evenly([1, 2], 5) == [1, 2]
    fr = [5, 1, 2, 3, 9, 10, 2]
    assert to_ranges(fr) == [(1, 4), (5, 6), (9, 11)] and expand_ranges(to_ranges(fr)) == sorted(set(fr))
