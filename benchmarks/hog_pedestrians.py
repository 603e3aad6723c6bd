"""HOG pedestrians on rendered street images (holoscene.sim.people): full-image mode vs hypothesis mode time,
and holoscene's tight boxes vs OpenCV's own detectMultiScale windows (IoU with the true person box).

    PYTHONPATH=python python3 benchmarks/hog_pedestrians.py              # timing + box quality
    PYTHONPATH=python python3 benchmarks/hog_pedestrians.py --measure    # also the model geometry and Platt fit

``--measure`` re-derives the constants compiled into cpp/src/detect/hog.cpp: the tight-box fractions of the
64x128 window (median over the best raw window on each rendered person) and the calibration (Platt scaling:
logistic regression of "tight box IoU >= 0.5 with a person" on the SVM score of every window detect() returns
at a low threshold, plus hypothesis windows on and off the people).
"""
from __future__ import annotations

import argparse
import time

import numpy as np

import holoscene
from holoscene import _core
from holoscene.detect import HOGConfig, HOGPedestrianDetector
from holoscene.sim.people import Person, render_people

H, W = 360, 640


def iou(a, b) -> float:
    iw = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    ih = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = iw * ih
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return inter / union if union > 0 else 0.0


def scenes(n: int, seed: int = 0):
    """``n`` images with one person each, heights 60..150 px, random position, pose and clothes."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        h = float(60 + 90 * i / max(1, n - 1))
        cx = float(rng.uniform(80, W - 80))
        feet = float(rng.uniform(max(h + 10, 0.55 * H), H - 10))
        p = Person(cx=cx, top=feet - h, height=h, stride=float(rng.uniform(0.08, 0.24)),
                   arm_swing=float(rng.uniform(0.0, 0.08)),
                   shirt=tuple(int(v) for v in rng.integers(20, 230, 3)),
                   trousers=tuple(int(v) for v in rng.integers(15, 120, 3)))
        img, boxes = render_people(H, W, [p], seed=seed * 1000 + i)
        out.append((img, boxes[0]))
    return out


def best_match(boxes: np.ndarray, truth) -> tuple[int, float]:
    if len(boxes) == 0:
        return -1, 0.0
    ious = [iou(b, truth) for b in boxes]
    k = int(np.argmax(ious))
    return k, ious[k]


def measure_geometry(data) -> None:
    det = HOGPedestrianDetector(hit_threshold=0.0, min_height=30.0)
    fr = []
    for img, t in data:
        r = det.detect_arrays(img)
        # The best-scoring raw window that overlaps the person (raw windows have IoU ~0.4 with it).
        cand = [k for k in range(len(r)) if iou(r.windows[k], t) >= 0.2]
        if not cand:
            continue
        w = r.windows[max(cand, key=lambda k: r.svm_scores[k])]
        ww, wh = w[2] - w[0], w[3] - w[1]
        fr.append(((t[2] - t[0]) / ww, (t[3] - t[1]) / wh, (0.5 * (t[1] + t[3]) - w[1]) / wh,
                   (0.5 * (t[0] + t[2]) - 0.5 * (w[0] + w[2])) / ww))
    fr = np.array(fr)
    print(f"geometry from {len(fr)} of {len(data)} people (median [25%, 75%]):")
    for j, name in enumerate(["width_fraction", "height_fraction", "center_y_fraction", "center_x_offset"]):
        q = np.percentile(fr[:, j], [50, 25, 75])
        print(f"  {name:18s} {q[0]:.3f} [{q[1]:.3f}, {q[2]:.3f}]")


def fit_calibration(data, empty) -> None:
    det = HOGPedestrianDetector(hit_threshold=-1.0, nms_iou=1.0)
    s, y = [], []
    rng = np.random.default_rng(7)
    for img, t in data:
        r = det.detect_arrays(img)
        for b, v in zip(r.boxes, r.svm_scores):
            s.append(v)
            y.append(iou(b, t) >= 0.5)
        # Hypotheses: the true box, and boxes of the same size elsewhere along the row.
        hyp = [t] + [(t[0] + dx, t[1], t[2] + dx, t[3]) for dx in rng.uniform(-250, 250, 4)
                     if abs(dx) > (t[2] - t[0])]
        sc = det.score_windows(img, np.array(hyp))
        for b, v in zip(hyp, sc.svm_scores):
            s.append(v)
            y.append(iou(b, t) >= 0.5)
    for img in empty:
        r = det.detect_arrays(img)
        s.extend(r.svm_scores)
        y.extend([False] * len(r))
    s, y = np.array(s), np.array(y, dtype=float)
    a, b = 1.0, 0.0  # Newton's method on the logistic log-likelihood
    for _ in range(50):
        p = 1.0 / (1.0 + np.exp(-(a * s + b)))
        g = np.array([np.sum((p - y) * s), np.sum(p - y)])
        wv = p * (1 - p) + 1e-9
        Hm = np.array([[np.sum(wv * s * s), np.sum(wv * s)], [np.sum(wv * s), np.sum(wv)]]) + 1e-6 * np.eye(2)
        step = np.linalg.solve(Hm, g)
        a, b = a - step[0], b - step[1]
        if np.abs(step).max() < 1e-9:
            break
    print(f"Platt fit on {len(s)} windows ({int(y.sum())} positive): slope {a:.3f}, offset {b:.3f} "
          f"(score 0.5 at svm {-b / a:.3f})")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=20, help="rendered people (heights 60..150 px)")
    ap.add_argument("--windows", type=int, default=20, help="candidate windows in hypothesis mode")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--measure", action="store_true", help="also measure the model geometry and calibration")
    args = ap.parse_args()
    holoscene.set_num_threads(args.threads)
    data = scenes(args.n)
    empty = [render_people(H, W, [], seed=500 + k)[0] for k in range(5)]
    if args.measure:
        measure_geometry(data)
        fit_calibration(data, empty)

    det = HOGPedestrianDetector()
    print(f"config: {det.config}")
    # --- time: full image vs hypothesis mode on 640x360 -----------------------------------------------
    img, truth = data[len(data) // 2]
    rng = np.random.default_rng(3)
    hyp = [truth]
    while len(hyp) < args.windows:
        h = rng.uniform(50, 150)
        x0, y1 = rng.uniform(0, W - 0.4 * h), rng.uniform(h, H)
        hyp.append((x0, y1 - h, x0 + 0.4 * h, y1))
    hyp = np.array(hyp)

    def best_time(fn) -> float:
        fn()
        ts = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            fn()
            ts.append(time.perf_counter() - t0)
        return 1000 * min(ts)

    t_full = best_time(lambda: det.detect(img))
    holoscene.set_num_threads(2)
    t_full2 = best_time(lambda: det.detect(img))
    t_hyp2 = best_time(lambda: det.detect_windows(img, hyp))
    holoscene.set_num_threads(args.threads)
    t_hyp = best_time(lambda: det.detect_windows(img, hyp))
    t_cv1 = best_time(lambda: _core.detect.hog_opencv_detect_multiscale(img, 1.0))
    t_cv2 = best_time(lambda: _core.detect.hog_opencv_detect_multiscale(img, det.config.upscale))
    print(f"\ntime on {W}x{H}, {args.threads} thread(s), best of {args.repeat}:")
    print(f"  holoscene full image (upscale {det.config.upscale:g}): {t_full:8.1f} ms")
    print(f"  holoscene hypothesis mode, {len(hyp)} windows:  {t_hyp:8.2f} ms   (ratio full / hypothesis "
          f"{t_full / t_hyp:.0f}x)")
    print(f"  (2 threads: full image {t_full2:.1f} ms, hypothesis mode {t_hyp2:.2f} ms)")
    print(f"  OpenCV detectMultiScale, no upscale:    {t_cv1:8.1f} ms")
    print(f"  OpenCV detectMultiScale, upscale {det.config.upscale:g}:    {t_cv2:8.1f} ms")

    # --- box quality: IoU with the true box ---------------------------------------------------------
    rows = {"holoscene tight box (detect)": [], "holoscene raw window (same detection)": [],
            "OpenCV detectMultiScale, upscale 1": [], f"OpenCV detectMultiScale, upscale {det.config.upscale:g}": [],
            "holoscene hypothesis mode (true box)": []}
    keys = list(rows)
    for img, t in data:
        r = det.detect_arrays(img)
        k, v = best_match(r.boxes, t)
        rows[keys[0]].append(v)
        rows[keys[1]].append(iou(r.windows[k], t) if k >= 0 else 0.0)
        for key, up in ((keys[2], 1.0), (keys[3], det.config.upscale)):
            cv = _core.detect.hog_opencv_detect_multiscale(img, up)
            rows[key].append(best_match(np.asarray(cv["windows"]), t)[1])
        dw = det.detect_windows(img, np.array([t]))
        rows[keys[4]].append(iou(dw[0].box, t) if dw else 0.0)
    fp = sum(len(det.detect(e)) for e in empty)
    fp_cv = sum(len(_core.detect.hog_opencv_detect_multiscale(e, det.config.upscale)["scores"]) for e in empty)
    heights = [t[3] - t[1] for _, t in data]
    print(f"\nIoU with the true box, {len(data)} rendered people {min(heights):.0f}-{max(heights):.0f} px tall "
          f"(best-overlapping output box; 0 = missed):")
    print(f"  {'boxes':48s} {'mean':>6s} {'median':>6s} {'IoU>=0.5':>9s} {'IoU>=0.3':>9s}")
    for key, v in rows.items():
        v = np.array(v)
        print(f"  {key:48s} {v.mean():6.3f} {np.median(v):6.3f} {int((v >= 0.5).sum()):>6d}/{len(v)} "
              f"{int((v >= 0.3).sum()):>6d}/{len(v)}")
    print(f"\nfalse positives on {len(empty)} empty road images: holoscene {fp}, "
          f"OpenCV detectMultiScale (upscale {det.config.upscale:g}, hit 0) {fp_cv}")


if __name__ == "__main__":
    main()
