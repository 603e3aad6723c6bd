"""Scene graph benchmark (the seed's Table II) on simulated apartments the code was not developed on.

    python3 benchmarks/scenegraph_indoor.py [--seeds 9001,9002,9003] [--frames 240] [--data DIR]

Per seed: ``holoscene sim indoor --rooms kitchen,office,living_room --trajectory explore`` (generated into DIR/seq<seed> when
missing), then the base / base_map / full ablation against the sequence's gt_graph.json with GT poses
(:func:`holoscene.pipelines.eval_scenegraph.run_eval_scenegraph`; matching documented in
holoscene.scenegraph.evaluate), scored against all GT objects and against the GT objects the detector found at
least once. Speed: ms per 640x480 frame of the scene graph stages (3D boxes, extraction, keyframe group filter;
images decoded, no detector) - the median of the per-sequence values. Odometry (GT poses withheld): holoscene's
RGB-D odometry (OpenCV contrib rgbd, depth ICP, keyframes) and, when installed, Open3D's RGB-D odometry (hybrid
term, frame to frame) on the first ``--odometry-frames`` frames: RMSE ATE after rigid alignment and ms per frame.
"""
from __future__ import annotations

import argparse
import json
import logging
import statistics
import time
from pathlib import Path

import numpy as np

import holoscene
from holoscene.io.tum_rgbd import read_tum_rgbd
from holoscene.pipelines.eval_scenegraph import ate_rmse, run_eval_scenegraph
from holoscene.rgbd import RgbdOdometry
from holoscene.sim.indoor import IndoorConfig, generate_indoor

ROOMS = ["kitchen", "office", "living_room"]


def odometry_holoscene(seq, n: int) -> tuple[np.ndarray, float]:
    odo = RgbdOdometry(seq.intrinsics.K)
    T0 = seq.frames[0].T_world_cam
    frames = [(seq.rgb(i), seq.depth(i)) for i in range(n)]
    t0 = time.perf_counter()
    pos = np.array([(T0 @ odo.track(c, d))[:3, 3] for c, d in frames])
    return pos, 1000 * (time.perf_counter() - t0) / n


def odometry_open3d(seq, n: int) -> tuple[np.ndarray, float] | None:
    try:
        import open3d as o3d
    except ImportError:
        return None
    intr = seq.intrinsics
    pin = o3d.camera.PinholeCameraIntrinsic(intr.width, intr.height, intr.fx, intr.fy, intr.cx, intr.cy)
    images = []
    for i in range(n):
        d = np.nan_to_num(seq.depth(i), nan=0.0).astype(np.float32)
        images.append(o3d.geometry.RGBDImage.create_from_color_and_depth(
            o3d.geometry.Image(np.ascontiguousarray(seq.rgb(i))), o3d.geometry.Image(d), depth_scale=1.0,
            depth_trunc=6.0, convert_rgb_to_intensity=True))
    opt = o3d.pipelines.odometry.OdometryOption()
    T = seq.frames[0].T_world_cam.copy()
    pos = [T[:3, 3].copy()]
    t0 = time.perf_counter()
    for i in range(1, n):
        ok, T_prev_cur, _ = o3d.pipelines.odometry.compute_rgbd_odometry(
            images[i], images[i - 1], pin, np.eye(4), o3d.pipelines.odometry.RGBDOdometryJacobianFromHybridTerm(), opt)
        if ok:
            T = T @ T_prev_cur
        pos.append(T[:3, 3].copy())
    return np.array(pos), 1000 * (time.perf_counter() - t0) / max(n - 1, 1)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="9001,9002,9003")
    ap.add_argument("--frames", type=int, default=240)
    ap.add_argument("--trajectory", default="explore", choices=("explore", "furniture", "scan"),
                    help="the simulator's camera path (explore since 2026-12-24; furniture = the earlier figures)")
    ap.add_argument("--odometry-frames", type=int, default=60)
    ap.add_argument("--data", default="out/bench_scenegraph", help="where the sequences are (or are generated)")
    ap.add_argument("--json", default=None, help="write all figures here")
    args = ap.parse_args()
    logging.basicConfig(level=logging.ERROR)
    holoscene.set_num_threads(2)
    seeds = [int(s) for s in args.seeds.split(",")]
    rows, odo_rows = [], []
    for seed in seeds:
        d = Path(args.data) / f"seq{seed}"
        if not (d / "gt_graph.json").is_file():
            generate_indoor(d, ROOMS, args.frames, seed, progress=False,
                            config=IndoorConfig(trajectory=args.trajectory))
        m = run_eval_scenegraph(d, progress=False)
        rows.append((seed, m))
        seq = read_tum_rgbd(d)
        n = min(args.odometry_frames, len(seq))
        gt = np.array([seq.frames[i].T_world_cam[:3, 3] for i in range(n)])
        path = float(np.linalg.norm(np.diff(gt, axis=0), axis=1).sum())
        hp, hms = odometry_holoscene(seq, n)
        o = odometry_open3d(seq, n)
        odo_rows.append((seed, n, path, ate_rmse(hp, gt), hms, None if o is None else ate_rmse(o[0], gt),
                         None if o is None else o[1]))
    print("| seed | set | variant | object P | object R | object F1 | relation P | relation R | relation F1 |")
    print("|---|---|---|---|---|---|---|---|---|")
    means: dict = {}
    for seed, m in rows:
        for label, block in (("all GT", m), ("GT in view", m.get("visible")),
                             ("GT seen by the detector", m.get("observed"))):
            if block is None:
                continue
            for v in ("base", "base_map", "full"):
                o, r = block[v]["object"], block[v]["relation"]
                means.setdefault((label, v), []).append((o["f1"], r["f1"]))
                print(f"| {seed} | {label} | {v} | {o['precision']:.3f} | {o['recall']:.3f} | {o['f1']:.3f} | "
                      f"{r['precision']:.3f} | {r['recall']:.3f} | {r['f1']:.3f} |")
    print()
    print("| set | variant | mean object F1 | mean relation F1 |")
    print("|---|---|---|---|")
    for (label, v), vals in means.items():
        print(f"| {label} | {v} | {np.mean([a for a, _ in vals]):.3f} | {np.mean([b for _, b in vals]):.3f} |")
    ms = statistics.median(m["ms_per_frame"] for _, m in rows)
    ms_total = statistics.median(m["ms_per_frame_total"] for _, m in rows)
    print(f"\nscene graph stages: median {ms:.1f} ms per 640x480 frame ({1000 / ms:.1f} fps); "
          f"{ms_total:.1f} ms with PNG decoding; 2 threads")
    print("\n| seed | frames | path (m) | holoscene ATE (m) | holoscene ms/frame | Open3D ATE (m) | Open3D ms/frame |")
    print("|---|---|---|---|---|---|---|")
    for seed, n, path, ha, hms, oa, oms in odo_rows:
        o_txt = "n/a | n/a" if oa is None else f"{oa:.4f} | {oms:.1f}"
        print(f"| {seed} | {n} | {path:.2f} | {ha:.4f} | {hms:.1f} | {o_txt} |")
    if args.json:
        Path(args.json).write_text(json.dumps({"rows": [{"seed": s, **m} for s, m in rows],
                                               "odometry": odo_rows}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
