"""Does the context NBP improve the indoor scene graph over MAP alone? (issue 12, "one engine, beyond the seeds")

    python3 benchmarks/indoor_context.py [--seeds 9101,...,9105] [--frames 60] [--data DIR] [--model M.json]

Per seed: ``holoscene sim indoor --rooms R --frames F --seed S`` (R cycles through ROOMS; generated into
DIR/test<seed> when missing), then ``holoscene eval scenegraph`` with the context rows
(:func:`holoscene.pipelines.eval_scenegraph.run_eval_scenegraph`: base_map vs map_context, full vs
full_context; object precision / recall / F1 against all GT objects and against those the detector found at
least once). Besides the graphs, the detections themselves: the simulator's record (``gt/detections_eval``)
says which detection is true (kind ``tp``) and which is not (false positives in and out of context,
duplicates, confusions); ``ranking AP`` is the average precision of ordering the detections by score with the
true ones as positives (1 = every true detection scored above every other one), raw vs context-rescored, over
all detections and over the true detections and the false positives only (duplicates and confusions left out:
they stand where an object of their class really is, so context cannot tell them), and the mean score change
per kind. The shipped model (``context/models/indoor_context.json``) was learned on
seeds 7001-7014 only. Both context updates are run: ``lower`` (the default, scores only lowered; chosen on the
development sequences of seeds 5, 8001 and 8002) and ``both`` (the engine's two-sided update).
"""
from __future__ import annotations

import argparse
import json
import logging
import tempfile
import time
from pathlib import Path

import numpy as np

from holoscene.context import ContextModel
from holoscene.detect.detection import read_detections
from holoscene.pipelines.eval_scenegraph import run_eval_scenegraph
from holoscene.pipelines.indoor_context import DEFAULT_INDOOR_CONTEXT_MODEL, rescore_sequence
from holoscene.sim.indoor import generate_indoor

ROOMS = [["kitchen", "office", "living_room"], ["bedroom", "bathroom", "dining_room"],
         ["conference_room", "office", "bedroom"]]


def ranking_ap(scores: np.ndarray, positive: np.ndarray) -> float:
    order = np.argsort(-scores, kind="stable")
    pos = positive[order]
    hits = np.cumsum(pos)
    prec = hits / np.arange(1, len(pos) + 1)
    return float(prec[pos].sum() / max(pos.sum(), 1))


