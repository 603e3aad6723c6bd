"""Run every fuzz harness (or the named ones) under atheris for a set time; print and save the executed
cases per harness. ``python fuzz/run.py --seconds 60 [pfm sgm ...]`` (``make fuzz`` runs them all).

Each harness runs in its own process on a working corpus in ``build/fuzz/corpus/<name>`` seeded from
``fuzz/corpus/<name>`` (the seeds in the repository are never modified); crashes, hangs (``-timeout``) and
out-of-memory (``-rss_limit_mb``) leave their input in ``build/fuzz/artifacts/``. Exit code 1 if any
harness found something.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent


def harnesses() -> list[str]:
    return sorted(p.stem[len("fuzz_"):] for p in HERE.glob("fuzz_*.py"))


def run_one(name: str, seconds: float, work: Path, timeout: int, rss_mb: int) -> dict:
    corpus = work / "corpus" / name
    corpus.mkdir(parents=True, exist_ok=True)
    artifacts = work / "artifacts"
    artifacts.mkdir(parents=True, exist_ok=True)
    cmd = [sys.executable, str(HERE / f"fuzz_{name}.py"), str(corpus), str(HERE / "corpus" / name),
           f"-max_total_time={int(seconds)}", f"-timeout={timeout}", f"-rss_limit_mb={rss_mb}",
           "-print_final_stats=1", f"-artifact_prefix={artifacts}/{name}-", "-close_fd_mask=1"]
    env = {**os.environ, "PYTHONPATH": str(ROOT / "python"), "HOLOSCENE_MEMORY_LIMIT": "1G",
           "HOLOSCENE_FUZZING": "1"}
    t0 = time.time()
    p = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=seconds + 600)
    out = p.stdout + p.stderr
    m = re.search(r"stat::number_of_executed_units:\s*(\d+)", out)
    runs = int(m.group(1)) if m else int((re.findall(r"#(\d+)\s", out) or ["0"])[-1])
    cov = re.findall(r"cov: (\d+)", out)
    found = p.returncode != 0
    res = {"harness": name, "cases": runs, "seconds": round(time.time() - t0, 1), "coverage": int(cov[-1]) if cov else 0,
           "corpus": len(list(corpus.iterdir())), "returncode": p.returncode, "found": found}
    if found:
        res["log_tail"] = out[-3000:]
    return res


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="*", help="harnesses to run (default: all)")
    ap.add_argument("--seconds", type=float, default=60.0, help="time per harness")
    ap.add_argument("--timeout", type=int, default=20, help="seconds one input may take (a hang otherwise)")
    ap.add_argument("--rss-mb", type=int, default=3072, help="memory one harness process may use")
    ap.add_argument("--work", default=str(ROOT / "build" / "fuzz"), help="working corpora, artifacts, results")
    ap.add_argument("--fresh", action="store_true", help="start from the seeds only (drop the working corpora)")
    args = ap.parse_args(argv)
    names = args.names or harnesses()
    unknown = sorted(set(names) - set(harnesses()))
    if unknown:
        ap.error(f"unknown harness(es) {', '.join(unknown)}; have {', '.join(harnesses())}")
    work = Path(args.work)
    if args.fresh:
        shutil.rmtree(work / "corpus", ignore_errors=True)
    results = []
    for name in names:
        r = run_one(name, args.seconds, work, args.timeout, args.rss_mb)
        results.append(r)
        print(f"{name:12s} {r['cases']:9d} cases in {r['seconds']:6.1f} s, coverage {r['coverage']:5d}, "
              f"corpus {r['corpus']:4d}  {'FOUND (see build/fuzz/artifacts)' if r['found'] else 'clean'}",
              flush=True)
        if r["found"]:
            print(r["log_tail"], file=sys.stderr)
    total = sum(r["cases"] for r in results)
    print(f"total {total} cases, {sum(r['found'] for r in results)} harness(es) with findings")
    work.mkdir(parents=True, exist_ok=True)
    (work / "results.json").write_text(json.dumps({"date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
                                                   "seconds_per_harness": args.seconds, "total_cases": total,
                                                   "results": results}, indent=1) + "\n")
    return 1 if any(r["found"] for r in results) else 0


if __name__ == "__main__":
    sys.exit(main())
