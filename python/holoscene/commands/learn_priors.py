"""``holoscene learn-priors SCENES... --out priors.json``: S-AOG scene priors (eq. 7 normalised counts) from
labelled scenes, scene graphs and/or simulator worlds."""
from __future__ import annotations

import argparse

from ._options import ConfigOptions


def _seed_range(text: str) -> tuple[int, int]:
    try:
        a, b = text.split(":")
        return int(a), int(b)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected FIRST:END (end exclusive), got {text!r}") from None


def register(sub) -> None:
    from ..pipelines.learn_priors import LearnPriorsConfig

    p = sub.add_parser("learn-priors", help="learn S-AOG scene priors from labelled scenes",
                       description="Counts the Or-node branches (scene types, object counts, attributes, relations "
                                   "per scene type) of labelled scenes into priors.json (docs/labelled_scenes.md); "
                                   "writes the config used beside it.")
    p.add_argument("scenes", nargs="*", help="labelled-scenes JSON, scene-graph JSON (one scene per room) or a "
                                             "simulated sequence directory (its gt_graph.json)")
    p.add_argument("--out", required=True, metavar="priors.json", help="priors file to write")
    p.add_argument("--write-scenes", metavar="scenes.json", default=None,
                   help="also write the labelled scenes that were counted")
    p.add_argument("--visual-genome", action="append", default=[], metavar="DIR",
                   help="a directory in Visual Genome's layout (objects.json, relationships.json, optional "
                        "attributes.json and scene_types.json); repeatable")
    opts = ConfigOptions(p, LearnPriorsConfig, "learn-priors")
    opts.add("--sim-seeds", "sim_seeds", "also count the simulator worlds of these seeds", parse=_seed_range,
             metavar="FIRST:END")
    opts.add("--sim-rooms", "sim_rooms", "rooms per simulator world")
    opts.add("--smoothing", "priors.smoothing", "back-off pseudo-count alpha")
    opts.add("--unseen-probability", "priors.unseen_probability", "prior of a category never seen")
    p.set_defaults(func=run, options=opts)


def run(args) -> int:
    from ..pipelines.learn_priors import run_learn_priors

    cfg = args.options.config(args)
    priors = run_learn_priors(args.scenes, args.out, cfg, args.write_scenes, args.visual_genome)
    counts = ", ".join(f"{s} {n}" for s, n in priors.scene_counts.items())
    for d, summary in priors.source.get("visual_genome", {}).items():
        print(f"{d}: {summary['scenes']} scenes from {summary['images']} images "
              f"({summary['images_without_scene_type']} without a scene type), {summary['relations']} relations "
              f"({summary['predicates_unmapped']} predicates not in Table I)")
    print(f"{priors.n_scenes} scenes ({counts}), {len(priors.categories)} categories -> {args.out}")
    return 0