def detection_stats(seq: Path, model: ContextModel, raise_scores: bool) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        t0, c0 = time.perf_counter(), time.process_time()
        stats = rescore_sequence(seq, seq / "detections", Path(tmp), model, raise_scores=raise_scores)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        raw, new, kinds = [], [], []
        for f in sorted((seq / "detections").glob("*.json")):
            ev = json.loads((seq / "gt" / "detections_eval" / f.name).read_text())["detections"]
            for a, b, e in zip(read_detections(f), read_detections(Path(tmp) / f.name), ev):
                raw.append(a.score)
                new.append(b.score)
                kinds.append(e["kind"])
    raw, new, kinds = np.array(raw), np.array(new), np.array(kinds, dtype=object)
    pos = kinds == "tp"
    fp = pos | (kinds == "fp") | (kinds == "fp_context")
    return {"ranking_ap_raw": ranking_ap(raw, pos), "ranking_ap_context": ranking_ap(new, pos),
            "ranking_ap_fp_raw": ranking_ap(raw[fp], pos[fp]), "ranking_ap_fp_context": ranking_ap(new[fp], pos[fp]),
            "score_change": {str(k): [int((kinds == k).sum()), float(np.mean(new[kinds == k] - raw[kinds == k]))]
                             for k in sorted(set(kinds))},
            "ms_per_frame_wall": 1000 * wall / stats["frames"], "ms_per_frame_cpu": 1000 * cpu / stats["frames"],
            "detections": int(len(raw)), "unknown_categories": stats["unknown_categories"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="9101,9102,9103,9104,9105")
    ap.add_argument("--frames", type=int, default=60)
    ap.add_argument("--data", default="out/bench_indoor_context")
    ap.add_argument("--model", default=str(DEFAULT_INDOOR_CONTEXT_MODEL))
    ap.add_argument("--out", default=str(Path(__file__).with_name("RESULTS-indoor-context.md")))
    args = ap.parse_args()
    logging.basicConfig(level=logging.ERROR)
    model = ContextModel.load(args.model)
    rows, det_rows, results = [], [], {}
    for k, seed in enumerate(int(s) for s in args.seeds.split(",")):
        seq = Path(args.data) / f"test{seed}"
        if not (seq / "gt_graph.json").is_file():
            generate_indoor(seq, ROOMS[k % len(ROOMS)], args.frames, seed, progress=False)
        for raise_scores in (False, True):
            m = run_eval_scenegraph(seq, None, progress=False, context_model=args.model, context_raise=raise_scores)
            d = detection_stats(seq, model, raise_scores)
            results[f"{seed}{'_raise' if raise_scores else ''}"] = {"metrics": m, "detections": d}
            rows += _rows(seed, m, raise_scores)
            det_rows.append(_det_row(seed, d, raise_scores))
            print(*rows[-2:], det_rows[-1], sep="\n", flush=True)
    text = ["# Indoor context NBP (benchmarks/indoor_context.py)", "",
            f"`python3 benchmarks/indoor_context.py --seeds {args.seeds} --frames {args.frames}`; "
            f"model {_shown(args.model)}", "",
            "Object precision / recall / F1 of the scene graph (`context`: lower = scores only lowered, the "
            "default; both = the engine's two-sided update, `--context-raise`):", "",
            "| seed | against | context | base_map | map_context | full | full_context |",
            "|---|---|---|---|---|---|---|",
            *rows, "",
            "Detections (simulator's truth): ranking AP raw -> context (all detections; true vs false positives "
            "only), mean score change per kind (count), context stage ms per frame wall / CPU:", "",
            "| seed | context | detections | ranking AP, all | ranking AP, tp vs fp | tp | fp | fp_context | duplicate "
            "| confusion | ms |", "|---|---|---|---|---|---|---|---|---|---|---|", *det_rows, ""]
    Path(args.out).write_text("\n".join(text))
    (Path(args.data) / "indoor_context_results.json").write_text(json.dumps(results, indent=1, default=str) + "\n")
    print(f"wrote {args.out} and {Path(args.data) / 'indoor_context_results.json'}")


def _shown(path: str) -> str:
    """``path`` relative to the repository when it lies inside it."""
    root = Path(__file__).resolve().parents[1]
    p = Path(path).resolve()
    return str(p.relative_to(root)) if p.is_relative_to(root) else str(p)


def _rows(seed: int, m: dict, raise_scores: bool) -> list[str]:
    out = []
    for scope, mm in (("all GT", m), ("observed GT", m["observed"])):
        cells = [f"{mm[v]['object']['precision']:.3f} / {mm[v]['object']['recall']:.3f} / {mm[v]['object']['f1']:.3f}"
                 for v in ("base_map", "map_context", "full", "full_context")]
        out.append(f"| {seed} | {scope} | {'both' if raise_scores else 'lower'} | " + " | ".join(cells) + " |")
    return out


def _det_row(seed: int, d: dict, raise_scores: bool) -> str:
    ch = d["score_change"]
    return (f"| {seed} | {'both' if raise_scores else 'lower'} | {d['detections']} | "
            f"{d['ranking_ap_raw']:.3f} -> {d['ranking_ap_context']:.3f} | "
            f"{d['ranking_ap_fp_raw']:.3f} -> {d['ranking_ap_fp_context']:.3f} | "
            + " | ".join(f"{ch[k][1]:+.3f} ({ch[k][0]})" if k in ch else "-"
                         for k in ("tp", "fp", "fp_context", "duplicate", "confusion"))
            + f" | {d['ms_per_frame_wall']:.1f} / {d['ms_per_frame_cpu']:.1f} |")


if __name__ == "__main__":
    main()
