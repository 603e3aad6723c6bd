"""Scene graph data model: JSON round trip, validation errors, networkx conversion."""
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import holoscene.scenegraph as sg
from holoscene.scenegraph import (Box3D, ObjectNode, Relation, RoomNode, SceneGraph, relation_type_of)


def office_graph() -> SceneGraph:
    g = SceneGraph(attributes={"source": "test"})
    g.add_room(RoomNode("room_0", "office", box=Box3D((2, 2, 1.4), (4, 4, 2.8))))
    g.add_room(RoomNode("room_1", "conference_room"))
    g.add_object(ObjectNode("desk_0", "desk", Box3D((1, 1, 0.375), (1.4, 0.7, 0.75), 0.3), room="room_0",
                            color=(120, 80, 40), attributes={"tag_id": 3}))
    g.add_object(ObjectNode("cup_0", "cup", Box3D((1.1, 0.9, 0.8), (0.08, 0.08, 0.1)), room="room_0",
                            color=(250, 250, 250), score=0.8))
    g.add_object(ObjectNode("chair_0", "chair", Box3D((1.0, 1.6, 0.45), (0.5, 0.5, 0.9)), room="room_0"))
    g.add_relation(Relation("cup_0", "desk_0", "support", "on"))
    g.add_relation(Relation("chair_0", "desk_0", "adjacency", "next to", score=0.9, attributes={"nearest": True}))
    g.add_relation(Relation("room_0", "room_1", "adjacency", "beside"))
    return g


def test_round_trip_json_and_file(tmp_path):
    g = office_graph()
    doc = json.loads(g.to_json())
    assert doc["format"] == "holoscene.scene_graph" and doc["version"] == 1
    g2 = SceneGraph.from_json(g.to_json())
    assert g2 == g
    assert g2.objects["desk_0"].box.yaw == pytest.approx(0.3)
    assert g2.objects["desk_0"].color == (120, 80, 40)
    assert g2.supporter_of("cup_0") == "desk_0"
    p = tmp_path / "g.json"
    g.save(p)
    assert SceneGraph.load(p) == g
    assert not [f for f in tmp_path.iterdir() if f.name.endswith(".tmp")]


def test_box_geometry():
    b = Box3D((1, 2, 0.5), (2, 1, 1), np.pi / 2)
    assert b.bottom == pytest.approx(0.0) and b.top == pytest.approx(1.0)
    fp = b.footprint()
    # Rotated by 90 degrees: x extent becomes 1, y extent 2.
    assert fp[:, 0].max() - fp[:, 0].min() == pytest.approx(1.0)
    assert fp[:, 1].max() - fp[:, 1].min() == pytest.approx(2.0)
    assert b.corners().shape == (8, 3)


def test_relation_words():
    assert relation_type_of("on") == "support"
    assert relation_type_of("inside") == "parent"
    assert relation_type_of("beside") == "adjacency"
    with pytest.raises(ValueError, match="unknown"):
        relation_type_of("flies over the moon")


@pytest.mark.parametrize("mutate,match", [
    (lambda d: d.update(format="other"), "format"),
    (lambda d: d.update(version=99), "version"),
    (lambda d: d["objects"].append(dict(d["objects"][0])), "duplicate node id"),
    (lambda d: d["objects"][0].update(room="room_9"), "room"),
    (lambda d: d["objects"][0]["box"].update(size=[1, -1, 1]), "positive"),
    (lambda d: d["objects"][0]["box"].update(center=[1, 2]), "center"),
    (lambda d: d["objects"][0].update(color=[300, 0, 0]), "color"),
    (lambda d: d["objects"][1].update(score=1.5), "score"),
    (lambda d: d["rooms"][0].update(scene_type="garage"), "scene_type"),
    (lambda d: d["relations"][0].update(type="likes"), "type"),
    (lambda d: d["relations"][0].update(specific="beside"), "adjacency word"),
    (lambda d: d["relations"][0].update(target="ghost"), "not a node"),
    (lambda d: d["relations"][0].update(target="cup_0"), "same"),
    (lambda d: d["relations"].append({"source": "desk_0", "target": "cup_0", "type": "support"}), "contradicts"),
    (lambda d: d["relations"].append({"source": "cup_0", "target": "room_0", "type": "adjacency"}), "two objects"),
    (lambda d: d["relations"].append({"source": "cup_0", "target": "desk_0", "type": "support"}), "duplicate"),
    (lambda d: d["objects"].__delitem__(0), "not a node"),
    (lambda d: d.update(objects={}), "list"),
])
def test_validation_errors(mutate, match):
    doc = office_graph().to_dict()
    mutate(doc)
    with pytest.raises(ValueError, match=match):
        SceneGraph.from_dict(doc)


