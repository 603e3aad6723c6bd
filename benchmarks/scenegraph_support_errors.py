"""Support and parent (containment) errors of the full variant by cause, on kept final assemblies.

    python3 benchmarks/scenegraph_rescore.py capture OUT SEQ_DIR [SEQ_DIR ...]
    python3 benchmarks/scenegraph_support_errors.py OUT/*.pkl [--list] [--set "key=value;key=value"]

Every GT support / parent pair missed and every predicted one wrong (matching of holoscene.scenegraph.evaluate):
an end unmatched because the GT object is *never in view* (no pixel in any frame's instance image), *never
detected* (no true-positive detection), *lost before assembly* (no object of its category near it among the
objects entering the final assembly: keyframe group filter, global merge, global fake rule), *dropped by MAP*
(among them, not in the final graph) or *mislocated* (a predicted object of its category near but outside the
gate); both ends matched: the ends in different predicted rooms, a parent read as "on" (support without
containment), another supporter / container, MAP dropping a pair the geometry proposed, or no geometric
candidate (probability under threshold, the floor won). ``--set``: RelationConfig overrides (as
scenegraph_rescore.py). The pickles hold the code's objects: capture and analyse with the same tree.
"""
from __future__ import annotations

import argparse
import pickle
from collections import Counter
from pathlib import Path

import numpy as np
import yaml

from holoscene.pipelines.eval_scenegraph import observed_objects, visible_objects
from holoscene.scenegraph.assemble import assemble_graph
from holoscene.scenegraph.evaluate import MatchConfig, evaluate_graph, match_objects
from holoscene.scenegraph.model import SceneGraph
from holoscene.scenegraph.relations import containment, floor_support_probability, support_probability


def stamps_of(seq):
    return [l.split()[0] for l in (seq / "rgb.txt").read_text().splitlines() if l and not l.startswith("#")]


def key_of(o):
    return tuple(np.round(o.box.center, 6))


def analyse(pkl, over, show):
    kept = pickle.load(open(pkl, "rb"))
    seq = Path(kept["sequence"])
    gt = SceneGraph.load(seq / "gt_graph.json")
    a, k = kept["calls"]["full"]
    if over:
        cfg = k["relation_config"]
        k = dict(k, relation_config=type(cfg).from_dict({**cfg.to_dict(), **over}))
    G = assemble_graph(*a, **k)
    P = assemble_graph(a[0], a[1], a[2], False, **k)
    ev = evaluate_graph(G, gt)["relation"]["by_type"]
    st = stamps_of(seq)
    vis = visible_objects(seq, st, gt)
    obs = observed_objects(seq, st)
    m = match_objects(G, gt, MatchConfig())
    inv = {v: q for q, v in m.items()}
    pkey = {key_of(o): o.id for o in P.objects.values()}
    g2p = {gid: pkey.get(key_of(o)) for gid, o in G.objects.items()}
    tol = k["relation_config"].contact_tolerance
    c = Counter()
    rows = []
    cm = MatchConfig()

    def near(objs, g):
        gate = max(cm.min_gate, cm.gate_fraction * float(np.linalg.norm(g.box.size)))
        d = min((float(np.linalg.norm(np.subtract(o.box.center, g.box.center))) for o in objs
                 if o.category == g.category), default=np.inf)
        return d, gate

    def lost(e):
        g = gt.objects[e]
        d, gate = near(a[0], g)
        if d > 3 * gate:
            return f"lost before assembly (KGF/merge/fake rule) {gt.objects[e].category}"
        d2, _ = near(G.objects.values(), g)
        if d2 > 3 * gate:
            return f"dropped by MAP {gt.objects[e].category}"
        return f"mislocated {gt.objects[e].category}"

    def rel(g, t):
        return {(r.source, r.target) for r in g.relations if r.type == t}

    gsup, gpar = rel(gt, "support"), rel(gt, "parent")
    gsup_of = {s: t for s, t in gsup}
    for typ in ("support", "parent"):
        gt_pairs, pr = rel(gt, typ), rel(G, typ)
        pr_sup = {s: t for s, t in rel(G, "support")}
        pre = rel(P, typ)
        pre_of = {s: t for s, t in pre}
        pr_of = {s: t for s, t in pr}
        mapped = {(m[s], m[t]) for s, t in pr if s in m and t in m}
        for s, t in sorted(gt_pairs):
            if (s, t) in mapped:
                c[(typ, "TP")] += 1
                continue
            lab = f"{gt.objects[s].category}->{gt.objects[t].category}"
            if s not in inv or t not in inv:
                ends = []
                for e in (s, t):
                    if e in inv:
                        continue
                    ends.append("never in view" if vis is not None and e not in vis else
                                "never detected" if obs is not None and e not in obs else lost(e))
                why = "FN end unmatched: " + ("/".join(sorted(set(ends))))
                info = ""
            else:
                ps, pt = inv[s], inv[t]
                bs, bt = G.objects[ps].box, G.objects[pt].box
                info = (f"P_S {support_probability(bs, bt, None, tol):.2f} in {containment(bs, bt):.2f} "
                        f"floor {floor_support_probability(bs, None, tol):.2f} gap {bs.bottom - bt.top:+.2f}")
                if G.objects[ps].room != G.objects[pt].room:
                    why = "FN ends in different rooms"
                elif typ == "parent" and pr_sup.get(ps) == pt:
                    why = "FN read as on (support without parent)"
                elif ps in pr_of:
                    why = f"FN other {'container' if typ == 'parent' else 'supporter'}"
                    info += f" [{G.objects[pr_of[ps]].category}]"
                else:
                    q, qt = g2p.get(ps), g2p.get(pt)
                    if (q, qt) in pre:
                        why = "FN MAP dropped the pair"
                    elif q in pre_of:
                        why = "FN pre-MAP other, MAP dropped it"
                    elif typ == "parent" and (q, qt) in rel(P, "support"):
                        why = "FN read as on (support without parent)"
                    else:
                        why = "FN geometry: no candidate (prob under threshold / floor won)"
            c[(typ, why)] += 1
            rows.append((typ, why, lab, s, t, info))
        for s, t in sorted(pr):
            lab = f"{G.objects[s].category}->{G.objects[t].category}"
            if s not in m or t not in m:
                why = "FP end unmatched"
            elif (m[s], m[t]) in gt_pairs:
                continue
            else:
                gs, gtt = m[s], m[t]
                if typ == "parent" and (gs, gtt) in gsup:
                    why = "FP read as inside (GT: on)"
                elif gs in gsup_of:
                    why = "FP wrong supporter/container" + (" (GT's supporter unmatched)" if gsup_of[gs] not in inv
                                                             else "")
                else:
                    why = "FP GT on the floor / no supporter"
            c[(typ, why)] += 1
            rows.append((typ, why, lab, s, t, ""))
    print(f"== {seq.name} S {ev['support']['f1']:.3f} P {ev['parent']['f1']:.3f}")
    if show:
        for r in rows:
            print("  ", *r)
    return c


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("pkls", nargs="+")
    ap.add_argument("--list", action="store_true")
    ap.add_argument("--set", default="")
    args = ap.parse_args()
    over = {}
    for item in filter(None, args.set.split(";")):
        kk, _, v = item.partition("=")
        over[kk.strip()] = yaml.safe_load(v)
    tot = Counter()
    for p in args.pkls:
        tot += analyse(p, over, args.list)
    for typ in ("support", "parent"):
        print(f"# {typ}")
        for (t, why), n in sorted(tot.items(), key=lambda kv: -kv[1]):
            if t == typ:
                print(f"{n:4d}  {why}")


if __name__ == "__main__":
    main()
