"""Scene-graph queries: the parser on several phrasings, resolution on hand-made and simulated GT graphs, CLI."""
from __future__ import annotations

import json

import pytest

from holoscene.cli import main
from holoscene.scenegraph import Box3D, ObjectNode, Relation, RoomNode, SceneGraph
from holoscene.scenegraph.query import parse_query, query_graph, resolve_query


def parsed(text, **kw):
    q = parse_query(text, **kw)
    return ([(t.category, t.attributes) for t in q.terms], [(l.word, l.type, l.reversed) for l in q.links], q.room)


def test_parser_phrasings():
    assert parsed("mouse on desk") == ([("mouse", {}), ("desk", {})], [("on", "support", False)], None)
    assert parsed("the mouse on the desk in the conference room") == (
        [("mouse", {}), ("desk", {})], [("on", "support", False)], "conference_room")
    assert parsed("The red cup on the table in the kitchen.") == (
        [("cup", {"color": "red"}), ("table", {})], [("on", "support", False)], "kitchen")
    assert parsed("chair next to the bed") == ([("chair", {}), ("bed", {})], [("next to", "adjacency", False)], None)
    assert parsed("Where is the small grey laptop on top of the desk?") == (
        [("laptop", {"size": "small", "color": "grey"}), ("desk", {})], [("on top of", "support", False)], None)
    assert parsed("go to the books inside the shelf in the living room") == (
        [("book", {}), ("shelf", {})], [("inside", "parent", False)], "living_room")
    assert parsed("the couch in the meeting room")[0] == [("sofa", {})]  # synonym; room alias
    assert parsed("all the mice on my desk")[0] == [("mouse", {}), ("desk", {})]  # irregular plural
    assert parsed("phone on the book on the desk") == (
        [("phone", {}), ("book", {}), ("desk", {})], [("on", "support", False), ("on", "support", False)], None)
    assert parsed("cup under the lamp")[1] == [("under", "support", True)]
    assert parsed("the cup in room_3", room_ids=["room_3"])[2] == "room_3"
    assert parsed("the widget on the desk", categories=["widget"])[0][0] == ("widget", {})


@pytest.mark.parametrize("text, message", [
    ("the blorp on the desk", "unknown word 'blorp'"),
    ("mouse desk", "expected a relation word between 'mouse' and 'desk'"),
    ("mouse on", "ends without the object"),
    ("on the desk", "must follow an object"),
    ("the red", "names no object"),
    ("mouse on the red", "ends without the object"),
    ("mouse on the kitchen", "a room follows 'in' or 'at'"),
    ("  ", "non-empty"),
    ("in the kitchen", "must follow an object"),
    ("the red kitchen", "without attributes"),
])
def test_parser_errors_are_clear(text, message):
    with pytest.raises(ValueError, match=message):
        parse_query(text)


def office_graph() -> SceneGraph:
    g = SceneGraph()
    g.add_room(RoomNode("room_0", "office"))
    g.add_room(RoomNode("room_1", "conference_room"))
    add = lambda i, c, xyz, room, color=None: g.add_object(ObjectNode(i, c, Box3D(xyz, (0.1, 0.1, 0.1)), room, color))
    add("desk_a", "desk", (1, 1, 0.4), "room_0")
    add("desk_b", "desk", (5, 1, 0.4), "room_1")
    add("mouse_a", "mouse", (1, 1.2, 0.77), "room_0", (20, 20, 20))
    add("mouse_b", "mouse", (5, 1.2, 0.77), "room_1", (240, 240, 240))
    add("mouse_c", "mouse", (6, 2, 0.0), "room_1")  # on the floor
    add("cup_a", "cup", (1.3, 1.0, 0.8), "room_0", (200, 40, 40))
    add("chair_a", "chair", (1.0, 0.5, 0.45), "room_0")
    g.add_relation(Relation("mouse_a", "desk_a", "support"))
    g.add_relation(Relation("mouse_b", "desk_b", "support"))
    g.add_relation(Relation("cup_a", "desk_a", "support"))
    g.add_relation(Relation("desk_a", "chair_a", "adjacency", "next to"))
    return g


