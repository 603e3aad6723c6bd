"""Scene graph data model: JSON round trip, validation errors, networkx conversion."""
import json

import numpy as np
import pytest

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
