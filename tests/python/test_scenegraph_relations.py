"""Relations on hand-placed boxes: support (eq. 8-9), containment, adjacency."""
import math

import pytest

from holoscene.scenegraph import Box3D
from holoscene.scenegraph.relations import (RelationConfig, compute_relations, containment,
                                            floor_support_probability, nearest_by_gap, support_probability)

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


def test_thin_object_on_a_desk_whose_fitted_top_is_too_high():
    # The desk's box was fitted 5 cm too high (points of what rests on it joined its cluster); a 3 cm keyboard
    # lying on the true top is still on it (H_T is at least contact_tolerance), and not inside it.
    desk = Box3D((1.0, 1.0, 0.40), (1.4, 0.7, 0.80))  # true top 0.75
    keyboard = Box3D((1.0, 1.0, 0.765), (0.45, 0.15, 0.03))
    rels = {(r.subject, r.object, r.type) for r in compute_relations([desk, keyboard])}
    assert (1, 0, "support") in rels and (1, 0, "parent") not in rels
    # With H_T = the keyboard's own 3 cm the 5 cm error leaves nothing.
    assert support_probability(keyboard, desk) == 0.0
    assert 0.3 < support_probability(keyboard, desk, min_h_t=0.1) < 0.9
    # Well below the top (more than the tolerance) it is in the desk (a drawer), no longer on it.
    in_drawer = Box3D((1.0, 1.0, 0.5), (0.45, 0.15, 0.03))
    drawer = {(r.subject, r.object, r.type) for r in compute_relations([desk, in_drawer])}
    assert (1, 0, "parent") in drawer


def test_floor_standing_object_is_not_inside_a_box_that_swallowed_it():
    # A fridge box fitted too wide covers most of the counter beside it; the counter stands on the floor.
    fridge = Box3D((0.4, 0.8, 0.93), (0.9, 1.6, 1.85))
    counter = Box3D((0.45, 1.2, 0.45), (0.5, 0.6, 0.9))
    assert containment(counter, fridge) > 0.5
    assert not [r for r in compute_relations([fridge, counter]) if r.type in ("support", "parent")]
    # A bottle in the container's lower compartment (bottom 0.1 m up) is still inside it.
    cabinet = Box3D((0.0, 0.0, 0.45), (0.8, 0.45, 0.9))
    bottle = Box3D((0.2, 0.0, 0.23), (0.07, 0.07, 0.26))
    rels = {(r.subject, r.object, r.type) for r in compute_relations([cabinet, bottle])}
    assert (1, 0, "support") in rels and (1, 0, "parent") in rels
    assert floor_support_probability(counter) == pytest.approx(1.0)
    assert floor_support_probability(cup_at(0, 0, 0.75)) == 0.0


def test_adjacency_ties_go_to_the_nearest_centre():
    # Books in a row touch (gap 0 on both sides): each one's neighbour is the one with the nearer centre.
    thick, thin = 0.06, 0.02
    a = Box3D((0.0, 0.0, 0.1), (thick, 0.2, 0.2))
    b = Box3D((thick / 2 + thin / 2, 0.0, 0.1), (thin, 0.2, 0.2))  # touches a on its right
    c = Box3D((-thick / 2 - thick / 2, 0.0, 0.1), (thick, 0.2, 0.2))  # touches a on its left
    k, gap = nearest_by_gap(a, [c, b], tie=0.02)
    assert (k, gap) == (1, 0.0)
    assert nearest_by_gap(a, [], 0.02) == (-1, math.inf)
    # Outside the tie the smaller gap wins whatever the centres.
    far_big = Box3D((0.6, 0.0, 0.1), (1.0, 0.2, 0.2))  # gap 0.07, centre 0.6 away
    near_small = Box3D((0.0, 0.25, 0.1), (0.02, 0.02, 0.02))  # gap 0.14, centre 0.25 away
    assert nearest_by_gap(a, [near_small, far_big], tie=0.02)[0] == 1


