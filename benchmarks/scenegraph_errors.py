"""Error analysis of the scene graph against the simulator's GT graph: false positives / negatives by cause.

    python3 benchmarks/scenegraph_errors.py SEQ_DIR [SEQ_DIR ...] [--variant full] [--list]

Objects (matching of holoscene.scenegraph.evaluate): a missed GT object is *never in view* (no pixel of it in
any processed frame's instance image), *never detected* (no true-positive detection in the processed frames),
*mislocated* (a predicted object of its category is near but outside the gate), *lost* (detected, but no
predicted object of its category near it). A false positive is a *duplicate*
(the GT object of its category near it is matched to another prediction), *mislocated*, *wrong category* (a GT
object of another category is within the gate) or *fake*. Relations: a missed GT relation has an unmatched end,
or its ends are matched and the prediction relates the subject to another object (support: another supporter;
adjacency: another nearest) or not at all; a false positive likewise.
"""
from __future__ import annotations

import argparse
import logging
from collections import Counter
from pathlib import Path

import numpy as np

from holoscene.pipelines.eval_scenegraph import observed_objects, visible_objects
from holoscene.pipelines.scenegraph_indoor import VARIANTS, SceneGraphConfig, run_scenegraph
from holoscene.scenegraph.evaluate import MatchConfig, evaluate_graph, match_objects
from holoscene.scenegraph.model import SceneGraph


def _gate(o, cfg: MatchConfig) -> float:
    return max(cfg.min_gate, cfg.gate_fraction * float(np.linalg.norm(o.box.size)))


def _dist(a, b) -> float:
    return float(np.linalg.norm(np.subtract(a.box.center, b.box.center)))


def object_errors(pred: SceneGraph, gt: SceneGraph, seen: set[str] | None, cfg: MatchConfig,
                  visible: set[str] | None = None) -> tuple[Counter, list]:
    m = match_objects(pred, gt, cfg)
    matched_gt = set(m.values())
    causes, rows = Counter(), []
    for g in gt.objects.values():
        if g.id in matched_gt:
            continue
        same = [p for p in pred.objects.values() if p.category == g.category]
        d = min((_dist(p, g) for p in same), default=np.inf)
        if visible is not None and g.id not in visible:
            c = "FN never in view"
        elif seen is not None and g.id not in seen:
            c = "FN never detected"
        elif d < 3 * _gate(g, cfg):
            c = "FN mislocated"
        else:
            c = "FN lost"
        causes[(c, g.category)] += 1
        rows.append((c, g.category, g.id, g.room, round(d, 2)))
    for p in pred.objects.values():
        if p.id in m:
            continue
        same = [g for g in gt.objects.values() if g.category == p.category]
        near = min(same, key=lambda g: _dist(p, g), default=None)
        other = [g for g in gt.objects.values() if g.category != p.category and _dist(p, g) <= _gate(g, cfg)]
        if near is not None and _dist(p, near) <= _gate(near, cfg) and near.id in matched_gt:
            c = "FP duplicate"
        elif near is not None and _dist(p, near) < 3 * _gate(near, cfg):
            c = "FP mislocated"
        elif other:
            c = f"FP wrong category (GT {other[0].category})"
        else:
            c = "FP fake"
        causes[(c, p.category)] += 1
        rows.append((c, p.category, p.id, p.room, round(_dist(p, near), 2) if near else None))
    return causes, rows


