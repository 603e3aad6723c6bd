"""``holoscene learn-context SCENES... --out model.json``: learn the context model (potentials + tree) from
labelled scenes (labelled-scenes JSON files, simulated street or indoor directories: their scenes are pooled);
the config used is written beside."""
from __future__ import annotations

from pathlib import Path

from ..io.atomic import atomic_files
from ._options import ConfigOptions


def register(sub) -> None:
    from ..context.model import ContextConfig

    p = sub.add_parser("learn-context", help="learn the context model from labelled scenes",
                       description=__doc__.splitlines()[0].replace("``", ""))
    p.add_argument("scenes", metavar="SCENES", nargs="+",
                   help="labelled-scenes JSON, street sequence directory (labels/) or indoor sequence directory "
                        "(gt/boxes2d/); several are pooled")
    p.add_argument("--out", required=True, metavar="MODEL.json", help="model file (MODEL.config.yaml beside it)")
    opts = ConfigOptions(p, ContextConfig, "learn-context")
    opts.add("--structure", "structure", "tree structure")
    opts.add("--particles", "particles", "L: particles per belief")
    opts.add("--votes", "votes", "k: votes per particle")
    opts.add("--seed", "seed", "seed of the particle sampling")
    p.set_defaults(func=run, options=opts)


def run(args) -> int:
    from ..context import read_scenes_or_street
    from ..context.model import ContextModel

    cfg = args.options.config(args)
    scenes = [s for src in args.scenes for s in read_scenes_or_street(src)]
    model = ContextModel.fit(scenes, cfg)
    out = Path(args.out)
    with atomic_files(out, out.with_name(out.stem + ".config.yaml")) as (model_tmp, cfg_tmp):  # both or neither
        model.save(model_tmp)
        cfg.dump(cfg_tmp)
    print(f"learn-context: {len(scenes)} scenes, classes {', '.join(model.classes)} -> {out}")
    for k, level in enumerate(model.tree.levels):
        print(f"  level {k}: " + "  ".join("(" + ", ".join(n) + ")" for n in level))
    return 0
