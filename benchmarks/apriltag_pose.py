#!/usr/bin/env python3
"""AprilTag pose accuracy at 2 m: exact renderings (holoscene.sim.tags.render_tag_image) of a 0.2 m tag at random
poses (tilt 0-60 deg, any roll, off-centre), libapriltag's pose (holoscene.detect.AprilTagDetector) against the
truth, per family, split into near-frontal (tilt < 15 deg) and oblique views.

    python3 benchmarks/apriltag_pose.py [--poses 60] [--seed 0]
"""
from __future__ import annotations

import argparse

import cv2
import numpy as np

from holoscene.detect import AprilTagDetector
from holoscene.sim.tags import render_tag_image


def _rot(v) -> np.ndarray:
    return cv2.Rodrigues(np.asarray(v, np.float64))[0]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--poses", type=int, default=60)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    K = np.array([[525.0, 0, 319.5], [0, 525.0, 239.5], [0, 0, 1]])
    print(f"# tag 0.2 m at 2 m, 640x480, f = 525 px, {args.poses} random poses per family, seed {args.seed}")
    print("family            views           n  found  t err cm (median / max)  rot err deg (median / max)")
    for family in ("tag36h11", "tagStandard41h12"):
        rng = np.random.default_rng(args.seed)
        det = AprilTagDetector(family)
        rows = []
        for _ in range(args.poses):
            tilt, az, roll = np.radians(rng.uniform(0, 60)), rng.uniform(0, 2 * np.pi), rng.uniform(-np.pi, np.pi)
            T = np.eye(4)
            T[:3, :3] = _rot([0, 0, roll]) @ _rot([tilt * np.cos(az), tilt * np.sin(az), 0])
            T[:3, 3] = [rng.uniform(-0.4, 0.4), rng.uniform(-0.3, 0.3), 2.0]
            found = det.detect(render_tag_image(family, 5, 0.2, T, K), tag_size=0.2, K=K)
            if len(found) != 1 or found[0].id != 5:
                rows.append((np.degrees(tilt), np.nan, np.nan))
                continue
            E = found[0].T_cam_tag
            rows.append((np.degrees(tilt), 100 * np.linalg.norm(E[:3, 3] - T[:3, 3]),
                         np.degrees(np.linalg.norm(cv2.Rodrigues(E[:3, :3].T @ T[:3, :3])[0]))))
        r = np.array(rows)
        for name, m in (("tilt < 15 deg", r[:, 0] < 15), ("tilt 15-60 deg", r[:, 0] >= 15)):
            ok = m & np.isfinite(r[:, 1])
            print(f"{family:<17} {name:<15} {m.sum():>3} {ok.sum():>6}  {np.median(r[ok, 1]):>8.2f} / {r[ok, 1].max():<8.2f}"
                  f"       {np.median(r[ok, 2]):>8.2f} / {r[ok, 2].max():.2f}")


if __name__ == "__main__":
    main()
