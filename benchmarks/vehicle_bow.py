"""Vehicle verification (bag of visual words): training time, prediction time per crop and held-out accuracy.

    python3 benchmarks/vehicle_bow.py [--work /tmp/vehicle_bow] [--frames 40]

Renders the training sequences of the shipped model's recipe (seeds 101, 102, 103) and two held-out ones
(201, 202) with ``holoscene sim street`` (skipped when already there), re-trains with the recipe
(``holoscene train vehicle-classifier``; the default config), checks that the result is byte-identical to
the shipped model, then measures the shipped model on the held-out crops. Variants (ORB, rbf / chi2 kernels,
no spatial pyramid) are trained on the same crops for comparison.
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from holoscene import cli, set_num_threads
from holoscene.detect.vehicle import (DEFAULT_MODEL, DEFAULT_MODEL_RECIPE, VehicleClassifier,
                                      VehicleClassifierConfig, VehicleCrops, VehicleTrainConfig, vehicle_crops)

HELD_OUT = (201, 202)


def ap(labels: np.ndarray, scores: np.ndarray) -> float:
    order = np.argsort(-scores, kind="stable")
    lab = labels[order]
    prec = np.cumsum(lab) / np.arange(1, len(lab) + 1)
    return float((prec * lab).sum() / max(lab.sum(), 1))


def metrics(labels: np.ndarray, scores: np.ndarray) -> dict:
    pred = (scores >= 0.5).astype(np.int32)
    tp = int(((pred == 1) & (labels == 1)).sum())
    return {"acc": float((pred == labels).mean()), "prec": tp / max(int(pred.sum()), 1),
            "rec": tp / max(int(labels.sum()), 1), "ap": ap(labels, scores)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--work", default="/tmp/vehicle_bow")
    parser.add_argument("--frames", type=int, default=DEFAULT_MODEL_RECIPE["frames"])
    args = parser.parse_args()
    work = Path(args.work)
    seqs = {}
    for seed in (*DEFAULT_MODEL_RECIPE["seeds"], *HELD_OUT):
        d = work / f"v{seed}"
        if not (d / "sim_config.json").is_file():
            cli.main(["sim", "street", "--frames", str(args.frames), "--seed", str(seed), "--out", str(d),
                      "--no-progress"])
        seqs[seed] = d
    train_dirs = [str(seqs[s]) for s in DEFAULT_MODEL_RECIPE["seeds"]]

    model = work / "vehicle_bow.yml"
    t0 = time.perf_counter()
    cli.main(["train", "vehicle-classifier", *train_dirs, "--out", str(model)])
    print(f"recipe wall time (crops + training): {time.perf_counter() - t0:.2f} s")
    same = model.read_bytes() == DEFAULT_MODEL.read_bytes()
    print(f"re-trained model identical to the shipped one: {same} ({DEFAULT_MODEL.stat().st_size} bytes)")

    cfg = VehicleTrainConfig()
    train = VehicleCrops.concat([vehicle_crops(d, cfg.data) for d in train_dirs])
    val = train.frames % cfg.validation_every == cfg.validation_every - 1
    train = train.subset(~val)
    test = VehicleCrops.concat([vehicle_crops(seqs[s], cfg.data) for s in HELD_OUT])
    print(f"training crops {len(train)} ({int(train.labels.sum())} vehicles); held-out crops {len(test)} "
          f"({int(test.labels.sum())} vehicles) from seeds {HELD_OUT}")

    shipped = VehicleClassifier.default()
    timings = {}
    for threads in (1, 0):
        set_num_threads(threads)
        runs = []
        for _ in range(3):
            t = time.perf_counter()
            shipped.score_crops(test.crops)
            runs.append((time.perf_counter() - t) * 1e3 / len(test))
        timings[threads] = statistics.median(runs)
    set_num_threads(0)
    m = metrics(test.labels, shipped.score_crops(test.crops))
    print(f"\nprediction: {timings[1]:.3f} ms/crop on 1 thread, {timings[0]:.3f} ms/crop on {os.cpu_count()} "
          f"threads (median of 3 passes over the held-out crops)")
    print("\n| model | train s | held-out acc | precision | recall | AP | support vectors | file KB |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")

    def row(name: str, clf: VehicleClassifier, seconds: float, path: Path) -> None:
        r = metrics(test.labels, clf.score_crops(test.crops))
        print(f"| {name} | {seconds:.2f} | {r['acc']:.3f} | {r['prec']:.3f} | {r['rec']:.3f} | {r['ap']:.3f} | "
              f"{clf.support_vector_count} | {path.stat().st_size / 1024:.0f} |", flush=True)

    variants = [("default (sift, 150 words, pyramid 2, linear) = shipped", {}),
                ("orb", {"descriptor": "orb"}),
                ("no pyramid", {"pyramid_levels": 1}),
                ("rbf, no pyramid", {"svm_kernel": "rbf", "pyramid_levels": 1}),
                ("chi2, gamma 0.5", {"svm_kernel": "chi2", "svm_gamma": 0.5}),
                ("100 words", {"vocabulary_size": 100})]
    for name, kw in variants:
        c = VehicleClassifierConfig(**{**cfg.classifier.to_dict(), **kw})
        t = time.perf_counter()
        clf = VehicleClassifier.train(train.crops, train.labels, c)
        seconds = time.perf_counter() - t
        p = clf.save(work / "variant.yml")
        row(name, clf, seconds, p)
    print(f"\nshipped model on the held-out seeds: accuracy {m['acc']:.3f}, precision {m['prec']:.3f}, "
          f"recall {m['rec']:.3f}, AP {m['ap']:.3f}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