def test_supported_objects_join_their_supporters_room():
    from holoscene.scenegraph.assemble import assemble_graph, rooms_following_support
    from holoscene.scenegraph.extraction import ExtractedObject

    def ob(cat, box):
        return ExtractedObject(cat, box, 0.9, None, [0])

    # The desk was seen mostly from room 0; the plate on it and the cup on the plate (a support chain) and a
    # chair standing on the floor from room 1.
    plate, cup = Box3D((1.2, 1.1, 0.76), (0.25, 0.25, 0.02)), cup_at(1.2, 1.1, 0.77)
    chair = Box3D((3.0, 1.0, 0.45), (0.5, 0.5, 0.9))
    objs = [ob("desk", DESK), ob("plate", plate), ob("cup", cup), ob("chair", chair)]
    assert rooms_following_support(objs, [0, 1, 1, 1]) == [0, 0, 0, 1]
    g = assemble_graph(objs, [0, 1, 1, 1], None, False)
    rooms = {o.category: o.room for o in g.objects.values()}
    assert rooms["cup"] == rooms["desk"] == rooms["plate"] != rooms["chair"]
    sup = {(g.objects[r.source].category, g.objects[r.target].category) for r in g.relations if r.type == "support"}
    assert sup == {("plate", "desk"), ("cup", "plate")}


def test_floating_cup_rests_on_a_partial_counter_within_reach():
    # A counter seen from the front: its fitted box covers only the front 0.3 m of a 0.6 m deep top; the cup
    # stands on the back half, at the counter's top height. Within reach (0.3 m): supported; beyond: not.
    counter = Box3D((0.0, 0.45, 0.45), (2.0, 0.3, 0.9))
    cup = cup_at(0.0, 0.15, 0.9)
    rels = compute_relations([counter, cup], RelationConfig())
    sup = [r for r in rels if r.type == "support"]
    assert [(r.subject, r.object) for r in sup] == [(1, 0)]
    assert 0.05 <= sup[0].probability <= RelationConfig().reach_weight
    assert not any(r.type == "support" for r in compute_relations([counter, cup], RelationConfig(support_reach=0)))
    far = cup_at(0.0, -0.4, 0.9)  # 0.7 m behind the box: out of reach
    assert not any(r.type == "support" for r in compute_relations([counter, far], RelationConfig()))
    low = cup_at(0.0, 0.15, 0.5)  # at another height: no contact, whatever the reach
    assert not any(r.type == "support" for r in compute_relations([counter, low], RelationConfig()))


def test_reach_does_not_override_an_overlapping_supporter():
    table = Box3D((0.0, 0.0, 0.375), (1.0, 1.0, 0.75))
    near_desk = Box3D((0.0, 0.75, 0.375), (1.0, 0.4, 0.75))  # 0.05 m beside the cup's edge
    cup = cup_at(0.0, 0.45, 0.75)  # inside the table's footprint
    sup = [(r.subject, r.object) for r in compute_relations([table, near_desk, cup]) if r.type == "support"]
    assert sup == [(2, 0)]


def _typed(boxes, prior=None):
    return {(r.subject, r.object, r.type) for r in compute_relations(boxes, RelationConfig(), relation_prior=prior)}


def test_priors_choose_among_candidate_supporters():
    from holoscene.scenegraph.priors import default_priors
    from holoscene.scenegraph.relations import category_prior

    # A fridge's fitted box reaches over the counter beside it; the bottle on the counter is then geometrically
    # both "inside the fridge" and "on the counter". Geometry alone takes the fridge (containment 1); the
    # priors (bottles rest on counters, never in fridges in the labelled scenes) take the counter.
    counter = Box3D((0.0, 0.0, 0.45), (1.6, 0.6, 0.9))
    fridge = Box3D((0.9, 0.0, 0.9), (0.9, 0.65, 1.8))
    bottle = Box3D((0.65, 0.0, 1.04), (0.07, 0.07, 0.24))  # 2 cm above the fitted counter top
    boxes = [counter, fridge, bottle]
    assert (2, 1, "support") in _typed(boxes)
    got = _typed(boxes, category_prior(["counter", "refrigerator", "bottle"], default_priors()))
    assert (2, 0, "support") in got and not any(s == 2 and o == 1 for s, o, _ in got)


