"""Structure of the context model: the greedy pairing tree of Algorithm 4.1 and a Chow-Liu tree.

Both are binary merge hierarchies over the leaf classes (:class:`ContextTree`): every merge joins two nodes
and records its **link**, the pair of leaf classes (one under each child) that the message passing uses
for the pair's potential: the most co-occurring such pair (ties: the first in class order).

**Algorithm 4.1** (:func:`learn_tree`): start with the leaves as level 0. To build the next level, repeatedly
join the most co-occurring pair of the current level's not-yet-joined nodes into a parent (the pair
earliest in the level's order wins a tie; the parent lists the earlier node's leaves first); when one node
is left over it is carried up unchanged. The next level lists the new parents in the order they were
formed, then the carried node. Repeat until one root. The co-occurrence of two composite nodes is the mean
of ``M[a, b]`` over the leaf pairs a under one, b under the other.

**Chow-Liu** (:func:`chow_liu_tree`): the maximum spanning tree over the classes on the mutual information
of their presence (Kruskal, ties in class order); merging its edges in Kruskal's order gives the hierarchy,
each edge the link of its merge. Its ``levels``: a node of height h (leaves 0, parent 1 + the higher child)
appears in levels h .. (its parent's height - 1).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["ContextTree", "learn_tree", "chow_liu_tree"]

Node = tuple[str, ...]


@dataclass
class ContextTree:
    """A binary merge hierarchy over ``classes``.

    ``levels[0]`` = the leaves as 1-tuples, ``levels[-1]`` = [root]; every node is the tuple of the leaf
    classes under it; a carried node appears again in the next level. ``merges`` lists
    (left, right, link) in merge order (bottom-up)."""

    classes: list[str]
    levels: list[list[Node]]
    merges: list[tuple[Node, Node, tuple[str, str]]] = field(default_factory=list)
    kind: str = "alg41"

    @property
    def root(self) -> Node:
        """The root node (the tuple of every class)."""
        return self.levels[-1][0]

    @property
    def links(self) -> list[tuple[str, str]]:
        """The link (a, b) of every merge, bottom-up."""
        return [m[2] for m in self.merges]

    def to_dict(self) -> dict:
        """The tree as JSON-ready lists."""
        return {"kind": self.kind, "classes": list(self.classes),
                "levels": [[list(n) for n in lv] for lv in self.levels],
                "merges": [[list(a), list(b), list(l)] for a, b, l in self.merges]}

    @classmethod
    def from_dict(cls, d: dict) -> "ContextTree":
        """A tree from ``to_dict``'s form, checked (:meth:`check`)."""
        t = cls(list(d["classes"]), [[tuple(n) for n in lv] for lv in d["levels"]],
                [(tuple(a), tuple(b), (l[0], l[1])) for a, b, l in d["merges"]], str(d.get("kind", "alg41")))
        t.check()
        return t

    def check(self) -> None:
        """ValueError unless the levels and merges form one valid hierarchy over the classes."""
        if not self.levels or [tuple(n) for n in self.levels[0]] != [(c,) for c in self.classes]:
            raise ValueError("tree: levels[0] must list the classes as 1-tuples")
        if len(self.levels[-1]) != 1 or sorted(self.levels[-1][0]) != sorted(self.classes):
            raise ValueError("tree: the last level must be the single root over all classes")
        if len(self.merges) != len(self.classes) - 1:
            raise ValueError(f"tree: {len(self.classes)} classes need {len(self.classes) - 1} merges, "
                             f"got {len(self.merges)}")
        live = {(c,) for c in self.classes}  # each merge joins two live nodes (inference pops them by key)
        for i, (a, b, link) in enumerate(self.merges):
            if a not in live or b not in live or a == b or link[0] not in a or link[1] not in b:
                raise ValueError(f"tree: merges[{i}] must join two current nodes by a link from the left to the "
                                 f"right one, got {list(a)}, {list(b)}, {list(link)}")
            live -= {a, b}
            live.add(a + b)


