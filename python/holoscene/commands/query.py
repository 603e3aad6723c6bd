"""``holoscene query GRAPH.json "the mouse on the desk in the conference room" [--json]``: the objects of a scene
graph that a query names, with their 3D positions (navigation goals), or the nearest misses."""
from __future__ import annotations

import json
import sys


def register(sub) -> None:
    p = sub.add_parser("query", help="find objects in a scene graph by a phrase ('the mouse on the desk')",
                       description="Parses an object + relation chain (+ room) with the scene-graph relation words "
                                   "and prints the matching objects with their 3D positions, or 'not found' with "
                                   "the nearest misses (exit status 1).")
    p.add_argument("graph", help="scene graph JSON (holoscene.scene_graph, e.g. a simulated gt_graph.json)")
    p.add_argument("text", help="the query, e.g. \"the red cup on the table in the kitchen\"")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument("--max-misses", type=int, default=3, help="nearest misses listed when nothing matches")
    p.set_defaults(func=run)


def _line(m, query, graph) -> str:
    o = m.object
    if not hasattr(o, "category"):  # a room
        where = "at ({:.2f}, {:.2f}, {:.2f}) m".format(*o.box.center) if o.box is not None else "(no extent)"
        return f"  {o.id} {o.scene_type} {where}"
    x, y, z = o.box.center
    room = f" in {o.room} ({m.room_scene_type})" if o.room else ""
    chain = "".join(f"; {link.word} {graph.objects[y].category} {y}" for link, y in zip(query.links, m.chain))
    fails = f": {'; '.join(m.failed)}" if m.failed else ""
    return f"  {o.id} {o.category} at ({x:.2f}, {y:.2f}, {z:.2f}) m{room}{chain}{fails}"


def run(args) -> int:
    from ..scenegraph.query import query_graph
    from ..scenegraph.serialization import read_scene_graph

    if args.max_misses < 0:
        raise ValueError(f"--max-misses: must be >= 0, got {args.max_misses}")
    graph = read_scene_graph(args.graph)
    res = query_graph(graph, args.text, args.max_misses)
    if args.json:
        json.dump(res.to_dict(), sys.stdout, indent=1)
        print()
    else:
        print(res.message)
        for m in res.matches or res.nearest_misses:
            print(_line(m, res.query, graph))
    return 0 if res.found else 1
