"""Per-frame 3D box errors against the simulator's GT boxes, by category (issue 11, box accuracy).

For every detection the simulator marks as a true positive (``gt/detections_eval``), the box fitted from the
depth (:func:`holoscene.cloud.fit_object_boxes`, the pipeline's settings) is compared with its GT object's box:
centre distance, footprint size error (the fitted rectangle's sides put on the GT's axes by the yaw), height
error, yaw error (modulo a quarter turn) and the error of the world axis-aligned footprint extents. The same
detection is fitted a second time with the depth outside its GT instance mask removed ("oracle cut-out"): what
that box still gets wrong comes from the geometry (partial view, depth noise, the rectangle fit), the
difference from the cut-out (background, neighbours, clustering).

    PYTHONPATH=python python3 benchmarks/scenegraph_box_errors.py SEQ_DIR [SEQ_DIR ...] [--every 4] [--config C.yaml]

With ``--time`` only the box fit is timed (wall and CPU ms per frame over the frames used, three passes; the
pipeline's ``ms_per_frame`` also holds extraction and the keyframe filter).

With ``--sides`` each world footprint side of large objects (GT long side >= 0.5 m) is scored too: its growth over
the GT's side, by what that GT side stands against (``wall``: its room's wall; ``touch``: another object within
0.1 m; ``free``), per frame also whether it faces the camera (``/seen``).

With ``--graphs DIR`` (graphs saved by ``scenegraph_errors.py --save DIR``: DIR/<sequence>.json) the objects of the
final graphs are scored instead, matched to the GT as ``eval scenegraph`` matches them (the "fitted" column; the
second column is then the largest error of the GT-world extents, footprint overlap not needed).
"""
from __future__ import annotations

import argparse
import json
import math
from collections import defaultdict
from pathlib import Path

import cv2
import numpy as np

from holoscene.cloud import ObjectBoxConfig, fit_object_boxes
from holoscene.detect.detection import read_detections
from holoscene.io.tum_rgbd import load_rgb, read_tum_rgbd
from holoscene.pipelines.scenegraph_indoor import SceneGraphConfig, _read_depth


def _extent(size, yaw):
    """World x/y extents of a footprint rectangle."""
    c, s = abs(math.cos(yaw)), abs(math.sin(yaw))
    return np.array([size[0] * c + size[1] * s, size[0] * s + size[1] * c])


def box_errors(pred, gt) -> dict:
    """Errors of one fitted box (center, size, yaw) against a GT box dict."""
    gc, gs, gy = np.array(gt["center"]), np.array(gt["size"]), float(gt["yaw"])
    pc, ps, py = np.array(pred[0]), np.array(pred[1]), float(pred[2])
    d = (py - gy) / (math.pi / 2)
    turn = round(d)
    yaw_err = abs(d - turn) * 90.0
    fp = ps[:2][::-1] if turn % 2 else ps[:2]
    return {"centre": float(np.linalg.norm(pc - gc)), "centre_xy": float(np.linalg.norm(pc[:2] - gc[:2])),
            "dz": float(pc[2] - gc[2]), "size_long": float(max(fp) - max(gs[:2])),
            "size_short": float(min(fp) - min(gs[:2])), "height": float(ps[2] - gs[2]), "yaw_deg": yaw_err,
            "extent": float(np.max(_extent(ps, py) - _extent(gs, gy))),
            "bottom": float((pc[2] - ps[2] / 2) - (gc[2] - gs[2] / 2)), "top": float((pc[2] + ps[2] / 2) - (gc[2] + gs[2] / 2))}


def _aabb(center, size, yaw) -> np.ndarray:
    """World axis-aligned footprint [x0, y0, x1, y1] of an upright box."""
    e = _extent(size, yaw) / 2
    return np.array([center[0] - e[0], center[1] - e[1], center[0] + e[0], center[1] + e[1]])


NEAR = 0.1  # a GT side this close to a room wall / another object's box is "against" it