def test_priors_tell_contents_from_an_object_on_a_top_fitted_too_high():
    from holoscene.scenegraph.priors import default_priors
    from holoscene.scenegraph.relations import category_prior

    pri = default_priors()
    # A shelf whose fitted top (1.79) is 2 cm under the top of a book on its upper board: geometry alone reads
    # the book as resting on the shelf's top; the priors (books in shelves are inside them) as contents.
    shelf, book = Box3D((0.0, 0.0, 0.895), (0.9, 0.35, 1.79)), Box3D((0.1, 0.0, 1.68), (0.04, 0.22, 0.26))
    assert _typed([shelf, book]) == {(1, 0, "support")}
    assert _typed([shelf, book], category_prior(["shelf", "book"], pri)) == {(1, 0, "support"), (1, 0, "parent")}
    # A counter whose fitted top (1.04) is 13 cm above the cup's bottom (what rests on it joined its cluster):
    # no relation from geometry; the priors (cups rest on counters, never in them) read it as on the counter.
    counter, cup = Box3D((0.0, 0.0, 0.52), (1.4, 0.6, 1.04)), cup_at(0.2, 0.0, 0.91, h=0.11)
    assert _typed([counter, cup]) == set()
    assert _typed([counter, cup], category_prior(["counter", "cup"], pri)) == {(1, 0, "support")}
    # A category the priors never saw falls back to geometry alone.
    assert _typed([counter, cup], category_prior(["counter", "gizmo"], pri)) == set()


def test_a_supporters_top_comes_down_to_what_rests_on_it():
    # The desk's fitted top (0.84) is 8 cm above its real top (0.76): the monitor's points joined its cluster.
    # The keyboard and the mouse on it pass as supported, with a low P_h, and a phone lying on it is so far below
    # the fitted top that geometry reads it as inside the desk. The bottoms of the first two put the top at
    # 0.76: the second pass gives them P_h = 1 and puts the phone on the desk.
    desk = Box3D((0.0, 0.0, 0.42), (1.4, 0.7, 0.84))
    keyboard, mouse = Box3D((0.0, -0.1, 0.775), (0.44, 0.14, 0.03)), Box3D((0.4, -0.1, 0.78), (0.06, 0.11, 0.04))
    phone = Box3D((-0.45, 0.1, 0.74), (0.07, 0.15, 0.01))  # bottom 0.735
    boxes = [desk, keyboard, mouse, phone]

    def rels(cfg):
        return {(r.subject, r.type): r.probability for r in compute_relations(boxes, cfg) if r.type != "adjacency"}

    once = rels(RelationConfig(tops_from_carried=False))
    assert set(once) == {(1, "support"), (2, "support"), (3, "support"), (3, "parent")}
    assert once[1, "support"] < 0.5 and once[2, "support"] < 0.5
    twice = rels(RelationConfig())
    assert set(twice) == {(1, "support"), (2, "support"), (3, "support")} and min(twice.values()) > 0.9


def test_books_of_a_partially_fitted_shelf_are_its_contents_within_reach():
    from holoscene.scenegraph.priors import default_priors
    from holoscene.scenegraph.relations import category_prior

    # The shelf's box covers only its left part (0.5 of 0.9 m); a book on a board of the right part lies 0.15 m
    # outside it. With the priors (books are in shelves) it is the shelf's content within reach; geometry alone
    # cannot tell it from a box floating beside a cabinet and relates nothing; out of reach, nothing either.
    shelf = Box3D((-0.2, 0.0, 0.9), (0.5, 0.35, 1.8))
    book, far = Box3D((0.2, 0.0, 1.2), (0.04, 0.22, 0.24)), Box3D((0.7, 0.0, 1.2), (0.04, 0.22, 0.24))
    prior = category_prior(["shelf", "book", "book"], default_priors())
    assert _typed([shelf, book]) == set()
    rels = {(r.subject, r.object, r.type): r.probability
            for r in compute_relations([shelf, book, far], RelationConfig(), relation_prior=prior) if r.type != "adjacency"}
    assert set(rels) == {(1, 0, "support"), (1, 0, "parent")}
    assert 0.05 <= rels[1, 0, "support"] <= RelationConfig().reach_weight


