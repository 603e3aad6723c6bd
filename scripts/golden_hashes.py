#!/usr/bin/env python3
"""SHA-256 of holoscene's deterministic outputs, to prove that a refactor moved code without changing results.

    python3 scripts/golden_hashes.py OUT.json              # after `make install` (or PYTHONPATH=python)
    python3 scripts/golden_hashes.py OUT.json --compare BEFORE.json

Covers: the demo's images and PFM (timing files excluded), SGM disparities of the Motorcycle pair at several
settings, the ground fit, laser-map on the real Malaga log (trajectory + map), and small street / indoor
simulations (every file except the config dumps, whose layout may change, and wall-clock timings).
"""
from __future__ import annotations

import argparse
import hashlib
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
MALAGA = ROOT / "tests" / "data" / "malaga_localization_demo.carmen.log"
SKIP_NAMES = {"metrics.md", "metrics.json", "sim_config.json", "config.json", "laser_map_config.yaml",
              "demo_config.yaml", "summary.json"}


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _tree(d: Path, prefix: str, out: dict) -> None:
    for p in sorted(d.rglob("*")):
        if p.is_file() and p.name not in SKIP_NAMES and not p.name.endswith(".config.yaml"):
            out[f"{prefix}/{p.relative_to(d)}"] = _sha(p.read_bytes())


def _cli(*args: str) -> None:
    subprocess.run([sys.executable, "-m", "holoscene", "--threads", "2", *args], check=True,
                   stdout=subprocess.DEVNULL)


def collect(work: Path) -> dict:
    import holoscene
    from holoscene.stereo import SGM, estimate_ground
    from skimage import data

    holoscene.set_num_threads(2)
    out: dict = {}
    left, right, _ = data.stereo_motorcycle()
    grey = [np.ascontiguousarray((np.asarray(im, np.float64) @ [0.299, 0.587, 0.114]).round().astype(np.uint8))
            for im in (left, right)]
    for kw in ({}, {"max_disparity": 64}, {"max_disparity": 64, "paths": 4}, {"max_disparity": 64, "fill": True},
               {"max_disparity": 96, "min_disparity": -16}, {"max_disparity": 128, "fill": True}):
        disp = SGM(**kw).compute(*grey)
        out["sgm/" + ",".join(f"{k}={v}" for k, v in kw.items())] = _sha(disp.tobytes())
        if kw == {"max_disparity": 64}:
            g = estimate_ground(disp, focal=3979.911, baseline=0.193, cy=250.0)
            out["ground/motorcycle"] = repr((g.slope, g.intercept, g.pitch, g.height, g.votes))
    # the stereo part of the demo (its report embeds timings); keys as before the report existed
    _cli("demo", "--out", str(work / "demo"), "--parts", "stereo", "--repeats", "1", "--quiet")
    _tree(work / "demo" / "stereo", "demo", out)
    if MALAGA.exists():
        _cli("laser-map", str(MALAGA), "--out", str(work / "laser"), "--no-progress")
        _tree(work / "laser", "laser-map", out)
    _cli("sim", "street", "--frames", "3", "--seed", "5", "--out", str(work / "street"), "--no-progress")
    _tree(work / "street", "sim-street", out)
    _cli("sim", "indoor", "--frames", "4", "--seed", "3", "--out", str(work / "indoor"), "--no-progress")
    _tree(work / "indoor", "sim-indoor", out)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", help="JSON file to write the hashes to")
    ap.add_argument("--compare", metavar="BEFORE", help="a previous output: list every difference, exit 1 if any")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        hashes = collect(Path(tmp))
    Path(args.out).write_text(json.dumps(hashes, indent=1, sort_keys=True) + "\n")
    print(f"{len(hashes)} outputs hashed -> {args.out}")
    if args.compare:
        before = json.loads(Path(args.compare).read_text())
        diff = sorted(k for k in set(before) | set(hashes) if before.get(k) != hashes.get(k))
        for k in diff:
            print(f"DIFFERS: {k}")
        print(f"{len(before) - len([k for k in diff if k in before])}/{len(before)} identical")
        return 1 if diff else 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
