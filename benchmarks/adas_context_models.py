"""Context models in the ADAS pipeline: ``holoscene adas`` on each street sequence with each context model
(``--context-model``), AP at IoU 0.5 per class raw -> context stage (``metrics.detection.ap_context``), and the
context stage's ms per frame (wall / CPU). Prints a markdown table; BENCHMARKS.md, issue 10.

    PYTHONPATH=python python3 benchmarks/adas_context_models.py --models old=OLD.json new=NEW.json \
        --sequences /tmp/s1 /tmp/s2 --out /tmp/runs [--max-frames N]

A run whose ``OUT/<model>/<sequence>/summary.json`` exists is read, not re-run.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path


def _run(seq: Path, model: Path, out: Path, max_frames: int | None) -> dict:
    from holoscene.pipelines.adas import AdasConfig, run_adas

    if (out / "summary.json").is_file():
        return json.loads((out / "summary.json").read_text())
    return run_adas(seq, out, AdasConfig(context_model=str(model), track=False, max_frames=max_frames),
                    progress=False)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", nargs="+", required=True, metavar="NAME=MODEL.json")
    ap.add_argument("--sequences", nargs="+", required=True, metavar="SEQ_DIR")
    ap.add_argument("--out", required=True)
    ap.add_argument("--max-frames", type=int, default=None)
    a = ap.parse_args()
    models = dict(m.split("=", 1) for m in a.models)
    rows = []
    for seq in map(Path, a.sequences):
        for name, model in models.items():
            s = _run(seq, Path(model), Path(a.out) / name / seq.name, a.max_frames)
            d, t = s["metrics"]["detection"], s["timing"]["context"]
            classes = sorted(d["ap_raw"])
            cells = [f"{d['ap_raw'][c]:.3f} {100 * (d['ap_context'][c] - d['ap_raw'][c]):+.2f}" for c in classes]
            gain = 100 * (d["mean_ap_context"] - d["mean_ap_raw"])
            worst = min(100 * (d["ap_context"][c] - d["ap_raw"][c]) for c in classes)
            rows.append((seq.name, name, classes, cells, gain, worst, t["ms_per_frame"], t["cpu_ms_per_frame"],
                         100 * (d["mean_ap_final"] - d["mean_ap_raw"])))
    classes = rows[0][2]
    print("| sequence | model | " + " | ".join(classes) + " | mean gain context / final | worst class | "
          "context ms/frame wall / CPU |")
    print("|---|---|" + "---|" * len(classes) + "---|---|---|")
    for seq, name, cl, cells, gain, worst, ms, cpu, fin in rows:
        by = dict(zip(cl, cells))
        print(f"| {seq} | {name} | " + " | ".join(by.get(c, "-") for c in classes) +
              f" | {gain:+.2f} / {fin:+.2f} | {worst:+.2f} | {ms:.2f} / {cpu:.2f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
