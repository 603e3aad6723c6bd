"""Relations on hand-placed boxes: support (eq. 8-9), containment, adjacency."""
import math

import pytest

from holoscene.scenegraph import Box3D
from holoscene.scenegraph.relations import (RelationConfig, compute_relations, containment,
                                            support_probability)

DESK = Box3D((1.0, 1.0, 0.375), (1.4, 0.7, 0.75))


def cup_at(x, y, bottom, h=0.1):
    return Box3D((x, y, bottom + h / 2), (0.08, 0.08, h))


def test_cup_on_desk_is_supported():
    assert support_probability(cup_at(1.2, 1.1, 0.75), DESK) == pytest.approx(1.0)


def test_cup_beside_desk_is_not_supported():
    assert support_probability(cup_at(2.0, 1.0, 0.75), DESK) == 0.0
    assert support_probability(cup_at(1.0, 1.0, 0.0), DESK) == 0.0  # on the floor below the desk top level


def test_hovering_cup_is_in_between():
    p = support_probability(cup_at(1.2, 1.1, 0.78), DESK)  # 3 cm gap, H_T = cup height 0.1 m
    assert p == pytest.approx(math.cos(math.pi * 0.03 / (2 * 0.1)))
    assert 0.2 < p < 0.95


def test_cup_half_over_the_edge():
    # Footprint half inside the desk's: P_xy about 1/2 (grid samples), P_h = 1.
    p = support_probability(cup_at(1.7, 1.0, 0.75), DESK)
    assert 0.35 < p < 0.65


def test_support_respects_yaw():
    desk = Box3D((0.0, 0.0, 0.375), (1.4, 0.3, 0.75), yaw=math.pi / 2)  # long along y now
    assert support_probability(cup_at(0.0, 0.6, 0.75), desk) == pytest.approx(1.0)
    assert support_probability(cup_at(0.6, 0.0, 0.75), desk) == 0.0


def test_containment_by_volume():
    shelf = Box3D((0.0, 0.0, 0.9), (0.9, 0.35, 1.8))
    book = Box3D((0.1, 0.0, 0.5), (0.04, 0.2, 0.24))
    assert containment(book, shelf) == pytest.approx(1.0)
    half = Box3D((0.45, 0.0, 0.5), (0.2, 0.2, 0.2))  # straddles the side wall
    assert 0.4 < containment(half, shelf) < 0.6
    assert containment(Box3D((2.0, 0.0, 0.5), (0.2, 0.2, 0.2)), shelf) == 0.0


def test_compute_relations_supporters_containers_and_nearest():
    shelf = Box3D((3.0, 0.0, 0.9), (0.9, 0.35, 1.8))
    boxes = [DESK, cup_at(1.2, 1.1, 0.75), cup_at(0.8, 0.9, 0.75), shelf, Box3D((3.1, 0.0, 0.52), (0.04, 0.2, 0.24))]
    rels = {(r.subject, r.object, r.type) for r in compute_relations(boxes, RelationConfig())}
    assert (1, 0, "support") in rels and (2, 0, "support") in rels
    assert (4, 3, "support") in rels and (4, 3, "parent") in rels
    assert not any(t == "parent" and o == 0 for _, o, t in rels)  # nothing is inside the desk
    # Adjacency: the two cups are each other's nearest carried object; desk and shelf are both on the floor.
    adj = {frozenset((a, b)) for a, b, t in rels if t == "adjacency"}
    assert frozenset((1, 2)) in adj and frozenset((0, 3)) in adj
    assert frozenset((1, 0)) not in adj  # support pairs are not adjacency


def test_one_supporter_per_object():
    low = Box3D((0.0, 0.0, 0.25), (1.0, 1.0, 0.5))
    top = Box3D((0.0, 0.0, 0.75), (0.4, 0.4, 0.5))  # on the low box
    cup = cup_at(0.0, 0.0, 1.0)  # on the top box, far above the low one
    rels = [r for r in compute_relations([low, top, cup]) if r.type == "support"]
    assert {(r.subject, r.object) for r in rels} == {(1, 0), (2, 1)}
