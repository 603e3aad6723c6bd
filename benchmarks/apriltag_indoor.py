"""AprilTag benchmark on rendered indoor RGB-D frames: holoscene.detect.AprilTagDetector (libapriltag)
vs OpenCV's ArUco detector with its AprilTag 36h11 dictionary, same frames, same thread count (1), plus the
cost of generating the indoor sequence itself (ground truth only: the simulator runs no detector) and of
the AprilTag pipeline (holoscene.pipelines.indoor_tags) over it.

    python3 benchmarks/apriltag_indoor.py [--frames 60] [--seeds 0] [--repeats 3]

Ground truth: each tag's four black-square corners projected with the GT camera pose; a tag counts as
visible when its four corners are in the image, it faces the camera, its centre pixel shows the tag's object
(instance mask) and its projected side is at least 12 px (holoscene.pipelines.indoor_tags.visible_tags).
Reported: recall over visible tags, detections with a wrong id, corner RMSE (px) of correct detections, median
detection time per frame; and the pose error (translation cm, rotation deg) of each correct detection against
the GT ``T_cam_tag`` = inverse(T_world_cam) T_world_tag (holoscene's detectors estimate it themselves; the
OpenCV peers through solvePnP SOLVEPNP_IPPE_SQUARE on their corners), binned by range (distance from the
camera to the tag centre; "at 2 m" = 1.5-2.5 m) and by viewing angle (between the tag's normal and the line of
sight). A pose with a rotation error over 30 deg counts as "flipped" (IPPE's mirrored solution). holoscene's
depth-assisted pose (detect(..., depth=), the sequence's registered depth image) is scored beside its
monocular pose on the same detections."""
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


