"""The stereo demo: holoscene SGM and v-disparity ground estimation on the Middlebury 2014 Motorcycle pair that
ships in scikit-image, compared side by side with OpenCV's StereoSGBM at the same thread count.

``run_stereo_demo(out_dir)`` writes into ``out_dir``:

* ``disparity.png`` / ``disparity_opencv.png`` colour-mapped disparity (TURBO, black = invalid),
* ``error.png`` error map of holoscene's disparity against the ground truth (blue good ... red bad,
  white = no estimate, black = no ground truth),
* ``v_disparity.png`` the v-disparity image with the fitted ground (floor) line in red,
* ``labels.png`` road (floor, green) / obstacle (red) labels over the left image,
* ``disparity.pfm`` holoscene's disparity as Middlebury PFM,
* ``metrics.md`` and ``metrics.json`` the metrics table, ``demo_config.yaml`` the config used,

and returns the metrics as a dict (other pipelines call it and extend the dict).

Metrics, on the pixels with ground truth: ``density`` = fraction of them with an estimate; ``bad2_valid`` =
fraction of the estimated ones whose error exceeds 2 px; ``bad2_dense`` = the same over all of them after the
KITTI development kit's background interpolation of the missing estimates (each gap of a row takes the smaller,
i.e. farther, of its two bordering disparities). Times are the median of ``repeats`` runs.
"""
from __future__ import annotations

import json
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Literal

import numpy as np

from ..config import Config, option

__all__ = ["StereoDemoConfig", "run_stereo_demo", "disparity_metrics", "fill_background", "opencv_sgbm", "format_metrics_table"]


def fill_background(disparity: np.ndarray) -> np.ndarray:
    """Fill NaN pixels row by row as KITTI's devkit does: a gap takes the minimum of the valid disparities at its
    two ends (the farther, background one); gaps touching the image border take their single neighbour. Rows
    with no valid pixel stay NaN."""
    d = np.asarray(disparity, dtype=np.float32)
    if d.ndim != 2:
        raise ValueError(f"disparity must have shape (H, W), got {d.shape}")
    h, w = d.shape
    valid = np.isfinite(d)
    cols = np.arange(w)
    # index of the nearest valid pixel to the left / right (-1 / w where none)
    left_idx = np.maximum.accumulate(np.where(valid, cols[None, :], -1), axis=1)
    right_idx = np.minimum.accumulate(np.where(valid, cols[None, :], w)[:, ::-1], axis=1)[:, ::-1]
    rows = np.arange(h)[:, None]
    left_val = np.where(left_idx >= 0, d[rows, np.clip(left_idx, 0, w - 1)], np.nan)
    right_val = np.where(right_idx < w, d[rows, np.clip(right_idx, 0, w - 1)], np.nan)
    with np.errstate(invalid="ignore"):
        filled = np.fmin(left_val, right_val)
    return np.where(valid, d, filled).astype(np.float32)


def disparity_metrics(disparity: np.ndarray, ground_truth: np.ndarray, threshold: float = 2.0) -> dict[str, float]:
    """Density, bad-``threshold`` on the estimated pixels, dense bad-``threshold`` (after background fill) and
    mean absolute error, all over the pixels with finite ground truth."""
    est = np.asarray(disparity, dtype=np.float32)
    gt = np.asarray(ground_truth, dtype=np.float32)
    if est.shape != gt.shape or est.ndim != 2:
        raise ValueError(f"disparity and ground_truth must be (H, W) of one shape, got {est.shape} and {gt.shape}")
    gt_ok = np.isfinite(gt)
    n_gt = int(gt_ok.sum())
    if n_gt == 0:
        raise ValueError("ground_truth has no valid pixel")
    both = gt_ok & np.isfinite(est)
    err = np.abs(est[both] - gt[both])
    dense = fill_background(est)
    dense_ok = np.isfinite(dense[gt_ok])
    dense_err = np.where(dense_ok, np.abs(dense[gt_ok] - gt[gt_ok]), np.inf)
    return {
        "density": float(both.sum() / n_gt),
        f"bad{threshold:g}_valid": float((err > threshold).mean()) if err.size else float("nan"),
        f"bad{threshold:g}_dense": float((dense_err > threshold).mean()),
        "mae_valid": float(err.mean()) if err.size else float("nan"),
    }