def test_support_cycle_rejected():
    g = office_graph()
    g.add_object(ObjectNode("book_0", "book", Box3D((1, 1, 0.8), (0.2, 0.15, 0.03)), room="room_0"))
    g.add_relation(Relation("desk_0", "chair_0", "support"))
    g.relations.append(Relation("chair_0", "cup_0", "support"))  # bypasses add_relation checks
    with pytest.raises(ValueError, match="cycle"):
        g.validate()


def test_invalid_json_and_missing_file(tmp_path):
    with pytest.raises(ValueError, match="JSON"):
        SceneGraph.from_json("{not json")
    with pytest.raises(OSError):
        SceneGraph.load(tmp_path / "missing.json")


def test_to_networkx():
    nx = pytest.importorskip("networkx")
    G = office_graph().to_networkx()
    assert isinstance(G, nx.MultiDiGraph)
    assert G.nodes["room_0"]["kind"] == "room" and G.nodes["cup_0"]["category"] == "cup"
    assert G.has_edge("cup_0", "desk_0", key="support")
    assert G.edges["cup_0", "desk_0", "support"]["specific"] == "on"
    assert G.number_of_nodes() == 5 and G.number_of_edges() == 3


@pytest.mark.parametrize("mutate,message", [
    (lambda d: d.update(version=2), "version: 2 is not supported (this reader reads version 1)"),
    (lambda d: d.update(version=True), "version: True is not supported (this reader reads version 1)"),
    (lambda d: d.pop("version"), "version: None is not supported (this reader reads version 1)"),
    (lambda d: d.update(format="x"), "format: expected 'holoscene.scene_graph', got 'x'"),
    (lambda d: d["objects"][2]["box"].update(size=[1, 1]), "objects[2].box.size: expected 3 numbers, got 2"),
    (lambda d: d["objects"][1]["box"].update(center="up"), "objects[1].box.center: expected 3 numbers, got 'up'"),
    (lambda d: d["objects"][0]["box"].update(yaw=None), "objects[0].box.yaw: expected a number, got None"),
    (lambda d: d["objects"][0]["box"].pop("size"), "objects[0].box: missing ['size']"),
    (lambda d: d["objects"][1].pop("category"), "objects[1]: missing ['category']"),
    (lambda d: d["objects"][1].update(score=2), "objects[1].score: expected a number in [0, 1], got 2.0"),
    (lambda d: d["objects"][0].update(room="room_9"), "objects[0].room: 'room_9' is not a room of the graph"),
    (lambda d: d["objects"].append(dict(d["objects"][0])), "objects[3].id: duplicate node id 'desk_0'"),
    (lambda d: d["rooms"][0]["box"].update(size=[4, 4, 0]), "rooms[0].box.size: must be positive, got [4.0, 4.0, 0.0]"),
    (lambda d: d["rooms"][1].update(attributes=[1]), "rooms[1].attributes: expected a dict with string keys, got list"),
    (lambda d: d.update(attributes="x"), "attributes: expected a dict with string keys, got str"),
    (lambda d: d["relations"][1].update(target="ghost"), "relations[1].target: 'ghost' is not a node"),
    (lambda d: d["relations"][0].update(target="cup_0"), "relations[0].target: 'cup_0' is the same as the source"),
    (lambda d: d["relations"].append(7), "relations[3]: expected a JSON object, got 7"),
    (lambda d: d["relations"].append({"source": "desk_0", "target": "cup_0", "type": "support"}),
     "relations[3]: support 'desk_0'->'cup_0' contradicts the existing 'cup_0'->'desk_0'"),
])
def test_error_names_the_key_path(mutate, message):
    doc = office_graph().to_dict()
    mutate(doc)
    with pytest.raises(ValueError) as info:
        sg.graph_from_dict(doc)
    assert str(info.value) == message


