"""AprilTag benchmark on rendered indoor RGB-D frames: holoscene.detect.AprilTagDetector (libapriltag)
vs OpenCV's ArUco detector with its AprilTag 36h11 dictionary, same frames, same thread count (1), plus the
cost of generating the indoor sequence itself (ground truth only: the simulator runs no detector) and of
the AprilTag pipeline (holoscene.pipelines.indoor_tags) over it.

    python3 benchmarks/apriltag_indoor.py [--frames 60] [--seed 0] [--repeats 3]

Ground truth: each tag's four black-square corners projected with the GT camera pose; a tag counts as
visible when its four corners are in the image, it faces the camera, its centre pixel shows the tag's object
(instance mask) and its projected side is at least 12 px (holoscene.pipelines.indoor_tags.visible_tags).
Reported: recall over visible tags, detections with a wrong id, corner RMSE (px) of correct detections, median
detection time per frame."""
from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

import holoscene
from holoscene.detect import AprilTagDetector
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
            frames.append((grey, visible_tags(tags, seq.frames[i].T_world_cam, K, W, H, inst, instance_of)))

    ours = AprilTagDetector("tag36h11", nthreads=1)
    ours_d2 = AprilTagDetector("tag36h11", nthreads=1, quad_decimate=2.0)
    cv2.setNumThreads(1)
    aruco = cv2.aruco
    params = aruco.DetectorParameters()
    peer = aruco.ArucoDetector(aruco.getPredefinedDictionary(aruco.DICT_APRILTAG_36h11), params)
    params_r = aruco.DetectorParameters()
    params_r.cornerRefinementMethod = aruco.CORNER_REFINE_APRILTAG
    peer_r = aruco.ArucoDetector(aruco.getPredefinedDictionary(aruco.DICT_APRILTAG_36h11), params_r)

    def run_ours(g):
        return [(d.id, d.corners) for d in ours.detect(g)]

    def run_ours_d2(g):
        return [(d.id, d.corners) for d in ours_d2.detect(g)]

    def run_peer(det):
        def f(g):
            corners, ids, _ = det.detectMarkers(g)
            return [] if ids is None else [(int(i), c[0].astype(float)) for i, c in zip(ids.ravel(), corners)]
        return f

    rows = []
    n_visible = sum(len(v) for _, v in frames)
    for name, fn in (("holoscene (libapriltag 3.3)", run_ours), ("holoscene, quad_decimate=2", run_ours_d2),
                     ("OpenCV aruco APRILTAG_36h11", run_peer(peer)),
                     ("OpenCV aruco + CORNER_REFINE_APRILTAG", run_peer(peer_r))):
        times, hits, wrong, errs = [], 0, 0, []
        for grey, vis in frames:
            best = []
            for _ in range(args.repeats):
                t = time.perf_counter()
                dets = fn(grey)
                best.append(time.perf_counter() - t)
            times.append(np.median(best))
            for tid, corners in dets:
                if tid in vis:
                    hits += 1
                    errs.append(corner_error(np.asarray(corners), vis[tid]))
                elif not any(t["tag_id"] == tid for t in tags):
                    wrong += 1
        rows.append((name, hits, wrong, float(np.median(errs)) if errs else float("nan"),
                     float(np.mean(errs)) if errs else float("nan"), 1e3 * float(np.median(times))))
    print(f"indoor sequence: {summary['frames']} frames 640x480, {summary['apriltags']} tags in the world, "
          f"{n_visible} visible tag instances; generated in {gen_s:.1f} s (2 threads)")
    ev = pipeline.evaluation
    print(f"holoscene.pipelines.indoor_tags over the sequence: {ev['found']}/{ev['visible']} visible tags found "
          f"(recall {ev['recall']}), {ev['wrong_ids']} wrong ids, {pipeline.n_detections} detections, "
          f"{pipe_s:.1f} s including PNG reading")
    print(f"{'detector':40s} {'recall':>8s} {'wrong id':>9s} {'corner err med/mean px':>23s} {'ms/frame':>9s}")
    for name, hits, wrong, med, mean, ms in rows:
        print(f"{name:40s} {hits / max(n_visible, 1):8.3f} {wrong:9d} {med:11.2f} / {mean:5.2f}     {ms:9.1f}")


if __name__ == "__main__":
    main()