def side_growth(pred, g: dict, rooms: dict, others: list[np.ndarray], cam: np.ndarray | None) -> list[tuple[str, float]]:
    """Growth (m) of each world side (-x, -y, +x, +y) of the fitted footprint over the GT's, labelled by what the GT
    side stands against: ``wall`` (its room's wall within NEAR), ``touch`` (another GT object within NEAR,
    overlapping along the side), else ``free``; ``/seen`` when the side faces the camera ``cam`` (if given)."""
    b = g["box"]
    ga, pa = _aabb(b["center"], b["size"], b["yaw"]), _aabb(pred[0], pred[1], pred[2])
    room = rooms.get(g.get("room"))
    ra = _aabb(room["center"], room["size"], room["yaw"]) if room else None
    out = []
    for k in range(4):
        axis, sign = k % 2, (-1 if k < 2 else 1)
        grow = sign * (pa[k] - ga[k])
        label = "free"
        if ra is not None and abs(ra[k] - ga[k]) <= NEAR:
            label = "wall"
        else:
            for o in others:
                gap = sign * (o[(k + 2) % 4] - ga[k])  # the other box's near side beyond this side
                lo, hi = max(o[1 - axis], ga[1 - axis]), min(o[3 - axis], ga[3 - axis])
                if -NEAR <= gap <= NEAR and hi - lo > 0.05:
                    label = "touch"
                    break
        seen = cam is not None and sign * (cam[axis] - ga[k]) > 0
        out.append((label + ("/seen" if seen else ""), float(grow)))
    return out


def analyse(seq_dir: Path, cfg: ObjectBoxConfig, every: int, rows: dict, sides: dict | None = None) -> None:
    seq = read_tum_rgbd(seq_dir)
    K = seq.intrinsics.K
    graph = json.loads((seq_dir / "gt_graph.json").read_text())
    gt = {o["id"]: o for o in graph["objects"]}
    rooms = {r["id"]: r["box"] for r in graph["rooms"]}
    aabbs = {k: _aabb(o["box"]["center"], o["box"]["size"], o["box"]["yaw"]) for k, o in gt.items()}
    for i, fr in enumerate(seq.frames):
        if i % every:
            continue
        stem = fr.rgb_path.stem
        dets = read_detections(seq_dir / "detections" / f"{stem}.json")
        ev = json.loads((seq_dir / "gt" / "detections_eval" / f"{stem}.json").read_text())["detections"]
        inst = cv2.imread(str(seq_dir / "gt" / "instances" / f"{stem}.png"), cv2.IMREAD_UNCHANGED)
        depth = _read_depth(fr.depth_path, "factor", seq.intrinsics.depth_factor)
        rgb = load_rgb(fr.rgb_path)
        T = fr.T_world_cam
        boxes = np.array([d.box for d in dets]).reshape(-1, 4)
        fits = fit_object_boxes(depth, rgb, K, T, boxes, cfg)
        for k, (d, e, b) in enumerate(zip(dets, ev, fits)):
            if e.get("kind") != "tp" or not b.valid or d.category != e["gt_category"]:
                continue
            g = gt[e["gt_id"]]
            err = box_errors((b.center, b.size, b.yaw), g["box"])
            if sides is not None and max(g["box"]["size"][:2]) >= LARGE:
                others = [a for k2, a in aabbs.items() if k2 != e["gt_id"] and gt[k2]["category"] != "door"]
                for label, grow in side_growth((b.center, b.size, b.yaw), g, rooms, others, T[:3, 3]):
                    sides[(d.category, label)].append(grow)
            masked = depth.copy()
            masked[inst != int(g["attributes"]["instance"])] = np.nan
            ob = fit_object_boxes(masked, rgb, K, T, boxes[k:k + 1], cfg)[0]
            if ob.valid:
                oerr = box_errors((ob.center, ob.size, ob.yaw), g["box"])
                err.update({f"o_{k2}": v for k2, v in oerr.items()})
            rows[d.category].append(err)


LARGE = 0.5  # --sides: objects whose GT footprint's long side is at least this (m)


def print_sides(sides: dict) -> None:
    """Median growth per category and side label (--sides)."""
    print(f"per-side growth of the world footprint over the GT (objects >= {LARGE} m), median m (n)")
    for cat in sorted({c for c, _ in sides}):
        cells = [f"{lab} {np.median(v):+.2f} ({len(v)})" for (c, lab), v in sorted(sides.items()) if c == cat]
        print(f"{cat:14s} " + "  ".join(cells))


