"""Context model (issue 10): the C++ message product against a plain numpy implementation of the same
product, inference time per frame, and the AP gain of the re-weighting on held-out street sequences.

1. Product: two beliefs of L = 100 particles each, k = 8 votes, the exact product (all 10,000 pairs) by
   ``_core.context.pair_product`` and by :func:`holoscene.context.nbp_reference.numpy_pair_weights` (the same
   definition and the same votes); median wall and CPU time of repeated calls, their ratio, and the largest
   weight difference. Also the sampled product (400 proposals), the one inference uses.
2. Inference: a model trained on TRAIN; for every frame of TEST the simulated detector's detections,
   padded to exactly 50 (over the 7 classes) with jittered copies of themselves; median ms of
   ``ContextModel.infer`` with L = 100, uncalibrated and calibrated (score models fitted on TRAIN's own
   simulated detections); the same frames with the geometry / containment factors off; and the factors alone,
   C++ (:func:`holoscene.context.geometry.geometry_factors`) against the numpy reference
   (:func:`holoscene.context.geometry_reference.numpy_geometry_factors`); and with the box refinement on
   (``refine_boxes``; a correction for every class, fitted on TRAIN's simulated detections without the guard,
   so every box is moved: its worst case).
3. Accuracy: ``holoscene eval context`` (train on TRAIN, test on each TEST) metrics.

Usage: PYTHONPATH=python python3 benchmarks/context_nbp.py --train SEQ21 --test SEQ31 SEQ32 SEQ33
(street sequences from ``holoscene sim street --seed S``; missing ones are generated into a temp dir).
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


from holoscene import _core  # noqa: E402
from holoscene.context import ContextModel, scenes_from_street  # noqa: E402
from holoscene.context.boxes import _ridge  # noqa: E402
from holoscene.context.geometry import geometry_factors  # noqa: E402
from holoscene.context.geometry_reference import numpy_geometry_factors  # noqa: E402
from holoscene.context.nbp_reference import numpy_pair_weights  # noqa: E402
from holoscene.detect.detection import Detection  # noqa: E402
from holoscene.pipelines.eval_context import EvalContextConfig, run_eval_context, simulated_frames  # noqa: E402


def _timed(fn, repeat):
    wall, cpu = [], []
    for _ in range(repeat):
        w0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - w0)
        cpu.append(time.process_time() - c0)
    return statistics.median(wall) * 1e3, statistics.median(cpu) * 1e3


def product_benchmark(L=100, k=8, repeat=30):
    rng = np.random.default_rng(0)

    def states(n, cv):
        return np.c_[0.5 + 0.15 * rng.standard_normal(n), cv + 0.05 * rng.standard_normal(n),
                     np.log(0.1) + 0.2 * rng.standard_normal((n, 2))]

    xa, xb, wa, wb = states(L, 0.3), states(L, 0.5), rng.random(L), rng.random(L)
    pot = dict(lo_ab=np.array([-0.3, 0.1, -0.5, -0.5]), hi_ab=np.array([0.3, 0.3, 0.5, 0.5]),
               lo_ba=np.array([-0.3, -0.3, -0.5, -0.5]), hi_ba=np.array([0.3, -0.1, 0.5, 0.5]),
               relation_ab=np.array([0.05, 0.05, 0.6, 0.05, 0.25]), cooccurrence=0.9, volume_a=0.5,
               volume_b=0.5, outlier=0.2, box_lo=np.array([0.0, 0.0, -4.0, -4.0]),
               box_hi=np.array([1.0, 1.0, 0.0, 0.0]))
    P = _core.context.PairPotential(**pot)
    sig = np.array([0.02, 0.02, 0.1, 0.1])
    cpp = lambda: _core.context.pair_product(xa, wa, xb, wb, P, L * L, k, sig, True, 1, 3)  # noqa: E731
    ref = lambda: numpy_pair_weights(xa, wa, xb, wb, pot, k, sig, 3)  # noqa: E731
    r = cpp()
    W = np.zeros((L, L))
    W[r["index_a"], r["index_b"]] = r["weight"]
    diff = float(np.abs(W - ref()).max() / W.max())
    t_cpp, c_cpp = _timed(cpp, repeat * 5)
    t_np, c_np = _timed(ref, repeat)
    t_s, c_s = _timed(lambda: _core.context.pair_product(xa, wa, xb, wb, P, L, k, sig, False, 4 * L, 3), repeat * 5)
    return {"L": L, "votes": k, "pairs": L * L, "cpp_ms": t_cpp, "cpp_cpu_ms": c_cpp, "numpy_ms": t_np,
            "numpy_cpu_ms": c_np, "ratio_wall": t_np / t_cpp, "ratio_cpu": c_np / c_cpp,
            "max_relative_weight_difference": diff, "sampled_ms": t_s, "sampled_cpu_ms": c_s}


def pad_to(dets, n, rng):
    out = list(dets)
    while len(out) < n:
        d = dets[int(rng.integers(len(dets)))]
        j = rng.normal(0, 3, 4)
        b = (d.box[0] + j[0], d.box[1] + j[1], max(d.box[2] + j[2], d.box[0] + j[0] + 2),
             max(d.box[3] + j[3], d.box[1] + j[1] + 2))
        out.append(Detection(d.category, float(d.score * rng.uniform(0.5, 1.0)), b))
    return out[:n]


def inference_benchmark(train, test, n=50, repeat=3, calibrated=False):
    model = ContextModel.fit(scenes_from_street(train))
    tr = simulated_frames(train, EvalContextConfig().detector)
    if calibrated:
        model = model.calibrate([f[0] for f in tr], [f[1] for f in tr], tr[0][2])
    refine = ContextModel(model.potentials, model.tree, model.config.updated({"refine_boxes": True}),
                          model.image_size, model.calibration, model.geometry,
                          _ridge([f[0] for f in tr], [f[1] for f in tr], tr[0][2], model.classes))
    frames = simulated_frames(test, EvalContextConfig().detector)
    rng = np.random.default_rng(1)
    padded = [(pad_to([d for d in f[0] if d.category in model.classes], n, rng), f[2]) for f in frames]
    classes = sorted({d.category for dets, _ in padded for d in dets})
    off = ContextModel(model.potentials, model.tree, model.config.updated({"geometry": False, "containment": False}),
                       model.image_size, model.calibration, model.geometry)
    t = {k: ([], []) for k in ("on", "off", "refine", "geo_cpp", "geo_numpy")}
    diff = 0.0
    for k, (dets, size) in enumerate(padded):
        args = (model.geometry, np.array([d.box for d in dets]), [d.category for d in dets],
                np.array([d.score for d in dets]), float(size[1]), model.config.outlier)
        got, ref = geometry_factors(*args), numpy_geometry_factors(*args)
        diff = max(diff, float(np.abs(got[0] / ref[0] - 1).max()), float(np.abs(got[1] / ref[1] - 1).max()))
        for key, fn in (("on", lambda: model.infer(dets, size, seed=k)),
                        ("off", lambda: off.infer(dets, size, seed=k)),
                        ("refine", lambda: refine.infer(dets, size, seed=k)),
                        ("geo_cpp", lambda: geometry_factors(*args)),
                        ("geo_numpy", lambda: numpy_geometry_factors(*args))):
            w, c = _timed(fn, repeat if key in ("on", "off", "refine") else 5 * repeat)
            t[key][0].append(w)
            t[key][1].append(c)
    med = {k: (statistics.median(w), statistics.median(c)) for k, (w, c) in t.items()}
    return {"frames": len(padded), "detections_per_frame": n, "classes": classes,
            "particles": model.config.particles, "ms_median": med["on"][0],
            "ms_mean": float(np.mean(t["on"][0])), "cpu_ms_median": med["on"][1],
            "factors_off_ms_median": med["off"][0], "factors_off_cpu_ms_median": med["off"][1],
            "refine_ms_median": med["refine"][0], "refine_cpu_ms_median": med["refine"][1],
            "refined_classes": refine.box_model.classes,
            "geometry_cpp_ms": med["geo_cpp"][0], "geometry_cpp_cpu_ms": med["geo_cpp"][1],
            "geometry_numpy_ms": med["geo_numpy"][0], "geometry_numpy_cpu_ms": med["geo_numpy"][1],
            "geometry_max_relative_difference": diff}


def _sequence(path, seed, tmp):
    if path and Path(path).is_dir():
        return path
    from holoscene.sim.street import StreetConfig, generate_street

    out = Path(tmp) / f"street{seed}"
    generate_street(out, StreetConfig(seed=seed), progress=False)
    return str(out)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--train", default=None, help="training street sequence (default: generated, seed 21)")
    ap.add_argument("--test", nargs="*", default=None, help="test sequences (default: generated, seeds 31 32 33)")
    ap.add_argument("--json", default=None, help="write all figures here")
    ap.add_argument("--no-eval", action="store_true", help="products and inference time only")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        train = _sequence(args.train, 21, tmp)
        tests = args.test or [_sequence(None, s, tmp) for s in (31, 32, 33)]
        res = {"load_average": os.getloadavg(), "product": product_benchmark()}
        p = res["product"]
        print(f"product L={p['L']} (10,000 pairs, k={p['votes']}): C++ {p['cpp_ms']:.3f} ms "
              f"(cpu {p['cpp_cpu_ms']:.3f}), numpy {p['numpy_ms']:.2f} ms (cpu {p['numpy_cpu_ms']:.2f}): "
              f"{p['ratio_wall']:.1f}x wall, {p['ratio_cpu']:.1f}x cpu; max weight difference "
              f"{p['max_relative_weight_difference']:.1e}; sampled product {p['sampled_ms']:.3f} ms", flush=True)
        for key, cal in (("inference", False), ("inference_calibrated", True)):
            res[key] = i = inference_benchmark(train, tests[0], calibrated=cal)
            print(f"{key}: {i['detections_per_frame']} detections over {len(i['classes'])} classes, "
                  f"L={i['particles']}: median {i['ms_median']:.2f} ms/frame (cpu {i['cpu_ms_median']:.2f}), "
                  f"mean {i['ms_mean']:.2f}, {i['frames']} frames; factors off {i['factors_off_ms_median']:.2f} ms "
                  f"(cpu {i['factors_off_cpu_ms_median']:.2f}); boxes refined {i['refine_ms_median']:.2f} ms "
                  f"(cpu {i['refine_cpu_ms_median']:.2f}, {len(i['refined_classes'])} classes); geometry factors C++ {i['geometry_cpp_ms']:.3f} ms "
                  f"(cpu {i['geometry_cpp_cpu_ms']:.3f}), numpy {i['geometry_numpy_ms']:.3f} ms "
                  f"(cpu {i['geometry_numpy_cpu_ms']:.3f}), max relative difference "
                  f"{i['geometry_max_relative_difference']:.1e}", flush=True)
        res["eval"] = {}
        for t in ([] if args.no_eval else tests):
            m = run_eval_context(train, t, None, EvalContextConfig(), progress=False)
            worst = min(100 * (m["ap_context"][c] - m["ap_raw"][c]) for c in m["ap_raw"])
            res["eval"][Path(t).name] = {k: m[k] for k in ("ap_raw", "ap_context", "mean_ap_gain", "ms_per_frame",
                                                           "nbp_vs_exact", "oracle_mean_ap_gain",
                                                           "detections_per_frame")}
            res["eval"][Path(t).name]["chow_liu_gain"] = m["tree"]["chow_liu"]["mean_ap_gain"]
            res["eval"][Path(t).name]["worst_class_change"] = worst
            print(f"{Path(t).name}: mean AP gain alg41 {m['mean_ap_gain']:+.2f}, chow-liu "
                  f"{m['tree']['chow_liu']['mean_ap_gain']:+.2f} points; worst class {worst:+.2f}; oracle "
                  f"{m['oracle_mean_ap_gain']['without_context_false_positives']:+.2f} / "
                  f"{m['oracle_mean_ap_gain']['without_any_false_positive_or_duplicate']:+.2f}; "
                  + " ".join(f"{c} {m['ap_raw'][c]:.3f}->{m['ap_context'][c]:.3f}" for c in m["ap_raw"]), flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=1, default=float) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