def _matrix(M, classes) -> np.ndarray:
    A = np.asarray(M, np.float64)
    n = len(classes)
    if A.shape != (n, n):
        raise ValueError(f"M must have shape ({n}, {n}) for {n} classes, got {A.shape}")
    if not np.isfinite(A).all():
        raise ValueError("M must be finite")
    if len(set(classes)) != n or n == 0:
        raise ValueError(f"classes must be distinct and non-empty, got {list(classes)}")
    return (A + A.T) / 2.0  # co-occurrence is symmetric; a one-sided matrix is read as its mean


def _link(a: Node, b: Node, A: np.ndarray, idx: dict[str, int], tiebreak: np.ndarray | None) -> tuple[str, str]:
    best, link = (-np.inf, -np.inf), (a[0], b[0])
    for x in sorted(a, key=idx.get):
        for y in sorted(b, key=idx.get):
            key = (A[idx[x], idx[y]], 0.0 if tiebreak is None else tiebreak[idx[x], idx[y]])
            if key > best:
                best, link = key, (x, y)
    return link


def learn_tree(M, classes, link_tiebreak=None) -> ContextTree:
    """Algorithm 4.1 on the co-occurrence matrix ``M`` (C x C, any non-negative scale) of ``classes``.
    ``link_tiebreak`` (C x C, optional): among leaf pairs of equal co-occurrence, the link is the one with
    the larger value (e.g. how informative the pair's learned spatial relation is); it never changes the
    tree, only which leaf pair carries each merge's potential."""
    classes = list(classes)
    A = _matrix(M, classes)
    T = None if link_tiebreak is None else _matrix(link_tiebreak, classes)
    idx = {c: i for i, c in enumerate(classes)}
    level: list[Node] = [(c,) for c in classes]
    levels = [level]
    merges = []

    def co(a: Node, b: Node) -> float:
        return float(np.mean([A[idx[x], idx[y]] for x in a for y in b]))

    while len(level) > 1:
        free = list(range(len(level)))
        nxt: list[Node] = []
        while len(free) > 1:
            best, pair = -np.inf, None
            for p, i in enumerate(free):
                for j in free[p + 1:]:
                    v = co(level[i], level[j])
                    if v > best:
                        best, pair = v, (i, j)
            i, j = pair  # type: ignore[misc]
            merges.append((level[i], level[j], _link(level[i], level[j], A, idx, T)))
            nxt.append(level[i] + level[j])
            free.remove(i)
            free.remove(j)
        nxt.extend(level[i] for i in free)  # the odd node, carried up
        level = nxt
        levels.append(level)
    return ContextTree(classes, levels, merges, "alg41")


def chow_liu_tree(mi, classes) -> ContextTree:
    """Chow-Liu structure: maximum spanning tree of the mutual-information matrix ``mi`` over ``classes``."""
    classes = list(classes)
    A = _matrix(mi, classes)
    n = len(classes)
    edges = sorted(((-A[i, j], i, j) for i in range(n) for j in range(i + 1, n)))
    comp = {i: (classes[i],) for i in range(n)}
    owner = list(range(n))
    height = {(c,): 0 for c in classes}
    merges, parent_h = [], {}
    for _, i, j in edges:
        ri, rj = owner[i], owner[j]
        if ri == rj:
            continue
        a, b = comp[ri], comp[rj]
        if classes.index(a[0]) > classes.index(b[0]):
            a, b, i, j = b, a, j, i
        merges.append((a, b, (classes[i], classes[j])))
        node = a + b
        height[node] = 1 + max(height[a], height[b])
        parent_h[a] = parent_h[b] = height[node]
        keep = min(ri, rj)
        for k in range(n):
            if owner[k] in (ri, rj):
                owner[k] = keep
        comp[keep] = node
        comp.pop(max(ri, rj), None)
    root = comp[owner[0]]
    H = height[root]
    levels = []
    order = [(c,) for c in classes] + [a + b for a, b, _ in merges]
    for h in range(H + 1):
        levels.append([nd for nd in order if height[nd] <= h < parent_h.get(nd, H + 1)])
    return ContextTree(classes, levels, merges, "chow_liu")