def test_resolution_on_a_hand_made_graph():
    g = office_graph()
    r = query_graph(g, "the mouse on the desk in the conference room")
    assert [m.object.id for m in r.matches] == ["mouse_b"] and r.matches[0].chain == ["desk_b"]
    assert r.matches[0].to_dict()["position"] == [5.0, 1.2, 0.77]
    assert sorted(m.object.id for m in query_graph(g, "mouse on desk").matches) == ["mouse_a", "mouse_b"]
    assert [m.object.id for m in query_graph(g, "white mouse on a desk").matches] == ["mouse_b"]
    assert [m.object.id for m in query_graph(g, "chair next to the desk").matches] == ["chair_a"]  # either way
    assert [m.object.id for m in query_graph(g, "the red cup on the desk in the office").matches] == ["cup_a"]
    miss = query_graph(g, "the blue cup on the desk in the conference room")
    assert not miss.found and "not found" in miss.message
    assert [m.object.id for m in miss.nearest_misses] == ["cup_a"]
    assert any("color is red" in f for f in miss.nearest_misses[0].failed)
    assert any("not in a conference_room" in f for f in miss.nearest_misses[0].failed)
    none = query_graph(g, "the bed in the office")
    assert not none.found and none.nearest_misses == [] and "no bed in the graph" in none.message
    room = query_graph(g, "go to the conference room")
    assert [m.object.id for m in room.matches] == ["room_1"] and room.matches[0].to_dict()["kind"] == "room"
    nowhere = query_graph(g, "the kitchen")
    assert not nowhere.found and "no room 'kitchen'" in nowhere.message and "room_0 (office)" in nowhere.message
    floor = query_graph(g, "mouse on the desk in the conference room", max_misses=3)
    assert [m.object.id for m in floor.matches] == ["mouse_b"]
    floor_miss = resolve_query(g, parse_query("mouse next to the chair"))
    assert not floor_miss.found and len(floor_miss.nearest_misses) == 3


def test_query_on_a_simulated_gt_graph_against_its_edges():
    from holoscene.sim.indoor import build_world

    g = build_world(["office", "conference_room", "kitchen"], 21).to_scene_graph()
    cat = lambda i: g.objects[i].category
    support = [(r.source, r.target) for r in g.relations if r.type == "support"]
    assert support
    for text_pair in sorted({(cat(a), cat(b)) for a, b in support})[:8]:
        small, big = text_pair
        res = query_graph(g, f"the {small.replace('_', ' ')} on the {big.replace('_', ' ')}")
        want = sorted({a for a, b in support if cat(a) == small and cat(b) == big})
        assert sorted(m.object.id for m in res.matches) == want
        for room in g.rooms.values():
            res = query_graph(g, f"{small} on {big} in the {room.scene_type.replace('_', ' ')}")
            want_room = sorted(a for a in want if g.objects[a].room == room.id)
            assert sorted(m.object.id for m in res.matches) == want_room


def test_query_cli(tmp_path, capsys):
    path = tmp_path / "g.json"
    office_graph().save(path)
    assert main(["query", str(path), "the mouse on the desk in the conference room"]) == 0
    out = capsys.readouterr().out
    assert "mouse_b mouse at (5.00, 1.20, 0.77)" in out and "on desk desk_b" in out
    assert main(["query", str(path), "mouse on the desk", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["found"] and sorted(m["id"] for m in doc["matches"]) == ["mouse_a", "mouse_b"]
    assert doc["parsed"]["relations"] == [{"word": "on", "type": "support", "reversed": False}]
    assert main(["query", str(path), "the cup on the desk in the kitchen"]) == 1
    out = capsys.readouterr().out
    assert out.startswith("not found") and "cup_a" in out
    assert main(["query", str(path), "go to the office"]) == 0
    assert "room_0 office (no extent)" in capsys.readouterr().out
    assert main(["query", str(path), "the flurb"]) == 2
    assert "unknown word 'flurb'" in capsys.readouterr().err
    assert main(["query", str(tmp_path / "missing.json"), "cup"]) == 2