def opencv_sgbm(left: np.ndarray, right: np.ndarray, min_disparity: int, max_disparity: int, paths: int = 8):
    """OpenCV StereoSGBM with the settings closest to holoscene's defaults (8 paths = MODE_HH, 5x5 blocks,
    P1/P2 = 8/32 x block area, uniqueness 5 %, left-right check 1 px, speckles < 100 px removed);
    returns float32 disparity with NaN = invalid."""
    import cv2

    num = int(math.ceil((max_disparity - min_disparity) / 16.0)) * 16
    block = 5
    cn = 1 if left.ndim == 2 else left.shape[2]
    sgbm = cv2.StereoSGBM_create(
        minDisparity=int(min_disparity),
        numDisparities=num,
        blockSize=block,
        P1=8 * cn * block * block,
        P2=32 * cn * block * block,
        disp12MaxDiff=1,
        uniquenessRatio=5,
        speckleWindowSize=100,
        speckleRange=1,
        mode=cv2.STEREO_SGBM_MODE_HH if paths == 8 else cv2.STEREO_SGBM_MODE_SGBM,
    )
    raw = sgbm.compute(left, right)
    disp = raw.astype(np.float32) / 16.0
    disp[raw < (min_disparity * 16)] = np.nan
    disp[disp >= max_disparity] = np.nan
    return disp


def _median_time(fn: Callable[[], Any], repeats: int) -> tuple[Any, float]:
    times, out = [], None
    for _ in range(max(1, repeats)):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return out, float(np.median(times))


def _pct(x: float | None) -> str:
    return "n/a" if x is None or not math.isfinite(x) else f"{100.0 * x:.2f}"


