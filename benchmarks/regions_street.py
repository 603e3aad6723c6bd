"""Scene regions (holoscene.detect.regions) on held-out rendered street frames: per-class pixel IoU, region AP
(IoU 0.5), pixel accuracy and ms/frame of the shipped model with the GT disparity, with SGM's disparity of the
rendered pair, and without disparity, against a
geometric peer measured in the same run (road = pixels on the fitted v-disparity ground line, sky = invalid
disparity above the horizon; the seed's rule for those two classes).

    PYTHONPATH=python python3 benchmarks/regions_street.py --seeds 501,502,503,504 --frames 9 --step 4
"""
from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace

import numpy as np

from holoscene.detect.regions import LABELS, RegionDetector
from holoscene.detect.regions_train import evaluate_regions, render_region_frames
from holoscene.detect.regions import _try_ground
from holoscene.stereo import SGM


def geometric_peer(frames) -> dict:
    """IoU of road / sky from the ground line alone, and its ms/frame (ground fit + labelling)."""
    cls = {"road": LABELS.index("road"), "sky": LABELS.index("sky")}
    inter = {k: 0 for k in cls}
    union = {k: 0 for k in cls}
    secs = 0.0
    for fr in frames:
        t0 = time.perf_counter()
        g = _try_ground(fr.disparity)
        d = fr.disparity
        H = d.shape[0]
        rows = np.arange(H)[:, None]
        road = np.zeros(d.shape, bool) if g is None else (g.label_pixels(np.where(d > 0, d, np.nan)) == 1)
        horizon = H / 2 if g is None else g.horizon_row
        sky = ~np.isfinite(d) & (rows < horizon)
        secs += time.perf_counter() - t0
        for k, pred in (("road", road), ("sky", sky)):
            gt = fr.labels == cls[k]
            inter[k] += int((pred & gt).sum())
            union[k] += int((pred | gt).sum())
    return {"iou": {k: round(inter[k] / max(union[k], 1), 4) for k in cls},
            "ms_per_frame": round(1000 * secs / len(frames), 2)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="501,502,503,504")
    ap.add_argument("--frames", type=int, default=9)
    ap.add_argument("--step", type=int, default=4)
    ap.add_argument("--max-disp", type=int, default=128, help="SGM disparity range for the stereo_sgm run")
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    seeds = [int(s) for s in a.seeds.split(",")]
    det = RegionDetector.load_default()
    assert not set(seeds) & set(det.classifier.meta["seeds"]), "benchmark seeds must be held out"
    frames = render_region_frames(seeds, a.frames, a.step)
    det.detect(frames[0].image, frames[0].disparity)  # warm-up
    sgm = SGM(max_disparity=a.max_disp)
    t0 = time.perf_counter()
    sgm_frames = [replace(fr, disparity=sgm.compute(fr.image, fr.right)) for fr in frames]
    sgm_ms = 1000 * (time.perf_counter() - t0) / len(frames)
    out = {"frames": len(frames), "seeds": seeds,
           "stereo": evaluate_regions(det, frames, use_disparity=True),
           "stereo_sgm": {**evaluate_regions(det, sgm_frames, use_disparity=True), "sgm_ms_per_frame": round(sgm_ms, 1)},
           "monocular": evaluate_regions(det, frames, use_disparity=False),
           "geometric_peer": geometric_peer(frames)}
    print(json.dumps(out, indent=1))
    if a.json:
        from pathlib import Path

        Path(a.json).write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
