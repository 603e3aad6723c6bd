"""``holoscene train``: train the learned stages on simulated data.

* ``holoscene train vehicle-classifier DATA... --out model.yml``: the bag-of-visual-words vehicle verifier
  (:mod:`holoscene.detect.vehicle`) on crops of simulated street sequences (``holoscene sim street``); prints
  train/validation accuracy and writes the model and, beside it, ``<model stem>.config.yaml`` (the config used).
* ``holoscene train region-classifier --out model.npz [--seeds S ...]``: the scene-region classifier
  (:mod:`holoscene.detect.regions`) on street frames it renders itself (per-pixel GT from the renderer).
"""
from __future__ import annotations

import argparse
from pathlib import Path

from ..io.atomic import atomic_files
from ._options import ConfigOptions, comma_list


def register(sub) -> None:
    from ..detect.vehicle import VehicleTrainConfig

    p = sub.add_parser("train", help="train learned stages (vehicle-classifier) on simulated data",
                       description="Train learned stages on simulated data.")
    models = p.add_subparsers(dest="model", metavar="MODEL", required=True)

    v = models.add_parser("vehicle-classifier", help="bag-of-visual-words vehicle verifier (SIFT/ORB + SVM)",
                          description="Cuts vehicle / non-vehicle crops out of simulated street sequences, holds "
                                      "out every validation_every-th frame, trains the classifier and writes "
                                      "the model (OpenCV FileStorage YAML) and <stem>.config.yaml beside it.")
    v.add_argument("data", nargs="+", metavar="DATA", help="simulated street sequence directories")
    v.add_argument("--out", required=True, metavar="MODEL.yml", help="model file to write")
    opts = ConfigOptions(v, VehicleTrainConfig, "train vehicle-classifier")
    opts.add("--vocabulary-size", "classifier.vocabulary_size", "visual words")
    opts.add("--descriptor", "classifier.descriptor", "dense descriptor")
    opts.add("--crop-size", "classifier.crop_size", "crops are resized to this square size")
    opts.add("--kernel", "classifier.svm_kernel", "SVM kernel")
    opts.add("--svm-c", "classifier.svm_c", "SVM C")
    opts.add("--svm-auto", "classifier.svm_auto", "choose C and gamma by 5-fold cross-validation")
    opts.add("--seed", "classifier.seed", "training seed (same data and seed, same model bytes)")
    opts.add("--frame-step", "data.frame_step", "use every n-th frame of each sequence")
    opts.add("--validation-every", "validation_every", "hold out frames with index % n == n - 1")
    v.set_defaults(func=run_vehicle, options=opts)
    _register_regions(models)


def _register_regions(models) -> None:
    from ..detect.regions_train import RegionTrainConfig

    r = models.add_parser("region-classifier", help="scene-region classifier (road, sidewalk, sky, building, tree)",
                          description="Renders street frames of the given simulator seeds, labels every pixel from "
                                      "the renderer's objects and materials, trains the per-cell perceptron and "
                                      "writes the model (.npz) and <stem>.config.yaml beside it.")
    r.add_argument("--out", required=True, metavar="MODEL.npz", help="model file to write")
    opts = ConfigOptions(r, RegionTrainConfig, "train region-classifier")
    opts.add("--seeds", "seeds", "street simulator seeds of the training frames, comma-separated",
             parse=lambda t: tuple(int(v) for v in comma_list(t)), default_text="11,...,22")
    opts.add("--frames", "frames", "frames rendered per seed")
    opts.add("--frame-step", "frame_step", "use every n-th rendered frame")
    opts.add("--cell", "cell", "cell size in px")
    opts.add("--hidden", "hidden", "hidden units")
    opts.add("--epochs", "epochs", "training epochs")
    opts.add("--seed", "seed", "initialisation and shuffling seed")
    r.set_defaults(func=run_regions, options=opts)


def run_vehicle(args: argparse.Namespace) -> int:
    from ..detect.vehicle import train_vehicle_classifier

    cfg = args.options.config(args)
    out = Path(args.out)
    if out.parent and not out.parent.is_dir():
        out.parent.mkdir(parents=True, exist_ok=True)
    res = train_vehicle_classifier(args.data, cfg)
    cfg_path = out.with_name(out.stem + ".config.yaml")
    with atomic_files(out, cfg_path) as (model_tmp, cfg_tmp):  # the model and its config, both or neither
        res.classifier.save(model_tmp)
        cfg.dump(cfg_tmp)
    n_pos = res.n_train_positives
    print(f"train vehicle-classifier: {res.n_train} training crops ({n_pos} vehicles), "
          f"{res.n_validation} validation crops, trained in {res.train_seconds:.1f} s")
    print(f"train accuracy {res.train_accuracy:.3f}")
    if res.n_validation == 0:
        print("validation: no held-out crops (frames with index % 5 == 4 hold them: give at least 5 frames)")
    else:
        print(f"validation accuracy {res.validation_accuracy:.3f} precision {res.validation_precision:.3f} "
              f"recall {res.validation_recall:.3f}")
    print(f"wrote {out} ({out.stat().st_size // 1024} KB) and {cfg_path}")
    return 0


def run_regions(args: argparse.Namespace) -> int:
    from ..detect.regions_train import train_region_classifier

    cfg = args.options.config(args)
    out = Path(args.out)
    if out.suffix.lower() != ".npz":
        raise ValueError(f"out must be a .npz file, got {str(out)!r}")
    out.parent.mkdir(parents=True, exist_ok=True)
    res = train_region_classifier(cfg)
    cfg_path = out.with_name(out.stem + ".config.yaml")
    with atomic_files(out, cfg_path) as (model_tmp, cfg_tmp):
        res.classifier.save(model_tmp)
        cfg.dump(cfg_tmp)
    print(f"train region-classifier: {res.n_frames} frames, {res.n_cells} cells {res.class_cells}, "
          f"trained in {res.train_seconds:.1f} s; train cell accuracy {res.train_cell_accuracy:.3f}")
    print(f"wrote {out} ({out.stat().st_size // 1024} KB) and {cfg_path}")
    return 0
