"""``holoscene learn-context SCENES... --out model.json``: learn the context model (potentials + tree) from
labelled scenes (labelled-scenes JSON files, simulated street or indoor directories: their scenes are pooled);
the config used is written beside. ``--calibrate-with ADAS_OUT`` also fits the per-class score calibration and
(with ``refine_boxes`` / ``split_boxes``) the box model / split hypotheses to the detectors of a ``holoscene adas`` run on the training sequence
(:mod:`holoscene.pipelines.context_fit`)."""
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
    p.add_argument("--calibrate-with", metavar="ADAS_OUT", nargs="+", default=None,
                   help="output folder of `holoscene adas SEQ --no-context` for each SCENES (labelled street "
                        "sequences, same order): fit the score calibration and the box model to the pipeline's "
                        "detectors (their raw detections) on them")
    p.add_argument("--calibration-l2", type=float, default=1.0, metavar="L2",
                   help="penalty pulling each score model towards the uncalibrated rule (default: 1.0)")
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
    if args.calibrate_with is not None:
        _check_calibrate_with(args)  # before reading and fitting the scenes
    scenes = [s for src in args.scenes for s in read_scenes_or_street(src)]
    model = ContextModel.fit(scenes, cfg)
    if args.calibrate_with is not None:
        model = _fit_to_adas(model, scenes, args)
    out = Path(args.out)
    with atomic_files(out, out.with_name(out.stem + ".config.yaml")) as (model_tmp, cfg_tmp):  # both or neither
        model.save(model_tmp)
        cfg.dump(cfg_tmp)
    print(f"learn-context: {len(scenes)} scenes, classes {', '.join(model.classes)} -> {out}")
    for k, level in enumerate(model.tree.levels):
        print(f"  level {k}: " + "  ".join("(" + ", ".join(n) + ")" for n in level))
    for c, v in model.calibration.items():
        print(f"  calibration {c}: " + ", ".join(f"{x:.3f}" for x in v))
    if model.box_model is not None:
        print(f"  box model: {', '.join(model.box_model.classes) or 'no class'} (guard {model.box_guard})")
    if model.split_model is not None:
        print(f"  split hypotheses: {', '.join(sorted(model.split_model.classes)) or 'no class'}")
    if model.proposal_model is not None:
        print(f"  proposals: {', '.join(model.proposal_model.classes) or 'no class'}")
    return 0


def _fit_to_adas(model, scenes, args):
    """The model fitted to the detections of one ``holoscene adas`` run per SCENES sequence (pooled, in order:
    the scenes are those sequences' frames, so the cross-fitting halves are aligned with them)."""
    from ..pipelines.context_fit import adas_training_frames, fit_to_detector

    runs = args.calibrate_with
    frames, gts, sizes = [], [], set()
    for run, seq in zip(runs, args.scenes):
        try:
            f, g, size, _ = adas_training_frames(run, seq)
        except (OSError, ValueError) as exc:
            raise type(exc)(f"--calibrate-with: {exc}") from None
        frames += f
        gts += g
        sizes.add(size)
    if len(sizes) != 1:
        raise ValueError(f"--calibrate-with: the runs have different image sizes {sorted(sizes)}")
    return fit_to_detector(model, scenes, frames, gts, sizes.pop(), boxes=model.config.refine_boxes,
                           seed=model.config.seed, l2=args.calibration_l2, splits=model.config.split_boxes, proposals=model.config.propose)


def _check_calibrate_with(args) -> None:
    """ValueError unless --calibrate-with names one folder per SCENES, each a labelled street sequence, and
    --calibration-l2 is finite and >= 0."""
    runs = args.calibrate_with
    if len(runs) != len(args.scenes) or not all(Path(s, "labels").is_dir() for s in args.scenes):
        raise ValueError("--calibrate-with: needs one adas output folder per SCENES, each SCENES a labelled street "
                         f"sequence (got {len(runs)} folders for SCENES {', '.join(args.scenes)})")
    if not 0 <= args.calibration_l2 < float("inf"):
        raise ValueError(f"--calibration-l2: must be finite and >= 0, got {args.calibration_l2}")