def format_metrics_table(metrics: dict) -> str:
    """Markdown table (and ground-line summary) of the metrics dict returned by :func:`run_stereo_demo`."""
    lines = [
        f"Stereo demo: {metrics['dataset']} ({metrics['width']}x{metrics['height']}), disparities "
        f"[{metrics['min_disparity']}, {metrics['max_disparity']}), {metrics['paths']} paths, "
        f"{metrics['threads']} thread(s), median of {metrics['repeats']} run(s)",
        "",
        "| method | time [ms] | density on GT [%] | bad-2.0 valid [%] | bad-2.0 dense [%] | MAE valid [px] |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for key in ("holoscene", "opencv"):
        m = metrics[key]
        lines.append(
            f"| {m['method']} | {1000.0 * m['time_s']:.1f} | {_pct(m['density'])} | {_pct(m['bad2_valid'])} | "
            f"{_pct(m['bad2_dense'])} | {m['mae_valid']:.3f} |"
        )
    g = metrics.get("ground")
    lines.append("")
    if g is None:
        lines.append(f"Ground (floor) line: not found: {metrics.get('ground_error')}")
    else:
        lines.append(
            f"Ground line (indoor scene: this is the floor plane) from holoscene's disparity: "
            f"d = {g['slope']:.4f} * v {g['intercept']:+.2f}, horizon row {g['horizon_row']:.1f}, "
            f"{g['votes']} Hough votes, {100.0 * g['inlier_fraction']:.1f} % of the pixels below the horizon on it"
            + (f" ({1000.0 * g['time_s']:.0f} ms)" if "time_s" in g else "")
        )
        if g.get("pitch") is not None:
            lines.append(
                f"Camera over the floor (Middlebury calibration f = {metrics['focal']} px, b = "
                f"{metrics['baseline']} m, cy = {metrics['cy']}, doffs = {metrics['doffs']}): "
                f"pitch {math.degrees(g['pitch']):.2f} deg, height {g['height']:.3f} m"
            )
        gg = metrics.get("ground_gt")
        if gg is not None:
            lines.append(
                f"Same fit on the ground-truth disparity: d = {gg['slope']:.4f} * v {gg['intercept']:+.2f}"
                + (
                    f", pitch {math.degrees(gg['pitch']):.2f} deg, height {gg['height']:.3f} m"
                    if gg.get("pitch") is not None
                    else ""
                )
            )
        lab = metrics.get("labels")
        if lab:
            lines.append(
                f"Labels: floor {_pct(lab['road'])} %, obstacle {_pct(lab['obstacle'])} %, "
                f"unknown {_pct(lab['unknown'])} % of the pixels"
            )
    return "\n".join(lines) + "\n"


@dataclass
class StereoDemoConfig(Config):
    """Settings of :func:`run_stereo_demo` (``holoscene demo``)."""

    paths: Literal[4, 8] = option(8, doc="SGM aggregation paths (OpenCV: 8 = MODE_HH, 4 = MODE_SGBM)")
    repeats: int = option(3, ge=1, doc="timed runs per method; the median is reported")
    label_tolerance: float = option(1.0, gt=0, doc="road/obstacle labelling: disparity tolerance (px) of the ground line")


def run_stereo_demo(out_dir: str | os.PathLike, config: StereoDemoConfig | None = None, *,
                    threads: int | None = None, progress: bool = False, **settings: Any) -> dict:
    """Run the stereo demo, write its files into ``out_dir`` (created if missing) and return the metrics.

    ``config`` (or any of its fields as keywords, overriding it); ``threads``: thread count for both holoscene
    and OpenCV (None: holoscene's current setting). The config used is written to ``demo_config.yaml``."""
    import cv2

    import holoscene
    from holoscene import data
    from holoscene.io.atomic import atomic_write_bytes
    from holoscene.io.disparity import write_pfm
    from holoscene.stereo import SGM
    from holoscene.stereo.ground import OBSTACLE, ROAD, UNKNOWN, estimate_ground, v_disparity
    from holoscene.viz import colorize_disparity, error_map, label_overlay, save_image, v_disparity_image

    cfg = (config or StereoDemoConfig()).updated(settings)
    paths, repeats, label_tolerance = cfg.paths, cfg.repeats, cfg.label_tolerance
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise OSError(f"out_dir: {str(out)!r} exists and is not a directory")
    out.mkdir(parents=True, exist_ok=True)

    stages = ["load", "holoscene SGM", "OpenCV SGBM", "ground", "write"]
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(stages), desc="stereo demo", unit="stage", leave=False)

    def step(name: str) -> None:
        if bar is not None:
            bar.set_postfix_str(name)
            bar.update(1)

    previous_threads = holoscene.get_num_threads()
    previous_cv = cv2.getNumThreads()
    try:
        if threads is not None:
            holoscene.set_num_threads(int(threads))
        n_threads = holoscene.get_num_threads()
        cv2.setNumThreads(n_threads)

        pair = data.stereo_motorcycle()
        left = cv2.cvtColor(pair.left, cv2.COLOR_RGB2GRAY)
        right = cv2.cvtColor(pair.right, cv2.COLOR_RGB2GRAY)
        lo, hi = pair.min_disparity, pair.max_disparity
        step("load")

        sgm = SGM(max_disparity=hi, min_disparity=lo, paths=paths)
        disp, t_holo = _median_time(lambda: sgm.compute(left, right), repeats)
        disp = np.asarray(disp, dtype=np.float32)
        step("holoscene SGM")
        disp_cv, t_cv = _median_time(lambda: opencv_sgbm(left, right, lo, hi, paths), repeats)
        step("OpenCV SGBM")

        h, w = disp.shape
        metrics: dict[str, Any] = {
            "dataset": pair.name,
            "width": w,
            "height": h,
            "min_disparity": lo,
            "max_disparity": hi,
            "paths": paths,
            "threads": n_threads,
            "repeats": repeats,
            "focal": pair.focal,
            "baseline": pair.baseline,
            "cy": pair.cy,
            "doffs": pair.doffs,
            "holoscene": {"method": f"holoscene SGM ({paths} paths)", "time_s": t_holo,
                          **_renamed(disparity_metrics(disp, pair.disparity))},
            "opencv": {"method": f"OpenCV StereoSGBM ({'MODE_HH, 8' if paths == 8 else 'MODE_SGBM, 5'} paths)",
                       "time_s": t_cv, **_renamed(disparity_metrics(disp_cv, pair.disparity))},
        }

        ground = None
        try:
            t0 = time.perf_counter()
            ground = estimate_ground(disp, pair.focal, pair.baseline, pair.cy, doffs=pair.doffs)
            metrics["ground"] = {**_ground_dict(ground), "time_s": time.perf_counter() - t0}
        except ValueError as exc:
            metrics["ground"] = None
            metrics["ground_error"] = str(exc)
        try:
            metrics["ground_gt"] = _ground_dict(
                estimate_ground(pair.disparity, pair.focal, pair.baseline, pair.cy, doffs=pair.doffs)
            )
        except ValueError as exc:  # pragma: no cover - the ground truth has a clear floor
            metrics["ground_gt"] = None
            metrics["ground_gt_error"] = str(exc)
        step("ground")

        save_image(out / "disparity.png", colorize_disparity(disp, lo, hi))
        save_image(out / "disparity_opencv.png", colorize_disparity(disp_cv, lo, hi))
        save_image(out / "error.png", error_map(disp, pair.disparity))
        hist = v_disparity(disp, hi - 1)
        line = (ground.slope, ground.intercept) if ground is not None else None
        save_image(out / "v_disparity.png", v_disparity_image(hist, line))
        if ground is not None:
            labels = ground.label_pixels(disp, tolerance=label_tolerance)
            metrics["labels"] = {
                "tolerance_px": label_tolerance,
                "unknown": float((labels == UNKNOWN).mean()),
                "road": float((labels == ROAD).mean()),
                "obstacle": float((labels == OBSTACLE).mean()),
            }
        else:
            labels = np.zeros(disp.shape, np.uint8)
        save_image(out / "labels.png", label_overlay(pair.left, labels))
        write_pfm(out / "disparity.pfm", disp)
        table = format_metrics_table(metrics)
        atomic_write_bytes(out / "metrics.md", table.encode("utf-8"))
        cfg.dump(out / "demo_config.yaml")
        atomic_write_bytes(out / "metrics.json", (json.dumps(_finite(metrics), indent=2, allow_nan=False) + "\n").encode("utf-8"))
        step("write")
        metrics["table"] = table
        return metrics
    finally:
        if bar is not None:
            bar.close()
        cv2.setNumThreads(previous_cv)
        if threads is not None:
            holoscene.set_num_threads(previous_threads)


def _renamed(m: dict) -> dict:
    return {"density": m["density"], "bad2_valid": m["bad2_valid"], "bad2_dense": m["bad2_dense"],
            "mae_valid": m["mae_valid"]}


def _ground_dict(g) -> dict:
    return {
        "slope": g.slope,
        "intercept": g.intercept,
        "horizon_row": g.horizon_row,
        "pitch": g.pitch,
        "height": g.height,
        "inlier_fraction": g.inlier_fraction,
        "votes": g.votes,
        "doffs": g.doffs,
        "plane": "floor",
    }


def _finite(o):
    """JSON-safe copy: numpy scalars -> Python, non-finite floats -> None."""
    if isinstance(o, dict):
        return {k: _finite(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_finite(v) for v in o]
    if isinstance(o, (np.floating, np.integer)):
        o = o.item()
    if isinstance(o, float) and not math.isfinite(o):
        return None
    return o
