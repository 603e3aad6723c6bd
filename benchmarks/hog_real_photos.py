#!/usr/bin/env python3
"""HOG pedestrians on real CCTV frames: holoscene's full-image mode (HOGPedestrianDetector.detect) against
OpenCV's own detector (cv::HOGDescriptor::detectMultiScale with the default people SVM, as OpenCV's
peopledetect sample runs it), with the person boxes labelled by hand in tests/data/vtest_people.json.

    python3 benchmarks/hog_real_photos.py [--video /usr/share/doc/opencv-doc/examples/data/vtest.avi]

The frames come from vtest.avi, the clip OpenCV's peopledetect sample reads, shipped by Debian's opencv-doc
package (``apt-get install opencv-doc``); the repository ships only the labels, so this benchmark skips when
the clip is missing. A labelled person is *found* by a detector when one of its boxes overlaps it with IoU >=
0.3 (OpenCV's windows carry a margin, so 0.5 would count it as missing people it plainly found); the IoU
column is the best-overlapping box's IoU (0 when missed). People shorter than 50 px and the 'ignore' groups
count neither way; a box overlapping no labelled person (IoU < 0.3) is a false positive.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import cv2
import numpy as np

from holoscene import _core
from holoscene.detect import HOGPedestrianDetector
from holoscene.detect.evaluate import iou_matrix

LABELS = Path(__file__).resolve().parents[1] / "tests" / "data" / "vtest_people.json"
VIDEO = Path("/usr/share/doc/opencv-doc/examples/data/vtest.avi")


def iou(a, b) -> float:
    return float(iou_matrix(np.asarray(a, float)[None], np.asarray(b, float)[None])[0, 0])


def read_frames(video: Path, indices) -> dict[int, np.ndarray]:
    cap = cv2.VideoCapture(str(video))
    out, i = {}, 0
    wanted = set(indices)
    while wanted - out.keys():
        ok, frame = cap.read()
        if not ok:
            raise OSError(f"{video}: ended before frame {max(wanted)}")
        if i in wanted:
            out[i] = cv2.cvtColor(frame, cv2.COLOR_BGR2RGB)
        i += 1
    return out


def evaluate(boxes: np.ndarray, people: list[dict], min_height: float = 50.0):
    """Per labelled person (not ignored, >= min_height): (height, best IoU); and the false-positive count."""
    scored, fp = [], 0
    for b in boxes:
        if max((iou(b, p["box"]) for p in people), default=0.0) < 0.3:
            fp += 1
    for p in people:
        h = p["box"][3] - p["box"][1]
        if p["ignore"] or h < min_height:
            continue
        best = max((iou(b, p["box"]) for b in boxes), default=0.0)
        scored.append((h, best))
    return scored, fp


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--video", type=Path, default=VIDEO)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--draw", type=Path, help="write each frame with labels (green) and holoscene's boxes (red)")
    args = ap.parse_args()
    if not args.video.is_file():
        print(f"skipped: {args.video} not found (apt-get install opencv-doc)")
        sys.exit(0)
    import holoscene
    holoscene.set_num_threads(args.threads)
    labels = json.loads(LABELS.read_text())
    frames = read_frames(args.video, [int(k) for k in labels["frames"]])
    det = HOGPedestrianDetector()
    det0 = HOGPedestrianDetector(hit_threshold=0.0)  # OpenCV's threshold
    up = det.config.upscale
    methods = {
        "holoscene detect (full image, tight boxes)": lambda img: det.detect_arrays(img).boxes,
        "holoscene detect, hit_threshold 0": lambda img: det0.detect_arrays(img).boxes,
        "holoscene detect, its raw windows": lambda img: det.detect_arrays(img).windows,
        "OpenCV detectMultiScale, no upscale": lambda img: np.array(
            _core.detect.hog_opencv_detect_multiscale(img, 1.0, 0.0)["windows"]).reshape(-1, 4),
        f"OpenCV detectMultiScale, upscale {up:g}": lambda img: np.array(
            _core.detect.hog_opencv_detect_multiscale(img, up, 0.0)["windows"]).reshape(-1, 4),
    }
    res = {}
    for name, fn in methods.items():
        rows, fps, wall, cpu = [], 0, 0.0, 0.0
        for k, img in frames.items():
            w0, c0 = time.perf_counter(), time.process_time()
            boxes = fn(img)
            wall += time.perf_counter() - w0
            cpu += time.process_time() - c0
            scored, fp = evaluate(boxes, labels["frames"][str(k)])
            rows += [(k, i, h, v) for i, (h, v) in enumerate(scored)]
            fps += fp
        res[name] = (rows, fps, 1e3 * wall / len(frames), 1e3 * cpu / len(frames))
    n = len(next(iter(res.values()))[0])
    print(f"# vtest.avi frames {sorted(frames)}: {n} labelled people >= 50 px "
          f"({sum(1 for r in next(iter(res.values()))[0] if r[2] <= 100)} of them 50-100 px), {args.threads} threads")
    print(f"{'boxes':46s} {'found':>6s} {'found 50-100':>12s} {'mean IoU':>9s} {'IoU 50-100':>10s} "
          f"{'IoU>=0.5':>8s} {'FP':>4s} {'ms/frame':>9s} {'cpu ms':>7s}")
    for name, (rows, fps, ms, cpu) in res.items():
        v = np.array([r[3] for r in rows])
        small = np.array([r[2] <= 100 for r in rows])
        print(f"{name:46s} {np.sum(v >= 0.3):>3d}/{len(v):<2d} {np.sum(v[small] >= 0.3):>6d}/{small.sum():<5d} "
              f"{v.mean():9.3f} {v[small].mean():10.3f} {np.sum(v >= 0.5):>8d} {fps:>4d} {ms:9.1f} {cpu:7.1f}")
    ours = np.array([r[3] for r in res["holoscene detect (full image, tight boxes)"][0]])
    for name in [m for m in methods if m.startswith("OpenCV")]:
        cv = np.array([r[3] for r in res[name][0]])
        both = (cv >= 0.3) & (ours >= 0.3)
        print(f"recall relative to {name}: holoscene finds {both.sum()} of the {np.sum(cv >= 0.3)} it finds; "
              f"mean IoU on those: holoscene {ours[both].mean() if both.any() else float('nan'):.3f}, "
              f"OpenCV {cv[both].mean() if both.any() else float('nan'):.3f}")
    if args.draw:
        args.draw.mkdir(parents=True, exist_ok=True)
        for k, img in frames.items():
            vis = cv2.cvtColor(img, cv2.COLOR_RGB2BGR)
            for p in labels["frames"][str(k)]:
                x0, y0, x1, y1 = map(int, p["box"])
                cv2.rectangle(vis, (x0, y0), (x1, y1), (128, 128, 128) if p["ignore"] else (0, 255, 0), 1)
            for b in det.detect_arrays(img).boxes:
                cv2.rectangle(vis, (int(b[0]), int(b[1])), (int(b[2]), int(b[3])), (0, 0, 255), 1)
            cv2.imwrite(str(args.draw / f"vtest_{k}.png"), vis)
    missed = [(r[0], r[1], r[2]) for r, c in zip(res["holoscene detect (full image, tight boxes)"][0],
                                                 res[f"OpenCV detectMultiScale, upscale {up:g}"][0])
              if r[3] < 0.3 <= c[3]]
    print("found by OpenCV (upscaled) but not by holoscene (frame, person, height):", missed)


if __name__ == "__main__":
    main()
