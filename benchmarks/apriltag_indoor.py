"""AprilTag benchmark on rendered indoor RGB-D frames: holoscene.detect.AprilTagDetector (libapriltag)
vs OpenCV's ArUco detector with its AprilTag 36h11 dictionary, same frames, same thread count (1), plus the
cost of generating the indoor sequence itself (ground truth only: the simulator runs no detector) and of
the AprilTag pipeline (holoscene.pipelines.indoor_tags) over it.

    python3 benchmarks/apriltag_indoor.py [--frames 60] [--seed 0] [--repeats 3]

Ground truth: each tag's four black-square corners projected with the GT camera pose; a tag counts as
visible when its four corners are in the image, it faces the camera, its centre pixel shows the tag's object
(instance mask) and its projected side is at least 12 px (holoscene.pipelines.indoor_tags.visible_tags).
Reported: recall over visible tags, detections with a wrong id, corner RMSE (px) of correct detections, median
detection time per frame; and the pose error (translation cm, rotation deg) of each correct detection against
the GT ``T_cam_tag`` = inverse(T_world_cam) T_world_tag (holoscene's detectors estimate it themselves; the
OpenCV peers through solvePnP SOLVEPNP_IPPE_SQUARE on their corners), overall and within 2.5 m."""
from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

import holoscene
from holoscene.detect import AprilTagDetector, apriltag_bitmap, tag_quad_cells
from holoscene.io.tum_rgbd import read_tum_rgbd
from holoscene.pipelines.indoor_tags import load_tags_gt, run_indoor_tags, visible_tags
from holoscene.sim.indoor import generate_indoor