def load_frames(seed: int, n_frames: int):
    """Generate one indoor sequence; per frame (grey, depth, visible GT corners, T_cam_world), with its tags."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "seq"
        t0 = time.perf_counter()
        summary = generate_indoor(out, ["office", "conference_room"], n_frames, seed, progress=False)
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
            frames.append((grey, seq.depth(i), visible_tags(tags, seq.frames[i].T_world_cam, K, W, H, inst,
                                                            instance_of),
                           np.linalg.inv(seq.frames[i].T_world_cam)))
    ev = pipeline.evaluation
    print(f"seed {seed}: {summary['frames']} frames 640x480, {summary['apriltags']} tags in the world, "
          f"{sum(len(v) for _, _, v, _ in frames)} visible tag instances; generated in {gen_s:.1f} s (2 threads); "
          f"holoscene.pipelines.indoor_tags: {ev['found']}/{ev['visible']} found, {ev['wrong_ids']} wrong ids, "
          f"{pipe_s:.1f} s including PNG reading")
    return frames, tags, K


def make_detectors(K, quad_of):
    """name -> f(grey, depth) -> [(id, corners, T_cam_tag or None)]."""
    s = 0.5
    square = np.array([[-s, s, 0], [s, s, 0], [s, -s, 0], [-s, -s, 0]])  # libapriltag's corner order, unit quad
    ours = AprilTagDetector("tag36h11", nthreads=1)
    ours_plain = AprilTagDetector("tag36h11", nthreads=1, subpixel=False)

    def run_holoscene(det, use_depth=False):
        # Pose for a unit quad, then scaled by the tag's own size (a pinhole pose's translation scales with
        # it); a depth-assisted pose takes its range from depth and needs no scaling.
        def f(g, depth):
            out = []
            for d in det.detect(g, tag_size=1.0, K=K, depth=depth if use_depth else None):
                T = d.T_cam_tag.copy()
                if d.pose_source != "depth":
                    T[:3, 3] *= quad_of.get(d.id, 1.0)
                out.append((d.id, d.corners, T))
            return out
        return f

    aruco = cv2.aruco
    params_r = aruco.DetectorParameters()
    params_r.cornerRefinementMethod = aruco.CORNER_REFINE_APRILTAG
    dictionary = aruco.getPredefinedDictionary(aruco.DICT_APRILTAG_36h11)

    def run_peer(det):
        def f(g, depth):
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

    return {"holoscene, subpixel (monocular)": run_holoscene(ours),
            "holoscene, subpixel + depth": run_holoscene(ours, use_depth=True),
            "holoscene, subpixel=False": run_holoscene(ours_plain),
            "OpenCV aruco APRILTAG_36h11": run_peer(aruco.ArucoDetector(dictionary, aruco.DetectorParameters())),
            "OpenCV aruco + CORNER_REFINE_APRILTAG": run_peer(aruco.ArucoDetector(dictionary, params_r))}


def pose_error(T, G):
    """(range m, viewing angle deg, t err cm, rot err deg) of estimate T against truth G (both T_cam_tag)."""
    los = G[:3, 3] / np.linalg.norm(G[:3, 3])
    return (float(np.linalg.norm(G[:3, 3])), float(np.degrees(np.arccos(np.clip(abs(G[:3, 2] @ los), 0, 1)))),
            100 * float(np.linalg.norm(T[:3, 3] - G[:3, 3])),
            float(np.degrees(np.linalg.norm(cv2.Rodrigues(T[:3, :3].T @ G[:3, :3])[0]))))


RANGE_BINS = ((0.0, 1.5), (1.5, 2.5), (2.5, 4.0), (4.0, 99.0))
VIEW_BINS = ((0, 45), (45, 70), (70, 90))
FLIPPED_DEG = 30.0


def print_pose_table(name, pose):
    def row(label, m):
        p = pose[m]
        if not len(p):
            return
        good = p[:, 3] <= FLIPPED_DEG
        q = p[good] if good.any() else p
        print(f"{name:38s} {label:>22s} {len(p):4d} {np.median(p[:, 2]):6.2f} / {p[:, 2].max():6.2f} "
              f"{np.median(p[:, 3]):6.2f} / {q[:, 3].max():6.2f} {np.sum(p[:, 2] > 2):5d} {np.sum(p[:, 3] > 2):5d} "
              f"{np.sum(~good):4d}")
    row("all", np.ones(len(pose), bool))
    for lo, hi in RANGE_BINS:
        r = (pose[:, 0] >= lo) & (pose[:, 0] < hi)
        row(f"{lo:.1f}-{hi:.1f} m" if hi < 99 else f">= {lo:.1f} m", r)
        if (lo, hi) == (1.5, 2.5):
            for vlo, vhi in VIEW_BINS:
                row(f"  view {vlo}-{vhi} deg", r & (pose[:, 1] >= vlo) & (pose[:, 1] < vhi))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=60)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    holoscene.set_num_threads(2)
    cv2.setNumThreads(1)
    first, last = tag_quad_cells("tag36h11")
    rows = {}
    n_visible = 0
    for seed in args.seeds:
        frames, tags, K = load_frames(seed, args.frames)
        n_visible += sum(len(v) for _, _, v, _ in frames)
        quad_of = {t["tag_id"]: t["size"] * (last - first) / apriltag_bitmap("tag36h11", 0).shape[0] for t in tags}
        T_world_tag = {t["tag_id"]: np.asarray(t["T_world_tag"], dtype=float) for t in tags}
        for name, fn in make_detectors(K, quad_of).items():
            r = rows.setdefault(name, {"wall": [], "cpu": [], "hits": 0, "wrong": 0, "errs": [], "pose": []})
            for grey, depth, vis, T_cam_world in frames:
                best, cpu = [], []
                for _ in range(args.repeats):
                    t, c = time.perf_counter(), time.process_time()
                    dets = fn(grey, depth)
                    best.append(time.perf_counter() - t)
                    cpu.append(time.process_time() - c)
                r["wall"].append(np.median(best))
                r["cpu"].append(np.median(cpu))
                for tid, corners, T in dets:
                    if tid in vis:
                        r["hits"] += 1
                        r["errs"].append(corner_error(np.asarray(corners), vis[tid]))
                        if T is not None:
                            r["pose"].append(pose_error(T, T_cam_world @ T_world_tag[tid]))
                    elif not any(t["tag_id"] == tid for t in tags):
                        r["wrong"] += 1
    print(f"\n{n_visible} visible tag instances over seeds {args.seeds}")
    print(f"{'detector':38s} {'recall':>8s} {'wrong id':>9s} {'corner err med/mean px':>23s} {'ms/frame wall':>14s} "
          f"{'CPU':>6s}")
    for name, r in rows.items():
        e = np.asarray(r["errs"])
        print(f"{name:38s} {r['hits'] / max(n_visible, 1):8.3f} {r['wrong']:9d} {np.median(e):11.2f} / "
              f"{e.mean():5.2f}     {1e3 * np.median(r['wall']):9.1f} {1e3 * np.median(r['cpu']):6.1f}")
    print(f"\npose error of the correct detections: translation cm, rotation deg (median / max; the rotation max "
          f"leaves out flipped poses, rot > {FLIPPED_DEG:.0f} deg)")
    print(f"{'detector':38s} {'range, viewing angle':>22s} {'n':>4s} {'t err cm':>15s} {'rot err deg':>15s} "
          f"{'>2cm':>5s} {'>2deg':>5s} {'flip':>4s}")
    for name, r in rows.items():
        print_pose_table(name, np.array(r["pose"]).reshape(-1, 4))


if __name__ == "__main__":
    main()
