"""Fuzz harness: scene-graph JSON (scenegraph.read_scene_graph / SceneGraph.from_json)."""
import sys

import numpy as np  # noqa: F401

from _common import feed_file, floats, main, rejected, scratch  # noqa: F401

from holoscene.scenegraph import SceneGraph
from holoscene.scenegraph.serialization import read_scene_graph


def test_one_input(data: bytes) -> None:
    g = feed_file(data, "g.json", read_scene_graph)
    if g is not None:  # a graph that was read validates and round-trips
        g.validate()
        assert SceneGraph.from_json(g.to_json()).to_dict() == g.to_dict()
        g.to_networkx() if hasattr(g, "to_networkx") else None


if __name__ == "__main__":
    main(test_one_input)
