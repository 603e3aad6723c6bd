"""The sections of the demo's ``report.html`` (:class:`holoscene.viz.report.HtmlReport`) from the results of
:func:`.demo.run_demo`; also the JSON-safe metrics every table of the page shows (``metrics.json``).

Section ids (stable, the tests look for them): ``overview``, ``stereo``, ``street``, ``indoor``, ``queries``,
``timing``, ``config``. Tables with ids: ``stereo-metrics``, ``street-grid``, ``street-ap``, ``street-disparity``,
``indoor-graph``, ``indoor-rooms``, ``query-answers``, ``demo-wall``.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..viz.report import HtmlReport

__all__ = ["build_report"]


def _png(path: Path) -> bytes:
    return Path(path).read_bytes()


def _shown(names: list[str], n: int) -> list[str]:
    """``n`` names spread over the sequence (first, ..., last)."""
    idx = np.unique(np.linspace(0, len(names) - 1, min(n, len(names))).round().astype(int))
    return [names[i] for i in idx]


def _stereo(rep: HtmlReport, res: dict) -> dict:
    from .. import data
    from ..io.disparity import read_pfm
    from ..viz.plots import error_curve_figure, error_map_figure
    from .stereo_demo import _finite, opencv_sgbm
    import cv2

    m, d = res["stereo"], res["out"] / "stereo"
    sec = rep.section("stereo", "Stereo: Middlebury Motorcycle",
                      "holoscene's semi-global matching (SGM) and OpenCV's StereoSGBM with the same settings on "
                      "the Middlebury 2014 Motorcycle pair that ships inside scikit-image, scored on the pixels "
                      "with ground truth; then the v-disparity ground (here: floor) line fitted to holoscene's "
                      "disparity.")
    pair = data.stereo_motorcycle()
    disp = read_pfm(d / "disparity.pfm")
    grey = [cv2.cvtColor(im, cv2.COLOR_RGB2GRAY) for im in (pair.left, pair.right)]
    cv_disp = opencv_sgbm(*grey, pair.min_disparity, pair.max_disparity, m["paths"])
    sec.heading("Disparity", "Colour-mapped disparity (near red, far blue, black: no estimate).")
    sec.figure(pair.left, "left image").figure(_png(d / "disparity.png"), "holoscene SGM disparity")
    sec.figure(_png(d / "disparity_opencv.png"), "OpenCV StereoSGBM disparity")
    sec.heading("Error against the ground truth",
                "Absolute disparity error per pixel (grey: ground truth but no estimate, black: no ground "
                "truth), and the fraction of the ground-truth pixels within t pixels of it for both methods.")
    sec.figure(error_map_figure(disp, pair.disparity, "holoscene SGM: |d - d_GT|"), "holoscene error map")
    sec.figure(error_map_figure(cv_disp, pair.disparity, "OpenCV SGBM: |d - d_GT|"), "OpenCV error map")
    gt_ok = np.isfinite(pair.disparity)
    sec.figure(error_curve_figure({"holoscene SGM": np.abs(disp - pair.disparity)[gt_ok],
                                   "OpenCV SGBM": np.abs(cv_disp - pair.disparity)[gt_ok]}),
               "cumulative error: higher is better; the dotted line is the bad-2 threshold")
    rows = [[m[k]["method"], 1000 * m[k]["time_s"], 100 * m[k]["density"], 100 * m[k]["bad2_valid"],
             100 * m[k]["bad2_dense"], m[k]["mae_valid"]] for k in ("holoscene", "opencv")]
    sec.table(["method", "time [ms]", "density on GT [%]", "bad-2 valid [%]", "bad-2 dense [%]", "MAE [px]"],
              rows, f"{m['width']}x{m['height']}, disparities [{m['min_disparity']}, {m['max_disparity']}), "
              f"{m['threads']} thread(s), median of {m['repeats']} run(s)", digits=2, table_id="stereo-metrics")
    sec.heading("Ground (floor) plane", "The v-disparity histogram with the fitted ground line (red), and the "
                "pixels labelled floor (green) or obstacle (red) by it.")
    sec.figure(_png(d / "v_disparity.png"), "v-disparity").figure(_png(d / "labels.png"), "floor / obstacle labels")
    g = m.get("ground")
    if g:
        gg = m.get("ground_gt") or {}
        sec.table(["fit on", "slope", "intercept", "pitch [deg]", "camera height [m]"],
                  [["holoscene disparity", g["slope"], g["intercept"], np.degrees(g["pitch"]), g["height"]],
                   ["ground-truth disparity", gg.get("slope"), gg.get("intercept"),
                    np.degrees(gg["pitch"]) if gg.get("pitch") is not None else None, gg.get("height")]],
                  "ground line d = slope * v + intercept", digits=4)
    return _finite({k: v for k, v in m.items() if k != "table"})


def _street(rep: HtmlReport, res: dict, cfg) -> dict:
    from ..viz import colorize_disparity
    from ..viz.plots import error_curve_figure, error_map_figure, pr_curves_figure

    s = res["street"]
    summ, d = s["summary"], s["dir"]
    met = summ["metrics"]
    sec = rep.section("street", "Street: the ADAS pipeline",
                      f"A street sequence rendered by the simulator ({summ['frames']} frames of "
                      f"{summ['image_size'][0]}x{summ['image_size'][1]}) through the ADAS pipeline: SGM, "
                      "v-disparity ground, stixels, stereo grid, laser ICP and laser grid, their fusion, pedestrian "
                      "and vehicle detection, scene regions, context re-weighting, free-space feedback and tracking."
                      " All metrics are against the simulator's exact ground truth.")
    shown = _shown(s["frames"], cfg.shown_frames)
    sec.heading("Detections", "Final detections over the left image (pedestrians and vehicles, #id = their "
                "track; the score after context re-weighting and free-space suppression).")
    for n in shown:
        sec.figure(_png(d / "frames" / f"{n}_overlay.png"), f"frame {n}")
    sec.heading("Fused occupancy grids", "Laser and stereo grids fused (eq. 3.3), vehicle-centred: vehicle at the "
                "middle of the left edge, x forward to the right; white free, black occupied, grey unknown.")
    for n in shown:
        sec.figure(_png(d / "frames" / f"{n}_grid.png"), f"fused grid, frame {n}")
    g = met.get("grid", {})
    sec.table(["metric", "value"], [["decided cells (all frames)", g.get("decided")],
                                    ["agreement with GT occupancy", g.get("agreement")],
                                    ["free accuracy", g.get("free_accuracy")],
                                    ["occupied precision", g.get("occupied_precision")]],
              "fused grid against the simulator's occupancy (poses.tum places each grid in the world)", digits=4,
              table_id="street-grid")
    sec.heading("Disparity against the ground truth",
                f"SGM with the pipeline's settings on frame {s['disparity_frame']}, against the simulator's exact "
                "disparity (disp_gt/; black: sky, no ground truth).")
    dm, lo, hi = s["disparity_metrics"], 0, cfg.adas.sgm.max_disparity
    sec.figure(colorize_disparity(s["disparity"], lo, min(hi, int(np.nanmax(s["disparity_gt"])) + 1)),
               "SGM disparity")
    sec.figure(error_map_figure(s["disparity"], s["disparity_gt"], "street SGM: |d - d_GT|"), "error map")
    sec.figure(error_curve_figure({"holoscene SGM": np.abs(s["disparity"] - s["disparity_gt"])[
        np.isfinite(s["disparity_gt"])]}), "cumulative error on the street frame")
    sec.table(["density on GT [%]", "bad-2 valid [%]", "bad-2 dense [%]", "MAE [px]"],
              [[100 * dm["density"], 100 * dm["bad2_valid"], 100 * dm["bad2_dense"], dm["mae_valid"]]],
              digits=2, table_id="street-disparity")
    det = met.get("detection", {})
    sec.heading("Detection: average precision",
                "VOC all-point AP at IoU 0.5 per class: raw detector scores and the final scores (context model "
                "and free-space feedback). Pedestrians and vehicles come from the real detectors (HOG, "
                "bag-of-words) on stereo hypotheses; the regions from the simulated detector.")
    curves = s["curves"]
    rows = [[c, det["ap_raw"][c], det["ap_final"][c], curves[c]["raw"].num_gt if c in curves else None]
            for c in det.get("ap_raw", {})]
    if "mean_ap_raw" in det:
        rows.append(["mean", det["mean_ap_raw"], det["mean_ap_final"], None])
    sec.table(["class", "AP raw", "AP final", "GT boxes"], rows, "from the pipeline's summary.json", digits=4,
              table_id="street-ap")
    sec.figure(pr_curves_figure({c: {"raw": (v["raw"].recall_curve, v["raw"].precision_curve, v["raw"].ap),
                                     "final": (v["final"].recall_curve, v["final"].precision_curve, v["final"].ap)}
                                 for c, v in curves.items()}),
               "precision / recall curves per class (raw against final scores)", wide=True)
    tr = s["tracking"]
    if tr is not None:
        sec.heading("Tracking", "The pedestrian and vehicle tracks (tracks/*.json, boxes of coasting tracks "
                    "predicted) against the simulator's GT tracks, scored as `holoscene eval track` does.")
        sec.table(["MOTA", "MOTP", "IDF1", "HOTA", "ID switches", "misses", "false positives", "GT boxes"],
                  [[tr.get(k) for k in ("mota", "motp", "idf1", "hota", "id_switches", "num_misses",
                                        "num_false_positives", "num_objects")]],
                  "CLEAR-MOT, IDF1, HOTA at IoU 0.5 (holoscene.track.metrics)", digits=3, table_id="street-tracking")
    return {"tracking": tr, "frames": summ["frames"], "image_size": summ["image_size"], "grid": g, "detection": det,
            "disparity_frame": s["disparity_frame"], "disparity": dm, "tracks": summ.get("tracks"),
            "ms_per_frame": summ["ms_per_frame"], "detections": summ["detections"], "suppressed": summ["suppressed"]}


def _indoor(rep: HtmlReport, res: dict, cfg) -> dict:
    from ..detect.detection import read_detections
    from ..io.images import read_image
    from ..io.tum_rgbd import read_tum_rgbd
    from ..scenegraph.model import SceneGraph
    from ..viz import draw_detections
    from ..viz.plots import octomap_figure, scene_graph_figure

    s = res["indoor"]
    r, seq = s["result"], s["sequence"]
    summ = r.summary
    sec = rep.section("indoor", "Indoor: the scene-graph pipeline",
                      f"An RGB-D sequence of {len(cfg.indoor_rooms)} rooms rendered by the simulator "
                      f"({summ['frames']} frames) with the simulated detector's 2D detections, through the indoor "
                      "pipeline: 3D boxes from depth, object extraction, the MAP parse graph under the S-AOG priors, "
                      "the keyframe group filter, the global merge, rooms, and an OctoMap of the depth frames.")
    frames = {f.rgb_path.stem: f for f in read_tum_rgbd(seq).frames}
    sec.heading("Input frames", "RGB frames with the detector's boxes (the pipeline's input besides depth).")
    for n in _shown(s["stamps"], cfg.shown_frames):
        p = seq / "detections" / f"{n}.json"
        dets = read_detections(p) if p.is_file() else []
        sec.figure(draw_detections(read_image(frames[n].rgb_path, "rgb"), dets), f"frame {n}: {len(dets)} detections")
    gt = SceneGraph.load(seq / "gt_graph.json")
    sec.heading("Scene graph", "The global graph (graph.json) beside the simulator's ground-truth graph: objects "
                "near their position seen from above (a short spring layout separates stacked ones), rooms as "
                "squares, support and parent relations as arrows from the supported / contained object.")
    sec.figure(scene_graph_figure({"holoscene": r.graph, "ground truth": gt}), "scene graphs", wide=True)
    gm = s["graph_metrics"]
    rows = []
    for key, label in (("all", f"all {gm['gt_objects']} GT objects"),
                       ("observed", f"the {gm.get('observed_gt_objects')} GT objects the detector saw")):
        if key in gm:
            o, rel = gm[key]["object"], gm[key]["relation"]
            rows.append([label, o["precision"], o["recall"], o["f1"], rel["precision"], rel["recall"], rel["f1"]])
    sec.table(["against", "object P", "object R", "object F1", "relation P", "relation R", "relation F1"], rows,
              "objects matched by category and 3D centre; relations by type between matched objects "
              "(holoscene.scenegraph.evaluate)", digits=3, table_id="indoor-graph")
    sec.table(["room", "scene type", "objects", "categories"],
              [[x["id"], x["scene_type"], x["objects"], ", ".join(f"{k} {v}" for k, v in x["categories"].items())]
               for x in r.rooms], "per-room summaries (rooms.json)", table_id="indoor-rooms")
    traj = [f.T_world_cam[:3, 3] for n, f in frames.items() if n in set(s["stamps"]) and f.T_world_cam is not None]
    sec.heading("OctoMap", "Occupied voxels of the OctoMap (scene.bt) seen from above, coloured by height, with "
                "the camera path.")
    sec.figure(octomap_figure(r.octomap.occupied_centers(), cfg.indoor.octomap_resolution, traj), "OctoMap top view")
    counts = {k: summ[k] for k in ("frames", "full_objects", "full_relations", "rooms", "pose_source") if k in summ}
    return {"graph": gm, "summary": counts, "octomap": summ["octomap"], "timing_s": summ["timing_s"]}


def _queries(rep: HtmlReport, res: dict) -> list[dict]:
    q = res["indoor"]["queries"]
    sec = rep.section("queries", "Queries on the scene graph",
                      "Example queries built from the graph's own relations, categories and rooms "
                      "(`holoscene.pipelines.indoor.example_queries`), answered by holoscene's query engine. "
                      "'true objects' counts the matched objects that are paired with a ground-truth object of "
                      "their category.")
    sec.table(["query", "found", "matches", "true objects / matched objects", "answer"],
              [[a["query"], a["found"], a["matches"],
                f"{a['true_objects']} / {a['objects']}" if a["objects"] else None, a["message"]] for a in q],
              table_id="query-answers")
    return q


def _timing(rep: HtmlReport, res: dict, wall: dict) -> None:
    from ..viz.plots import timing_figure

    sec = rep.section("timing", "Timing",
                      "Where the time goes: wall time per stage of each pipeline (ADAS: ms per frame, the "
                      "simulator not counted; indoor: ms per frame of each stage), and the demo's own stages.")
    parts = {}
    if "street" in res:
        parts["ADAS pipeline"] = {k: v["ms_per_frame"] for k, v in res["street"]["summary"]["timing"].items()}
    if "indoor" in res:
        parts["indoor pipeline"] = dict(res["indoor"]["result"].summary["ms_per_frame_by_stage"])
    if parts:
        sec.figure(timing_figure(parts), "per-stage wall time", wide=True)
    sec.figure(timing_figure({"demo stages": dict(wall)}, unit="s"), "the demo's stages (wall time)", wide=True)
    sec.table(["stage", "wall time [s]"], [[k, v] for k, v in wall.items()], table_id="demo-wall", digits=2)


def _overview_rows(metrics: dict) -> list[list]:
    rows = []
    if "stereo" in metrics:
        rows.append(["stereo (Middlebury)", "bad-2 on estimated pixels [%]",
                     100 * metrics["stereo"]["holoscene"]["bad2_valid"]])
    if "street" in metrics:
        st = metrics["street"]
        rows += [["street (ADAS)", "fused grid agreement with GT", st["grid"].get("agreement")],
                 ["street (ADAS)", "mean AP final", st["detection"].get("mean_ap_final")],
                 ["street (ADAS)", "tracking IDF1", (st["tracking"] or {}).get("idf1")],
                 ["street (ADAS)", "pipeline ms per frame (wall)", st["ms_per_frame"]]]
    if "indoor" in metrics:
        g = metrics["indoor"]["graph"]["all"]
        rows += [["indoor (scene graph)", "object F1 (all GT objects)", g["object"]["f1"]],
                 ["indoor (scene graph)", "relation F1 (all GT objects)", g["relation"]["f1"]],
                 ["indoor (queries)", "queries answered", sum(q["found"] for q in metrics["queries"])]]
    return rows


def build_report(res: dict, wall: dict) -> tuple[str, dict]:
    """(the HTML page, the metrics it shows) of the results of :func:`.demo.run_demo`."""
    import holoscene

    cfg = res["config"]
    rep = HtmlReport("holoscene demo report",
                     "Everything below was computed by `holoscene demo` on built-in and simulated data, with no "
                     f"download: holoscene {holoscene.__version__}, {holoscene.get_num_threads()} thread(s).")
    ov = rep.section("overview", "Overview", "The headline numbers of each part; the sections below show the "
                     "images, figures and full tables they come from.")
    metrics: dict = {}
    if "stereo" in res:
        metrics["stereo"] = _stereo(rep, res)
    if "street" in res:
        metrics["street"] = _street(rep, res, cfg)
    if "indoor" in res:
        metrics["indoor"] = _indoor(rep, res, cfg)
        metrics["queries"] = _queries(rep, res)
    _timing(rep, res, wall)
    ov.table(["part", "metric", "value"], _overview_rows(metrics), digits=3, table_id="overview-metrics")
    sec = rep.section("config", "Configuration and reproduction",
                      "The demo's configuration (also OUT/demo_config.yaml); `holoscene demo --config FILE.yaml` "
                      "runs it again, flags override the file.")
    sec.preformatted(cfg.to_yaml())
    return rep.render(), metrics