def test_a_bottle_beside_a_partly_fitted_desk_is_on_the_desk_not_on_the_phone_it_touches():
    from holoscene.scenegraph.priors import default_priors
    from holoscene.scenegraph.relations import category_prior

    # The desk's box covers only the part of its top the camera saw; a bottle stands 0.1 m beyond the box's
    # edge, its footprint over a phone lying there. Geometry puts the bottle on the phone (the only box under
    # it); the priors (bottles rest on desks, never on phones) take the desk within reach.
    desk = Box3D((0.0, 0.0, 0.38), (0.8, 0.7, 0.76))
    phone = Box3D((0.55, 0.0, 0.765), (0.08, 0.15, 0.01))
    bottle = Box3D((0.55, 0.0, 0.89), (0.07, 0.07, 0.24))  # bottom 0.77: on the phone's top
    boxes = [desk, phone, bottle]
    pri = category_prior(["desk", "phone", "bottle"], default_priors())
    assert (2, 1, "support") in _typed(boxes)
    on = RelationConfig(reach_over_unlikely=True)
    got = {(r.subject, r.object, r.type): r.probability
           for r in compute_relations(boxes, on, relation_prior=pri) if r.type == "support"}
    assert (2, 0, "support") in got and (1, 0, "support") in got and not (2, 1, "support") in got
    assert 0.05 <= got[2, 0, "support"] <= on.reach_weight
    off = compute_relations(boxes, RelationConfig(), relation_prior=pri)  # the default: off
    assert (2, 1) in {(r.subject, r.object) for r in off if r.type == "support"}


def test_reach_does_not_replace_a_supporter_the_priors_favour():
    from holoscene.scenegraph.priors import default_priors
    from holoscene.scenegraph.relations import category_prior

    # A mouse on a desk, a counter of the same height 0.1 m away: the desk under it stays its supporter.
    desk = Box3D((0.0, 0.0, 0.38), (1.2, 0.7, 0.76))
    counter = Box3D((1.2, 0.0, 0.38), (1.0, 0.6, 0.76))
    mouse = Box3D((0.55, 0.0, 0.78), (0.06, 0.11, 0.04))
    rels = compute_relations([desk, counter, mouse], RelationConfig(reach_over_unlikely=True),
                             relation_prior=category_prior(["desk", "counter", "mouse"], default_priors()))
    got = {(r.subject, r.object, r.type) for r in rels}
    assert (2, 0, "support") in got and (2, 1, "support") not in got


def test_contents_poking_out_do_not_lower_their_containers_top():
    from holoscene.scenegraph.priors import default_priors
    from holoscene.scenegraph.relations import category_prior

    # A shelf fitted 0.2 m too low (top 1.77); books on its upper board (bottom 1.55) reach 3 cm above that top.
    # Two lie within the shelf's footprint (contents); one straddles its side, less than half of it inside,
    # and reads as resting on the shelf's top. Its bottom is a board, not the shelf's top: the second support
    # pass must not bring the top down to it, which would put the upper books "on" the shelf instead of in it.
    shelf = Box3D((0.0, 0.0, 0.885), (0.9, 0.35, 1.77))
    upper = [Box3D((x, 0.0, 1.675), (0.04, 0.22, 0.25)) for x in (-0.2, 0.0)]
    poking = Box3D((0.46, 0.0, 1.685), (0.14, 0.22, 0.25))
    boxes = [shelf, *upper, poking]
    pri = category_prior(["shelf", "book", "book", "book"], default_priors())
    want = {(1, 0, "parent"), (2, 0, "parent"), (1, 0, "support"), (2, 0, "support"), (3, 0, "support")}
    rels = compute_relations(boxes, RelationConfig(tops_skip_contents=True), relation_prior=pri)
    assert want <= {(r.subject, r.object, r.type) for r in rels}
    # The default (off): the shelf's top comes down to the poking book and the upper books are only on it.
    got = _typed(boxes, pri)
    assert (1, 0, "support") in got and (1, 0, "parent") not in got and (2, 0, "parent") not in got