def test_version_is_checked_before_the_records():
    doc = office_graph().to_dict()
    doc["version"] = 2
    doc["objects"][0]["box"] = "broken"
    with pytest.raises(ValueError, match=r"^version: 2 is not supported"):
        SceneGraph.from_json(json.dumps(doc))


def test_support_cycle_error_names_relations():
    doc = office_graph().to_dict()
    doc["relations"] += [{"source": "desk_0", "target": "chair_0", "type": "support"},
                         {"source": "chair_0", "target": "cup_0", "type": "support"}]
    with pytest.raises(ValueError, match=r"^relations: support relations form a cycle: "):
        sg.graph_from_dict(doc)


def test_direct_construction_errors_name_the_record_and_field():
    with pytest.raises(ValueError, match=r"^object 'a': box\.size: must be positive"):
        ObjectNode("a", "cup", ((0, 0, 0), (1, -1, 1)))
    with pytest.raises(ValueError, match=r"^object 'a': box: missing \['size'\]"):
        ObjectNode("a", "cup", {"center": [0, 0, 0]})
    with pytest.raises(ValueError, match=r"^box\.center: expected 3 numbers, got 2$"):
        Box3D((0, 0), (1, 1, 1))
    assert ObjectNode("a", "cup", {"center": [0, 0, 0], "size": [1, 2, 3]}).box == Box3D((0, 0, 0), (1, 2, 3))


def test_functions_and_methods_are_one_conversion(tmp_path):
    g = office_graph()
    assert sg.graph_to_dict(g) == g.to_dict() and sg.graph_to_json(g) == g.to_json()
    assert sg.graph_from_json(g.to_json()) == g and sg.graph_from_dict(g.to_dict()) == g
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    sg.write_scene_graph(a, g)
    g.save(b)
    assert a.read_bytes() == b.read_bytes() == g.to_json().encode()
    assert sg.read_scene_graph(a) == g


def test_write_validates_first_and_keeps_the_old_file(tmp_path):
    p = tmp_path / "g.json"
    sg.write_scene_graph(p, office_graph())
    before = p.read_bytes()
    bad = office_graph()
    bad.relations.append(Relation("desk_0", "cup_0", "support"))  # bypasses add_relation checks
    with pytest.raises(ValueError, match="contradicts"):
        sg.write_scene_graph(p, bad)
    assert p.read_bytes() == before
    assert sorted(f.name for f in tmp_path.iterdir()) == ["g.json"]


def test_networkx_round_trip():
    pytest.importorskip("networkx")
    g = office_graph()
    G = sg.to_networkx(g)
    assert G.nodes["room_0"]["size"] == (4.0, 4.0, 2.8) and G.nodes["room_1"]["center"] is None
    g2 = sg.from_networkx(G)
    assert list(g2.rooms.values()) == list(g.rooms.values())
    assert list(g2.objects.values()) == list(g.objects.values())
    assert g2.attributes == g.attributes
    key = lambda r: (r.source, r.target, r.type)  # noqa: E731
    assert sorted(g2.relations, key=key) == sorted(g.relations, key=key)
    G.add_node("stray")
    with pytest.raises(ValueError, match="'stray': kind"):
        sg.from_networkx(G)


def test_package_exports():
    old = {"FORMAT", "VERSION", "RELATION_TYPES", "RELATION_WORDS", "SCENE_TYPES", "relation_type_of", "Box3D",
           "ObjectNode", "RoomNode", "Relation", "SceneGraph"}
    assert old <= set(sg.__all__) and all(hasattr(sg, n) for n in sg.__all__)
    assert sg.SCENE_TYPES == ("bedroom", "living_room", "kitchen", "office", "bathroom", "dining_room",
                              "conference_room")


def test_sim_grammar_uses_the_model_scene_types():
    """The scene-graph model owns SCENE_TYPES; the simulator's grammar has a production for each of them."""
    from holoscene.sim.indoor import grammar
    assert grammar.SCENE_TYPES is sg.SCENE_TYPES
    assert set(grammar.SCENE_GRAMMAR) == set(sg.SCENE_TYPES)


def test_import_does_not_load_networkx():
    code = "import sys, holoscene.scenegraph; print('networkx' in sys.modules)"
    env = dict(os.environ, PYTHONPATH=str(Path(sg.__file__).parents[2]))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    assert out.stdout.strip() == "False"
