"""Re-score relation rules on kept final assemblies, without re-running the frames.

    python3 benchmarks/scenegraph_rescore.py capture OUT_DIR SEQ_DIR [SEQ_DIR ...]
    python3 benchmarks/scenegraph_rescore.py score OUT_DIR [--variant full] [--set key=value ...] [--set ...]

``capture`` runs the pipeline (all three variants) on each sequence and pickles the arguments of every final
``assemble_graph`` call to OUT_DIR/<sequence>.pkl (the per-frame stages, groups and global merge are thereby
fixed). ``score`` re-assembles each kept call with RelationConfig overrides (``--set`` once per rule set, keys
separated by ``;``, e.g. ``--set adjacency_after_map=false``; the first column is always the unchanged config)
and prints relation / adjacency F1 per sequence against its GT graph (SEQ_DIR/gt_graph.json, path kept in the
pickle). The pickles hold the code's objects: capture and score with the same tree.
"""
from __future__ import annotations

import argparse
import logging
import pickle
from pathlib import Path

import numpy as np
import yaml

import holoscene.pipelines.scenegraph_indoor as pipeline
from holoscene.scenegraph.assemble import assemble_graph
from holoscene.scenegraph.evaluate import evaluate_graph
from holoscene.scenegraph.model import SceneGraph


def capture(out: Path, seqs: list[str]) -> None:
    out.mkdir(parents=True, exist_ok=True)
    original = pipeline.assemble_graph
    for s in seqs:
        calls = {}

        def keep(*a, **k):
            calls[k["attributes"]["variant"]] = (a, k)
            return original(*a, **k)

        pipeline.assemble_graph = keep
        try:
            pipeline.run_scenegraph(Path(s), None, variants=pipeline.VARIANTS, progress=False)
        finally:
            pipeline.assemble_graph = original
        with open(out / f"{Path(s).name}.pkl", "wb") as f:
            pickle.dump({"sequence": str(Path(s).resolve()), "calls": calls}, f)
        print("kept", s, flush=True)


def _overrides(text: str) -> dict:
    out = {}
    for item in filter(None, text.split(";")):
        key, _, value = item.partition("=")
        out[key.strip()] = yaml.safe_load(value)  # typed as in a --config file
    return out


def score(out: Path, variant: str, sets: list[str]) -> None:
    rules = [("config", {})] + [(s, _overrides(s)) for s in sets]
    rows = []
    for pkl in sorted(out.glob("*.pkl")):
        with open(pkl, "rb") as f:
            kept = pickle.load(f)
        gt = SceneGraph.load(Path(kept["sequence"]) / "gt_graph.json")
        a, k = kept["calls"][variant]
        res = []
        for _, over in rules:
            cfg = k["relation_config"]
            kw = dict(k, relation_config=type(cfg).from_dict({**cfg.to_dict(), **over}) if over else cfg)
            ev = evaluate_graph(assemble_graph(*a, **kw), gt)["relation"]
            res.append((ev["f1"], ev["by_type"]["adjacency"]["f1"]))
        rows.append(res)
        print(f"{pkl.stem:8s}", "  ".join(f"{r}: {f:.4f} / {adj:.3f}" for (r, _), (f, adj) in zip(rules, res)))
    arr = np.array(rows)
    for j, (r, _) in enumerate(rules):
        print(f"mean {r}: relation F1 {arr[:, j, 0].mean():.4f}, adjacency F1 {arr[:, j, 1].mean():.4f}, "
              f"better / worse than config {(arr[:, j, 0] > arr[:, 0, 0]).sum()} / {(arr[:, j, 0] < arr[:, 0, 0]).sum()}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("capture")
    c.add_argument("out")
    c.add_argument("seqs", nargs="+")
    s = sub.add_parser("score")
    s.add_argument("out")
    s.add_argument("--variant", default="full", choices=pipeline.VARIANTS)
    s.add_argument("--set", action="append", default=[], help="RelationConfig overrides key=value;key=value")
    args = ap.parse_args()
    logging.basicConfig(level=logging.ERROR)
    if args.cmd == "capture":
        capture(Path(args.out), args.seqs)
    else:
        score(Path(args.out), args.variant, args.set)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
