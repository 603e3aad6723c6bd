#!/usr/bin/env python3
"""How SGM's neighbour support (``lr_support``) trades density for accuracy, on several data sets at once.

For each ``lr_support`` value (0 = off, the default before issue 14): density, bad-2.0 on the valid pixels and
dense bad-2.0 (invalid pixels count as bad) where the ground truth is valid, on Middlebury 2014 Motorcycle
(scikit-image; full size and a half-size copy, GT scaled) and on simulated streets (``holoscene sim street``,
exact GT, columns left of max_disparity excluded), every other setting at its default.

    python3 benchmarks/stereo_dense_policy.py [--support 0 4 5 6 7 8] [--seeds 3 7] [--frames 8] [--threads 1]
"""
from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import cv2
import numpy as np
import skimage.data

sys.path.insert(0, str(Path(__file__).resolve().parent))
from stereo_middlebury import evaluate  # noqa: E402

import holoscene  # noqa: E402
from holoscene.io.disparity import read_disparity  # noqa: E402
from holoscene.sim.street import StreetConfig, generate_street  # noqa: E402
from holoscene.stereo import SGM  # noqa: E402


def motorcycle(scale: float):
    left, right, gt = skimage.data.stereo_motorcycle()
    left, right = (cv2.cvtColor(im, cv2.COLOR_RGB2GRAY) for im in (left, right))
    if scale != 1.0:
        size = (int(left.shape[1] * scale), int(left.shape[0] * scale))
        left, right = (cv2.resize(im, size, interpolation=cv2.INTER_AREA) for im in (left, right))
        gt = cv2.resize(np.where(np.isfinite(gt), gt, np.nan).astype(np.float32), size,
                        interpolation=cv2.INTER_NEAREST) * scale
    return [(left, right, np.where(np.isfinite(gt), gt, np.nan))]


def street(seed: int, frames: int, max_disp: int):
    out = Path(tempfile.mkdtemp(prefix="holoscene-street-"))
    generate_street(out, StreetConfig(frames=frames, seed=seed), progress=False)
    pairs = []
    for k in range(frames):
        left, right = (cv2.imread(str(out / d / f"{k:06d}.png"), cv2.IMREAD_GRAYSCALE) for d in ("image_2", "image_3"))
        gt = read_disparity(out / "disp_gt" / f"{k:06d}.png")
        gt[:, :max_disp] = np.nan  # no method can match left of max_disp
        pairs.append((left, right, gt))
    return pairs


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--support", type=int, nargs="+", default=[0, 4, 5, 6, 7, 8])
    ap.add_argument("--seeds", type=int, nargs="+", default=[3, 7])
    ap.add_argument("--frames", type=int, default=8)
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args()
    holoscene.set_num_threads(args.threads)
    sets = {"Motorcycle D64": (motorcycle(1.0), 64), "Motorcycle/2 D32": (motorcycle(0.5), 32),
            "Motorcycle D128": (motorcycle(1.0), 128)}
    for s in args.seeds:
        sets[f"street seed {s} D128"] = (street(s, args.frames, 128), 128)
    print("| lr_support | " + " | ".join(sets) + " |")
    print("|---|" + "---|" * len(sets))
    print("| | " + " | ".join("density / bad-2.0 valid / dense" for _ in sets) + " |")
    for n in args.support:
        cells = []
        for pairs, d in sets.values():
            sgm = SGM(max_disparity=d, lr_support=n)
            e = np.mean([evaluate(sgm.compute(left, right), gt) for left, right, gt in pairs], axis=0)
            cells.append(f"{e[0]:.3f} / {e[1]:.4f} / {e[2]:.4f}")
        print(f"| {n} | " + " | ".join(cells) + " |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