def corner_error(found, gt):
    # Both libraries start the corner list at different corners: best cyclic shift (same winding).
    errs = [np.sqrt(np.mean(np.sum((np.roll(found, k, axis=0) - gt) ** 2, axis=1))) for k in range(4)]
    errs += [np.sqrt(np.mean(np.sum((np.roll(found[::-1], k, axis=0) - gt) ** 2, axis=1))) for k in range(4)]
    return min(errs)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=60)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    holoscene.set_num_threads(2)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "seq"
        t0 = time.perf_counter()
        summary = generate_indoor(out, ["office", "conference_room"], args.frames, args.seed, progress=False)
        gen_s = time.perf_counter() - t0
        t0 = time.perf_counter()
        pipeline = run_indoor_tags(out)  # holoscene.pipelines.indoor_tags: detection + its own evaluation
        pipe_s = time.perf_counter() - t0
        seq = read_tum_rgbd(out)
        tags = load_tags_gt(out)
        graph = json.loads((out / "gt_graph.json").read_text())
        instance_of = {o["id"]: o["attributes"]["instance"] for o in graph["objects"]}
        K, W, H = seq.intrinsics.K, seq.intrinsics.width, seq.intrinsics.height
        frames = []
        for i in range(len(seq)):
            grey = cv2.cvtColor(seq.rgb(i), cv2.COLOR_RGB2GRAY)
            inst = cv2.imread(str(out / "gt" / "instances" / (seq.frames[i].rgb_path.stem + ".png")),
                              cv2.IMREAD_UNCHANGED)
            frames.append((grey, visible_tags(tags, seq.frames[i].T_world_cam, K, W, H, inst, instance_of),
                           np.linalg.inv(seq.frames[i].T_world_cam)))

    first, last = tag_quad_cells("tag36h11")
    quad_of = {t["tag_id"]: t["size"] * (last - first) / apriltag_bitmap("tag36h11", 0).shape[0] for t in tags}
    T_world_tag = {t["tag_id"]: np.asarray(t["T_world_tag"], dtype=float) for t in tags}
    s = 0.5
    square = np.array([[-s, s, 0], [s, s, 0], [s, -s, 0], [-s, -s, 0]])  # libapriltag's corner order, unit quad
    ours = AprilTagDetector("tag36h11", nthreads=1)
    ours_plain = AprilTagDetector("tag36h11", nthreads=1, subpixel=False)
    ours_d2 = AprilTagDetector("tag36h11", nthreads=1, quad_decimate=2.0)
    cv2.setNumThreads(1)
    aruco = cv2.aruco
    params = aruco.DetectorParameters()
    peer = aruco.ArucoDetector(aruco.getPredefinedDictionary(aruco.DICT_APRILTAG_36h11), params)
    params_r = aruco.DetectorParameters()
    params_r.cornerRefinementMethod = aruco.CORNER_REFINE_APRILTAG
    peer_r = aruco.ArucoDetector(aruco.getPredefinedDictionary(aruco.DICT_APRILTAG_36h11), params_r)

    def run_holoscene(det):
        # Pose for a unit quad, then scaled by the tag's own size (a pinhole pose's translation scales with it).
        def f(g):
            out = []
            for d in det.detect(g, tag_size=1.0, K=K):
                T = d.T_cam_tag.copy()
                T[:3, 3] *= quad_of.get(d.id, 1.0)
                out.append((d.id, d.corners, T))
            return out
        return f

    def run_peer(det):
        def f(g):
            corners, ids, _ = det.detectMarkers(g)
            out = []
            for i, c in zip([] if ids is None else ids.ravel(), corners):
                c = c[0].astype(float)
                # ArUco lists the corners TL, TR, BR, BL (clockwise) of its APRILTAG_36h11 codes, which are
                # libapriltag's turned by 180 deg: its TL is libapriltag's BR (measured: 180 deg errors otherwise).
                c = np.roll(c[::-1], 2, axis=0).copy()
                ok, rv, tv = cv2.solvePnP(square * quad_of.get(int(i), 1.0), c, K, None,
                                          flags=cv2.SOLVEPNP_IPPE_SQUARE)
                T = np.eye(4)
                T[:3, :3], T[:3, 3] = cv2.Rodrigues(rv)[0], tv.ravel()
                out.append((int(i), c, T if ok else None))
            return out
        return f

    rows = []
    n_visible = sum(len(v) for _, v, _ in frames)
    for name, fn in (("holoscene (libapriltag 3.3 + subpixel)", run_holoscene(ours)),
                     ("holoscene, subpixel=False", run_holoscene(ours_plain)),
                     ("holoscene, quad_decimate=2", run_holoscene(ours_d2)),
                     ("OpenCV aruco APRILTAG_36h11", run_peer(peer)),
                     ("OpenCV aruco + CORNER_REFINE_APRILTAG", run_peer(peer_r))):
        times, hits, wrong, errs, pose = [], 0, 0, [], []
        for grey, vis, T_cam_world in frames:
            best = []
            for _ in range(args.repeats):
                t = time.perf_counter()
                dets = fn(grey)
                best.append(time.perf_counter() - t)
            times.append(np.median(best))
            for tid, corners, T in dets:
                if tid in vis:
                    hits += 1
                    errs.append(corner_error(np.asarray(corners), vis[tid]))
                    if T is not None:
                        G = T_cam_world @ T_world_tag[tid]
                        pose.append((G[2, 3], np.degrees(np.arccos(np.clip(abs(G[2, 2]), 0, 1))), 100 * np.linalg.norm(T[:3, 3] - G[:3, 3]),
                                     np.degrees(np.linalg.norm(cv2.Rodrigues(T[:3, :3].T @ G[:3, :3])[0]))))
                elif not any(t["tag_id"] == tid for t in tags):
                    wrong += 1
        rows.append((name, hits, wrong, float(np.median(errs)) if errs else float("nan"),
                     float(np.mean(errs)) if errs else float("nan"), 1e3 * float(np.median(times)),
                     np.array(pose).reshape(-1, 4)))
    print(f"indoor sequence: {summary['frames']} frames 640x480, {summary['apriltags']} tags in the world, "
          f"{n_visible} visible tag instances; generated in {gen_s:.1f} s (2 threads)")
    ev = pipeline.evaluation
    print(f"holoscene.pipelines.indoor_tags over the sequence: {ev['found']}/{ev['visible']} visible tags found "
          f"(recall {ev['recall']}), {ev['wrong_ids']} wrong ids, {pipeline.n_detections} detections, "
          f"{pipe_s:.1f} s including PNG reading")
    print(f"{'detector':40s} {'recall':>8s} {'wrong id':>9s} {'corner err med/mean px':>23s} {'ms/frame':>9s}")
    for name, hits, wrong, med, mean, ms, _ in rows:
        print(f"{name:40s} {hits / max(n_visible, 1):8.3f} {wrong:9d} {med:11.2f} / {mean:5.2f}     {ms:9.1f}")
    print(f"\npose error of the correct detections: translation cm, rotation deg (median / max)")
    print(f"{'detector':40s} {'range, tilt deg':>20s} {'n':>4s} {'t err cm':>15s} {'rot err deg':>15s}")
    for name, *_, pose in rows:
        near = pose[:, 0] <= 2.5
        for label, m in (("all", np.ones(len(pose), bool)), ("<= 2.5 m", near),
                         ("<= 2.5 m, tilt < 60", near & (pose[:, 1] < 60)),
                         ("<= 2.5 m, tilt >= 60", near & (pose[:, 1] >= 60))):
            p = pose[m]
            if len(p):
                print(f"{name:40s} {label:>20s} {len(p):4d} {np.median(p[:, 2]):6.2f} / {p[:, 2].max():6.2f} "
                      f"{np.median(p[:, 3]):6.2f} / {p[:, 3].max():6.2f}")


if __name__ == "__main__":
    main()