def relation_errors(pred: SceneGraph, gt: SceneGraph, cfg: MatchConfig) -> tuple[Counter, list]:
    m = match_objects(pred, gt, cfg)
    inv = {v: k for k, v in m.items()}
    cat = {**{k: o.category for k, o in gt.objects.items()}}
    pcat = {k: o.category for k, o in pred.objects.items()}

    def rels(g):
        return [r for r in g.relations if r.source in g.objects and r.target in g.objects]

    gt_rel, pr_rel = rels(gt), rels(pred)

    def key(t, s, o):
        return (t, frozenset((s, o))) if t == "adjacency" else (t, s, o)

    gt_keys = {key(r.type, r.source, r.target) for r in gt_rel}
    pr_keys = {key(r.type, m[r.source], m[r.target]) for r in pr_rel if r.source in m and r.target in m}
    causes, rows = Counter(), []
    for r in gt_rel:
        k = key(r.type, r.source, r.target)
        if k in pr_keys:
            continue
        label = f"{cat[r.source]}->{cat[r.target]}"
        if r.source not in inv or r.target not in inv:
            c = "FN end unmatched"
        else:
            ps, pt = inv[r.source], inv[r.target]
            same_ends = [q.type for q in pr_rel if {q.source, q.target} == {ps, pt}]
            other = [q for q in pr_rel if q.type == r.type and q.source == ps] if r.type != "adjacency" else \
                [q for q in pr_rel if q.type == r.type and ps in (q.source, q.target)]
            if same_ends:
                c = f"FN predicted as {same_ends[0]}"
            elif other:
                q = other[0]
                o = q.target if q.source == ps else q.source
                c = f"FN other partner ({pcat[o]})"
            else:
                c = "FN none predicted"
        causes[(f"{r.type}: {c}", label)] += 1
        rows.append((r.type, c, label, r.source, r.target))
    for r in pr_rel:
        label = f"{pcat[r.source]}->{pcat[r.target]}"
        if r.source not in m or r.target not in m:
            c = "FP end unmatched"
        else:
            k = key(r.type, m[r.source], m[r.target])
            if k in gt_keys:
                continue
            gs, gtt = m[r.source], m[r.target]
            same_ends = [q.type for q in gt_rel if {q.source, q.target} == {gs, gtt}]
            c = f"FP GT has {same_ends[0]}" if same_ends else "FP GT relates otherwise"
        causes[(f"{r.type}: {c}", label)] += 1
        rows.append((r.type, c, label, r.source, r.target))
    return causes, rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("seqs", nargs="+")
    ap.add_argument("--variant", default="full", choices=VARIANTS)
    ap.add_argument("--list", action="store_true", help="print every error, not only the counts")
    ap.add_argument("--config", metavar="FILE.yaml", help="SceneGraphConfig overrides")
    ap.add_argument("--save", metavar="DIR", help="write each predicted graph to DIR/<sequence>.json")
    args = ap.parse_args()
    logging.basicConfig(level=logging.ERROR)
    cfg = MatchConfig()
    tot_o, tot_r = Counter(), Counter()
    for s in args.seqs:
        seq = Path(s)
        gt = SceneGraph.load(seq / "gt_graph.json")
        res = run_scenegraph(seq, SceneGraphConfig.load(args.config) if args.config else None,
                             variants=(args.variant,), progress=False)
        pred = res.graphs[args.variant]
        if args.save:
            Path(args.save).mkdir(parents=True, exist_ok=True)
            pred.save(Path(args.save) / f"{seq.name}.json")
        ev = evaluate_graph(pred, gt)
        print(f"== {seq.name}: object F1 {ev['object']['f1']:.3f} relation F1 {ev['relation']['f1']:.3f} "
              f"{ {t: v['f1'] for t, v in ev['relation']['by_type'].items()} }; rooms GT {len(gt.rooms)} "
              f"pred {len(pred.rooms)}")
        co, ro = object_errors(pred, gt, observed_objects(seq, res.stamps), cfg, visible_objects(seq, res.stamps, gt))
        cr, rr = relation_errors(pred, gt, cfg)
        tot_o += co
        tot_r += cr
        if args.list:
            for row in ro + rr:
                print("  ", *row)
    for name, tot in (("objects", tot_o), ("relations", tot_r)):
        print(f"\n# {name}: by cause")
        by_cause = Counter()
        for (c, _), n in tot.items():
            by_cause[c] += n
        for c, n in by_cause.most_common():
            top = sorted(((k[1], v) for k, v in tot.items() if k[0] == c), key=lambda t: -t[1])[:6]
            print(f"{n:4d}  {c}   [{', '.join(f'{a} {b}' for a, b in top)}]")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
