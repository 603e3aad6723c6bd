"""Fuzz harness: the scene-graph query parser and resolver (scenegraph.query.parse_query / query_graph)."""
from _common import main, rejected

from holoscene.scenegraph import SceneGraph
from holoscene.scenegraph.query import parse_query, query_graph

GRAPH = SceneGraph.from_dict({
    "format": "holoscene.scene_graph", "version": 1, "attributes": {},
    "rooms": [{"id": "r0", "scene_type": "office", "attributes": {}}],
    "objects": [{"id": "desk", "category": "desk", "room": "r0",
                 "box": {"center": [1, 1, 0.4], "size": [1.2, 0.6, 0.8], "yaw": 0.3}},
                {"id": "mug", "category": "mug", "room": "r0", "attributes": {"colour": "red"},
                 "box": {"center": [1, 1, 0.85], "size": [0.1, 0.1, 0.1]}}],
    "relations": [{"source": "mug", "target": "desk", "type": "support"}]})


def test_one_input(data: bytes) -> None:
    text = data.decode("utf-8", "replace")
    q = rejected(lambda: parse_query(text, ["desk", "mug"], ["r0"]))
    if q is not None:
        q.describe()
        q.to_dict()
    r = rejected(lambda: query_graph(GRAPH, text))
    if r is not None:
        r.to_dict()


if __name__ == "__main__":
    main(test_one_input)