def analyse_graph(seq_dir: Path, graph: Path, rows: dict, sides: dict | None = None) -> None:
    from holoscene.scenegraph.evaluate import match_objects
    from holoscene.scenegraph.model import SceneGraph

    gt, pred = SceneGraph.load(seq_dir / "gt_graph.json"), SceneGraph.load(graph)
    raw = json.loads((seq_dir / "gt_graph.json").read_text())
    gtd = {o["id"]: o for o in raw["objects"]}
    rooms = {r["id"]: r["box"] for r in raw["rooms"]}
    aabbs = {k: _aabb(o["box"]["center"], o["box"]["size"], o["box"]["yaw"]) for k, o in gtd.items()}
    for pid, gid in match_objects(pred, gt).items():
        p, g = pred.objects[pid].box, gt.objects[gid].box
        err = box_errors((p.center, p.size, p.yaw), {"center": g.center, "size": g.size, "yaw": g.yaw})
        rows[gt.objects[gid].category].append(err)
        if sides is not None and max(g.size[:2]) >= LARGE:
            others = [a for k, a in aabbs.items() if k != gid and gtd[k]["category"] != "door"]
            for label, grow in side_growth((p.center, p.size, p.yaw), gtd[gid], rooms, others, None):
                sides[(gt.objects[gid].category, label)].append(grow)


def time_fits(seq_dir: Path, cfg: ObjectBoxConfig, every: int) -> None:
    import time

    seq = read_tum_rgbd(seq_dir)
    K = seq.intrinsics.K
    frames = []
    for i, fr in enumerate(seq.frames):
        if i % every == 0:
            dets = read_detections(seq_dir / "detections" / f"{fr.rgb_path.stem}.json")
            frames.append((_read_depth(fr.depth_path, "factor", seq.intrinsics.depth_factor), load_rgb(fr.rgb_path),
                           fr.T_world_cam, np.array([d.box for d in dets]).reshape(-1, 4)))
    for _ in range(3):
        w, c = time.perf_counter(), time.process_time()
        for depth, rgb, T, boxes in frames:
            fit_object_boxes(depth, rgb, K, T, boxes, cfg)
        print(f"{seq_dir.name}: fit_object_boxes {1000 * (time.perf_counter() - w) / len(frames):.2f} ms wall, "
              f"{1000 * (time.process_time() - c) / len(frames):.2f} ms CPU per frame ({len(frames)} frames)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sequences", nargs="+", type=Path)
    ap.add_argument("--every", type=int, default=4, help="use every k-th frame")
    ap.add_argument("--config", help="holoscene scenegraph YAML (its boxes: section is used)")
    ap.add_argument("--graphs", type=Path, help="score the final graphs DIR/<sequence>.json instead")
    ap.add_argument("--time", action="store_true", help="only time the box fit")
    ap.add_argument("--sides", action="store_true", help="also the growth of each footprint side of large objects, "
                    "by what the GT side stands against (a room wall, another object, nothing)")
    a = ap.parse_args()
    cfg = SceneGraphConfig.load(a.config).boxes if a.config else ObjectBoxConfig()
    if a.time:
        for s in a.sequences:
            time_fits(s, cfg, a.every)
        return
    rows: dict[str, list[dict]] = defaultdict(list)
    sides: dict | None = defaultdict(list) if a.sides else None
    for s in a.sequences:
        if a.graphs:
            analyse_graph(s, a.graphs / f"{s.name}.json", rows, sides)
        else:
            analyse(s, cfg, a.every, rows, sides)
    keys = ["centre", "dz", "size_long", "size_short", "height", "yaw_deg", "extent", "bottom", "top"]
    print("median per-frame errors (m, deg); fitted | oracle cut-out")
    print(f"{'category':14s} {'n':>5s} " + " ".join(f"{k:>13s}" for k in keys))
    for cat in sorted(rows, key=lambda c: -len(rows[c])):
        r = rows[cat]
        cells = []
        for k in keys:
            a1 = np.median([x[k] for x in r])
            o = [x[f"o_{k}"] for x in r if f"o_{k}" in x]
            cells.append(f"{a1:+6.2f}|{np.median(o) if o else float('nan'):+6.2f}")
        print(f"{cat:14s} {len(r):5d} " + " ".join(f"{c:>13s}" for c in cells))
    if sides:
        print_sides(sides)


if __name__ == "__main__":
    main()
