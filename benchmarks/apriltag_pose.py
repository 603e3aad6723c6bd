#!/usr/bin/env python3
"""AprilTag pose accuracy at 2 m: renderings (holoscene.sim.tags.render_tag_image, area-sampled) of a 0.2 m tag
at random poses (tilt 0-60 deg, any roll, off-centre), per family, split into near-frontal (tilt < 15 deg) and
oblique views, plus as many grazing views (60-78 deg between the tag's normal and the line of sight, the
quad 10-20 px across its foreshortened axis); libapriltag's own pose (``subpixel=False``) against the sub-pixel refinement (ECC alignment of
the bitmap, IPPE + LM on all grid corners, holoscene.detect.apriltag_refine), on the clean render and on a
blurred, noisy copy (Gaussian sigma 0.8 px, noise sigma 2 grey levels).

    python3 benchmarks/apriltag_pose.py [--poses 60] [--seed 0]
"""
from __future__ import annotations

import argparse
import time

import cv2
import numpy as np

from holoscene.detect import AprilTagDetector
from holoscene.sim.tags import render_tag_image


def _rot(v) -> np.ndarray:
    return cv2.Rodrigues(np.asarray(v, np.float64))[0]


def pose_error(E: np.ndarray, T: np.ndarray) -> tuple[float, float]:
    """(translation error in cm, rotation error in degrees) of estimate ``E`` against truth ``T``."""
    return (100 * float(np.linalg.norm(E[:3, 3] - T[:3, 3])),
            float(np.degrees(np.linalg.norm(cv2.Rodrigues(E[:3, :3].T @ T[:3, :3])[0]))))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--poses", type=int, default=60)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    cv2.setNumThreads(1)
    K = np.array([[525.0, 0, 319.5], [0, 525.0, 239.5], [0, 0, 1]])
    print(f"# tag 0.2 m at 2 m, 640x480, f = 525 px, {args.poses} random poses per family, seed {args.seed}")
    print("family            image   pose                views           n  found  t err cm (median / max)"
          "  rot err deg (median / max)  ms/tag")
    for family in ("tag36h11", "tagStandard41h12"):
        rng = np.random.default_rng(args.seed)
        dets = {"libapriltag": AprilTagDetector(family, subpixel=False), "subpixel": AprilTagDetector(family)}
        rows = {(img, name): [] for img in ("clean", "blurred") for name in dets}
        times = {name: [] for name in dets}
        for k in range(2 * args.poses):
            grazing = k >= args.poses
            tilt = np.radians(rng.uniform(60, 78) if grazing else rng.uniform(0, 60))
            az, roll = rng.uniform(0, 2 * np.pi), rng.uniform(-np.pi, np.pi)
            T = np.eye(4)
            T[:3, 3] = [rng.uniform(-0.4, 0.4), rng.uniform(-0.3, 0.3), 2.0]
            # tilt about the line of sight (the grazing views' angle is the one the image foreshortens by)
            los = T[:3, 3] / np.linalg.norm(T[:3, 3])
            axis = np.cross([0.0, 0.0, 1.0], los)
            R0 = _rot(axis / np.linalg.norm(axis) * np.arccos(los[2])) if grazing else np.eye(3)
            T[:3, :3] = R0 @ _rot([0, 0, roll]) @ _rot([tilt * np.cos(az), tilt * np.sin(az), 0])
            clean = render_tag_image(family, 5, 0.2, T, K)
            blurred = np.clip(cv2.GaussianBlur(clean, (0, 0), 0.8) + rng.normal(0, 2, clean.shape), 0, 255)
            for img_name, img in (("clean", clean), ("blurred", blurred.astype(np.uint8))):
                for name, det in dets.items():
                    t0 = time.process_time()
                    found = det.detect(img, tag_size=0.2, K=K)
                    times[name].append(time.process_time() - t0)
                    ok = len(found) == 1 and found[0].id == 5
                    rows[img_name, name].append((np.degrees(tilt),) + (pose_error(found[0].T_cam_tag, T) if ok
                                                                         else (np.nan, np.nan)))
        for (img_name, name), rr in rows.items():
            r = np.array(rr)
            for view, m in (("tilt < 15 deg", r[:, 0] < 15), ("tilt 15-60 deg", (r[:, 0] >= 15) & (r[:, 0] < 60)),
                            ("view 60-78 deg", r[:, 0] >= 60)):
                ok = m & np.isfinite(r[:, 1])
                print(f"{family:<17} {img_name:<7} {name:<19} {view:<15} {m.sum():>3} {ok.sum():>6}  "
                      f"{np.median(r[ok, 1]):>8.2f} / {r[ok, 1].max():<8.2f}       {np.median(r[ok, 2]):>8.2f} / "
                      f"{r[ok, 2].max():<8.2f}  {1e3 * np.median(times[name]):6.1f}")


if __name__ == "__main__":
    main()
