"""Algorithm 4.1 on hand-made co-occurrence matrices, and the Chow-Liu tree against independent peers."""
import itertools

import numpy as np
import pytest

from holoscene.context import ContextTree, chow_liu_tree, learn_tree

FIG4 = ["sky", "tree", "road", "vehicle", "pedestrian"]


def fig4_matrix():
    # sky-tree and road-vehicle dominant, pedestrian weakly tied to everything
    return np.array([[50, 44, 20, 15, 3],
                     [44, 45, 15, 12, 2],
                     [20, 15, 60, 42, 6],
                     [15, 12, 42, 55, 5],
                     [3, 2, 6, 5, 20]])


def test_figure_4b():
    t = learn_tree(fig4_matrix(), FIG4)
    assert t.levels == [[("sky",), ("tree",), ("road",), ("vehicle",), ("pedestrian",)],
                        [("sky", "tree"), ("road", "vehicle"), ("pedestrian",)],
                        [("sky", "tree", "road", "vehicle"), ("pedestrian",)],
                        [("sky", "tree", "road", "vehicle", "pedestrian")]]
    assert len(t.levels) == 4 and t.root == tuple(FIG4)
    # Links: the most co-occurring leaf pair across each merge.
    assert t.links == [("sky", "tree"), ("road", "vehicle"), ("sky", "road"), ("road", "pedestrian")]


def test_composite_cooccurrence_is_the_mean_of_member_pairs():
    # a-b join first (10); then (a, b) vs c: mean(M_ac, M_bc) = (9 + 0) / 2 = 4.5 < M_cd = 5, so c-d join
    # although M_ac = 9 is the largest single entry involving c.
    M = np.array([[0, 10, 9, 0], [10, 0, 0, 0], [9, 0, 0, 5], [0, 0, 5, 0]], float)
    t = learn_tree(M, list("abcd"))
    assert t.levels[1] == [("a", "b"), ("c", "d")]
    assert t.links[-1] == ("a", "c")


def test_ties_are_broken_by_level_order_and_repeatable():
    M = np.ones((4, 4))
    for perm in itertools.permutations("abcd"):
        t = learn_tree(M, list(perm))
        assert t.levels[1] == [(perm[0], perm[1]), (perm[2], perm[3])]
    assert learn_tree(M, list("abcd")).to_dict() == learn_tree(M.copy(), list("abcd")).to_dict()


def test_odd_counts_carry_a_node_up():
    M = np.array([[0, 5, 1, 1, 1], [5, 0, 1, 1, 1], [1, 1, 0, 4, 1], [1, 1, 4, 0, 1], [1, 1, 1, 1, 0]], float)
    t = learn_tree(M, list("abcde"))
    assert t.levels[1] == [("a", "b"), ("c", "d"), ("e",)]  # e carried
    assert ("e",) in t.levels[1] and len(t.merges) == 4
    # Three nodes: the best pair joins, the third is carried again.
    t3 = learn_tree(np.array([[0, 1, 2], [1, 0, 3], [2, 3, 0]], float), ["x", "y", "z"])
    assert t3.levels == [[("x",), ("y",), ("z",)], [("y", "z"), ("x",)], [("y", "z", "x")]]


def test_one_and_two_classes():
    t1 = learn_tree([[3]], ["sky"])
    assert t1.levels == [[("sky",)]] and t1.root == ("sky",) and t1.merges == []
    t2 = learn_tree([[3, 1], [1, 2]], ["sky", "road"])
    assert t2.levels == [[("sky",), ("road",)], [("sky", "road")]]
    assert t2.links == [("sky", "road")]


def test_bad_input():
    with pytest.raises(ValueError, match="M must have shape"):
        learn_tree(np.ones((2, 3)), ["a", "b"])
    with pytest.raises(ValueError, match="distinct"):
        learn_tree(np.ones((2, 2)), ["a", "a"])
    with pytest.raises(ValueError, match="finite"):
        learn_tree(np.array([[1, np.nan], [np.nan, 1]]), ["a", "b"])


def test_round_trip_dict():
    t = learn_tree(fig4_matrix(), FIG4)
    assert ContextTree.from_dict(t.to_dict()) == t


def _edges(t):
    return {frozenset(link) for link in t.links}


def test_chow_liu_is_the_maximum_spanning_tree():
    nx = pytest.importorskip("networkx")
    rng = np.random.default_rng(4)
    names = [f"c{i}" for i in range(7)]
    mi = rng.random((7, 7))
    mi = (mi + mi.T) / 2
    t = chow_liu_tree(mi, names)
    g = nx.Graph()
    for i, j in itertools.combinations(range(7), 2):
        g.add_edge(names[i], names[j], weight=mi[i, j])
    ref = nx.maximum_spanning_tree(g)
    assert _edges(t) == {frozenset(e) for e in ref.edges()}
    assert t.levels[0] == [(n,) for n in names] and sorted(t.root) == names and len(t.merges) == 6


def test_chow_liu_matches_pgmpy_on_presence_data():
    pgmpy = pytest.importorskip("pgmpy.estimators")
    pd = pytest.importorskip("pandas")
    from holoscene.context import LabelledScene, SceneObject, learn_potentials, mutual_information

    # Presence data from a known chain a - b - c - d (each copies its parent with prob 0.9).
    rng = np.random.default_rng(0)
    rows = []
    for _ in range(3000):
        a = rng.random() < 0.5
        b = a if rng.random() < 0.9 else not a
        c = b if rng.random() < 0.85 else not b
        d = c if rng.random() < 0.8 else not c
        rows.append({"a": a, "b": b, "c": c, "d": d})
    scenes = [LabelledScene(str(i), (100, 100), [SceneObject(k, (10, 10, 20, 20)) for k, v in r.items() if v])
              for i, r in enumerate(rows)]
    P = learn_potentials([s for s in scenes if s.objects], ["a", "b", "c", "d"])
    t = chow_liu_tree(mutual_information(P), P.classes)
    df = pd.DataFrame([{k: int(v) for k, v in r.items()} for r in rows if any(r.values())])
    dag = pgmpy.TreeSearch(df, root_node="a").estimate(estimator_type="chow-liu", show_progress=False)
    assert _edges(t) == {frozenset(e) for e in dag.edges()} == {frozenset("ab"), frozenset("bc"), frozenset("cd")}