def _adjacent(rels, names):
    return {frozenset((names[r.subject], names[r.object])) for r in rels if r.type == "adjacency"}


def test_a_same_category_box_mostly_inside_another_is_not_its_neighbour():
    # One chair fitted twice (a second box 5 cm off inside the first) beside a table 0.3 m away, and a third
    # chair pushed under the table (other categories may interpenetrate: a chair under a table does).
    chair = Box3D((0.0, 0.0, 0.45), (0.5, 0.5, 0.9))
    twin = Box3D((0.05, 0.0, 0.45), (0.45, 0.45, 0.85))
    table = Box3D((1.35, 0.0, 0.37), (1.6, 0.9, 0.74))
    tucked = Box3D((1.35, 0.3, 0.45), (0.45, 0.45, 0.9))
    boxes, cats = [chair, twin, table, tucked], ["chair", "chair", "table", "chair"]
    names = ["chair", "twin", "table", "tucked"]
    off = _adjacent(compute_relations(boxes, RelationConfig(), categories=cats), names)
    assert frozenset(("chair", "twin")) in off  # the default: the twin is the nearest
    on = _adjacent(compute_relations(boxes, RelationConfig(adjacency_overlap=0.3), categories=cats), names)
    assert frozenset(("chair", "twin")) not in on
    assert frozenset(("chair", "table")) in on and frozenset(("twin", "table")) in on
    assert frozenset(("tucked", "table")) in on
    # Without categories the option cannot tell a twin and stays off.
    assert _adjacent(compute_relations(boxes, RelationConfig(adjacency_overlap=0.3)), names) == off


def test_adjacency_after_map_is_among_the_objects_map_kept():
    from holoscene.scenegraph.assemble import parse_objects
    from holoscene.scenegraph.extraction import ExtractedObject
    from holoscene.scenegraph.priors import default_priors

    # An office: a chair, a desk 0.3 m from it, a cabinet against the desk's far end, and a one-frame
    # "toilet" (score 0.1) touching the chair that MAP drops as a fake. Computed before MAP (main before
    # adjacency_after_map) the chair's nearest is the toilet, and that pair goes with it: the chair is left
    # without a neighbour.
    def ob(cat, box, score=0.9):
        return ExtractedObject(cat, box, score, None, [0])

    objs = [ob("chair", Box3D((0.0, 0.0, 0.45), (0.5, 0.5, 0.9))),
            ob("desk", Box3D((-1.25, 0.0, 0.375), (1.4, 0.7, 0.75))),
            ob("cabinet", Box3D((-2.4, 0.0, 0.45), (0.9, 0.45, 0.9))),
            ob("toilet", Box3D((0.45, 0.0, 0.4), (0.4, 0.65, 0.8)), score=0.1)]
    pri = default_priors()

    def pairs(cfg):
        p = parse_objects(objs, pri, True, cfg, scene_type="office")
        assert [o.category for o in p.objects] == ["chair", "desk", "cabinet"]  # the toilet is dropped
        return _adjacent(p.relations, [o.category for o in p.objects])

    assert pairs(RelationConfig(adjacency_after_map=False)) == {frozenset(("desk", "cabinet"))}
    assert pairs(RelationConfig()) == {frozenset(("desk", "cabinet")), frozenset(("chair", "desk"))}  # default on
    # Without MAP every object stays and the option changes nothing.
    nomap = parse_objects(objs, pri, False, RelationConfig(adjacency_after_map=True), scene_type="office")
    assert frozenset(("chair", "toilet")) in _adjacent(nomap.relations, [o.category for o in nomap.objects])
