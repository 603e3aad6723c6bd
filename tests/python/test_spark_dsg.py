"""Scene graph -> Spark-DSG: the file opens with spark_dsg.DynamicSceneGraph.load with the right layers, node and
edge counts and attributes; holoscene convert --to spark-dsg / --from spark-dsg round trip; a graph holoscene
did not write (Hydra-style, no holoscene metadata) imports."""
import numpy as np
import pytest

sd = pytest.importorskip("spark_dsg", reason="Spark-DSG export needs spark-dsg (pip install spark-dsg)")

from holoscene.cli import main  # noqa: E402
from holoscene.scenegraph import read_scene_graph  # noqa: E402
from holoscene.scenegraph.spark_dsg import from_spark_dsg, read_spark_dsg  # noqa: E402


@pytest.fixture(scope="module", params=[3, 11])
def gt_graph(request, tmp_path_factory):
    d = tmp_path_factory.mktemp(f"indoor{request.param}")
    assert main(["sim", "indoor", "--out", str(d / "seq"), "--frames", "2", "--seed", str(request.param),
                 "--no-progress"]) == 0
    return d / "seq" / "gt_graph.json"


def test_export_loads_in_spark_dsg_with_the_right_counts(tmp_path, gt_graph):
    g = read_scene_graph(gt_graph)
    out = tmp_path / "g.json"
    assert main(["convert", str(gt_graph), "--to", "spark-dsg", "--out", str(out)]) == 0
    G = sd.DynamicSceneGraph.load(str(out))
    objects, rooms = G.get_layer(sd.DsgLayers.OBJECTS), G.get_layer(sd.DsgLayers.ROOMS)
    assert objects.num_nodes() == len(g.objects) and rooms.num_nodes() == len(g.rooms)
    pairs = {frozenset((r.source, r.target)) for r in g.relations}
    object_pairs = {p for p in pairs if all(n in g.objects for n in p)}
    membership = {frozenset((o.id, o.room)) for o in g.objects.values() if o.room is not None}
    assert objects.num_edges() == len(object_pairs) > 0
    assert rooms.num_edges() == len({p for p in pairs if all(n in g.rooms for n in p)})
    assert G.num_edges() == len(pairs | membership)  # a relation to a room shares its room--object edge
    by_id = {n.attributes.metadata.get()["holoscene"]["id"]: n for n in objects.nodes}
    room_ids = {n.id.value: n.attributes.metadata.get()["holoscene"]["id"] for n in rooms.nodes}
    for o in g.objects.values():
        n = by_id[o.id]
        a = n.attributes
        assert a.name == o.category
        assert np.allclose(a.position, o.box.center)
        assert np.allclose(a.bounding_box.dimensions, o.box.size, atol=1e-6)
        assert np.allclose(a.bounding_box.world_P_center, o.box.center, atol=1e-5)
        if o.color is not None:
            assert tuple(int(c) for c in np.asarray(a.color)[:3]) == o.color
        assert room_ids[n.get_parent()] == o.room
    seen = []
    for e in list(objects.edges) + list(rooms.edges) + list(G.interlayer_edges):
        seen += e.info.metadata.get().get("relations", [])
    assert sorted((r["source"], r["target"], r["type"]) for r in seen) == \
        sorted((r.source, r.target, r.type) for r in g.relations)


def test_round_trip_back_to_holoscene(tmp_path, gt_graph):
    g = read_scene_graph(gt_graph)
    assert main(["convert", str(gt_graph), "--to", "spark-dsg", "--out", str(tmp_path / "g.json")]) == 0
    assert main(["convert", str(tmp_path / "g.json"), "--from", "spark-dsg", "--out", str(tmp_path / "back.json")]) == 0
    assert read_scene_graph(tmp_path / "back.json").to_dict() == g.to_dict()
    assert from_spark_dsg(g.to_spark_dsg()).to_dict() == g.to_dict()


def test_import_of_a_graph_without_holoscene_metadata(tmp_path):
    G = sd.DynamicSceneGraph()
    r = sd.RoomNodeAttributes()
    r.position, r.name = np.array([2.0, 2.0, 1.0]), "kitchen"
    G.add_node(sd.DsgLayers.ROOMS, sd.NodeSymbol("R", 0), r)
    for k, (pos, name) in enumerate([((1, 1, 0.4), "table"), ((1.2, 1, 0.9), "cup")]):
        a = sd.ObjectNodeAttributes()
        a.position = np.array(pos, float)
        a.bounding_box = sd.BoundingBox(np.array([0.5, 0.5, 0.2], np.float32), np.array(pos, np.float32), 0.3)
        a.name = name
        G.add_node(sd.DsgLayers.OBJECTS, sd.NodeSymbol("O", k), a)
        G.insert_edge(sd.NodeSymbol("R", 0), sd.NodeSymbol("O", k))
    G.insert_edge(sd.NodeSymbol("O", 0), sd.NodeSymbol("O", 1))
    G.save(str(tmp_path / "hydra.json"), include_mesh=False)
    g = read_spark_dsg(tmp_path / "hydra.json")
    assert [r.scene_type for r in g.rooms.values()] == ["kitchen"]
    assert sorted(o.category for o in g.objects.values()) == ["cup", "table"]
    table = next(o for o in g.objects.values() if o.category == "table")
    assert table.room == "R0" and table.box.yaw == pytest.approx(0.3, abs=1e-6)
    assert [(r.type, r.specific) for r in g.relations] == [("adjacency", "near")]


def test_errors(tmp_path):
    (tmp_path / "x.json").write_text("{}")
    assert main(["convert", str(tmp_path / "x.json"), "--from", "spark-dsg", "--out", str(tmp_path / "y.json")]) == 2
    assert main(["convert", str(tmp_path / "missing.json"), "--to", "spark-dsg", "--out", str(tmp_path / "y")]) == 2
