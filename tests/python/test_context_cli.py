"""The street simulator's region labels and the converter, and the context CLI: learn-context, rescore,
eval context (metrics keys as the issue lists them)."""
import json

import numpy as np
import pytest

from holoscene.cli import main
from holoscene.context import ContextModel, scenes_from_street
from holoscene.sim.detector import SimulatedDetector, gt_boxes_from_labels
from holoscene.sim.street.labels import region_labels

SMALL = "frames: 3\ncamera:\n  width: 320\n  height: 180\n"


@pytest.fixture(scope="module")
def streets(tmp_path_factory):
    root = tmp_path_factory.mktemp("ctx")
    (root / "small.yaml").write_text(SMALL)
    out = {}
    for seed in (5, 6):
        out[seed] = root / f"street{seed}"
        assert main(["sim", "street", "--config", str(root / "small.yaml"), "--seed", str(seed), "--out",
                     str(out[seed]), "--no-progress"]) == 0
    return out


def test_region_labels_on_a_hand_made_hit_map():
    obj = np.full((10, 20), -1, np.int32)
    mat = np.zeros((10, 20), np.int32)      # road (asphalt) everywhere
    mat[:4] = -1                            # sky: the top four rows
    mat[6:, :5] = 3                         # a sidewalk patch
    obj[5:8, 10:14] = 7                     # an object in front of the road: not road
    r = region_labels(obj, mat, min_fraction=0.01)
    assert {"class": "sky", "box": [0, 0, 20, 4], "pixels": 80} in r
    assert {"class": "sidewalk", "box": [0, 6, 5, 10], "pixels": 20} in r
    road = [x for x in r if x["class"] == "road"]
    assert road == [{"class": "road", "box": [0, 4, 20, 10], "pixels": 120 - 20 - 12}]


def test_street_labels_regions_and_converter(streets):
    lab = json.loads((streets[5] / "labels" / "000000.json").read_text())
    classes = {r["class"] for r in lab["regions"]}
    assert {"sky", "road"} <= classes
    sky = next(r for r in lab["regions"] if r["class"] == "sky")
    assert sky["box"][1] == 0                              # the sky touches the top of the image
    scenes = scenes_from_street(streets[5])
    assert len(scenes) == 3 and scenes[0].image_size == (320, 180)
    assert {"sky", "road", "building", "vehicle"} <= scenes[0].categories()
    assert "pole" not in scenes[0].categories() and "car" not in scenes[0].categories()
    # The simulated detector emits region detections when given the regions.
    gt = gt_boxes_from_labels(lab, regions=True)
    dets = SimulatedDetector().detect(gt, (320, 180)).detections
    assert {"sky", "road"} & {d.category for d in dets}


def test_learn_context_and_rescore(streets, tmp_path, capsys):
    model = tmp_path / "model.json"
    assert main(["learn-context", str(streets[5]), "--out", str(model)]) == 0
    assert (tmp_path / "model.config.yaml").exists()
    m = ContextModel.load(model)
    assert m.image_size == (320, 180) and {"sky", "road", "vehicle"} <= set(m.classes)
    assert "level 0" in capsys.readouterr().out
    det = tmp_path / "det.json"
    det.write_text(json.dumps([{"category": "sky", "score": 0.9, "box": [0, 0, 320, 70]},
                               {"category": "road", "score": 0.9, "box": [0, 95, 320, 180]},
                               {"category": "vehicle", "score": 0.5, "box": [20, 5, 60, 30]},
                               {"category": "zebra", "score": 0.4, "box": [10, 10, 20, 20]}]))
    out = tmp_path / "det2.json"
    assert main(["rescore", str(det), "--model", str(model), "--out", str(out)]) == 0
    res = json.loads(out.read_text())
    assert [d["category"] for d in res] == ["sky", "road", "vehicle", "zebra"]
    assert res[3]["score"] == 0.4                          # unknown: passed through
    assert res[2]["score"] < 0.5                           # a vehicle up in the sky
    assert "zebra" in capsys.readouterr().out
    assert main(["rescore", str(det), "--model", str(tmp_path / "none.json"), "--out", str(out)]) != 0


def test_eval_context_metrics(streets, tmp_path, capsys):
    dst = tmp_path / "metrics.json"
    assert main(["eval", "context", "--train", str(streets[5]), "--test", str(streets[6]), "--json", str(dst),
                 "--no-progress"]) == 0
    m = json.loads(dst.read_text())
    assert {"ap_raw", "ap_context", "mean_ap_gain", "tree", "ms_per_frame", "nbp_vs_exact"} <= set(m)
    assert set(m["tree"]) == {"alg41", "chow_liu"} and set(m["ap_raw"]) == set(m["ap_context"])
    assert all(0 <= v <= 1 for v in m["ap_raw"].values()) and all(0 <= v <= 1 for v in m["ap_context"].values())
    gain = 100 * np.mean([m["ap_context"][c] - m["ap_raw"][c] for c in m["ap_raw"]])
    assert m["mean_ap_gain"] == pytest.approx(gain, abs=1e-3)
    assert m["ms_per_frame"] > 0 and -1 <= m["nbp_vs_exact"] <= 1
    assert (tmp_path / "metrics.config.yaml").exists()
    assert "mean AP gain" in capsys.readouterr().out
    # the temporal-context ablation: raw, context, track alone, context + track, per class
    tc = m["temporal_context"]
    assert set(tc["ap"]) == {"raw", "context", "track", "context_track"}
    assert tc["ap"]["raw"] == m["ap_raw"] and tc["ap"]["context"] == m["ap_context"]
    assert all(set(row) == set(m["ap_raw"]) for row in tc["ap"].values())
    assert tc["tracked_detections"] > 0 and tc["offline"] is False
    for c in set(m["ap_raw"]) - {"vehicle", "pedestrian"}:        # untracked classes: support 0.5 is neutral
        assert tc["ap"]["track"][c] == m["ap_raw"][c] and tc["ap"]["context_track"][c] == m["ap_context"][c]
    for k, v in tc["mean_ap_gain"].items():
        gain = 100 * np.mean([tc["ap"][k][c] - m["ap_raw"][c] for c in m["ap_raw"]])
        assert v == pytest.approx(gain, abs=1e-3)


def test_track_support_keeps_a_tracked_vehicle_and_drops_a_one_frame_flicker(streets):
    """Scripted detections on a street sequence: one vehicle detected (its GT box) in every frame, and in the
    middle frame a one-frame 'pedestrian' on the road far from any object. After the vehicle's track is
    confirmed its detection keeps (gains) weight; the flicker loses weight; regions are untouched."""
    from holoscene.detect.detection import Detection
    from holoscene.pipelines.eval_context_track import ContextTrackConfig, context_track_support, with_support

    labels = [json.loads(f.read_text()) for f in sorted((streets[6] / "labels").glob("*.json"))]
    seen = [{o["id"]: o["box_visible"] for o in lab["objects"] if o["class"] in ("car", "van", "truck")
             and o["box_visible"] and o["box_visible"][3] - o["box_visible"][1] >= 15
             and o["occluded"] < 0.3} for lab in labels]
    oid = min(set.intersection(*(set(f) for f in seen)))
    frames = [[Detection("vehicle", 0.6, tuple(float(v) for v in f[oid])), Detection("sky", 0.6, (0.0, 0.0, 320.0, 20.0))]
              for f in seen]
    frames[1].append(Detection("pedestrian", 0.6, (30.0, 150.0, 36.0, 170.0)))     # on the road, lower left
    cfg = ContextTrackConfig(depth="disp_gt", ego="gt")
    sup = context_track_support(streets[6], frames, cfg)
    assert sup[-1][0] > 0.5 and sup[1][2] < 0.5 and all(s[1] == 0.5 for s in sup)
    fused = with_support(frames, sup)
    assert fused[-1][0].score > frames[-1][0].score                 # the tracked vehicle keeps its weight
    assert fused[1][2].score < 0.5 * frames[1][2].score             # the flicker loses it
    assert fused[0][1].score == frames[0][1].score                  # the sky is no track's business
    with pytest.raises(OSError):
        context_track_support(streets[6] / "labels", frames, cfg)   # not a street sequence


def test_eval_context_on_given_detections(streets, tmp_path):
    """Detections from files (as the real detectors would write them): here the test frames' GT boxes, so the
    raw AP is 1 and rescoring may not lower it."""
    det_dir = tmp_path / "dets"
    det_dir.mkdir()
    for f in sorted((streets[6] / "labels").glob("*.json")):
        lab = json.loads(f.read_text())
        rows = [{"category": r["class"], "score": 0.9, "box": r["box_visible"]} for r in lab["objects"]
                if r["box_visible"] and min(r["box_visible"][2] - r["box_visible"][0],
                                            r["box_visible"][3] - r["box_visible"][1]) >= 10]
        rows += [{"category": r["class"], "score": 0.9, "box": r["box"]} for r in lab["regions"]]
        (det_dir / f.name).write_text(json.dumps(rows))
    dst = tmp_path / "m.json"
    assert main(["eval", "context", "--train", str(streets[5]), "--test", str(streets[6]), "--detections",
                 str(det_dir), "--json", str(dst), "--no-progress"]) == 0
    m = json.loads(dst.read_text())
    assert m["oracle_mean_ap_gain"] == {}
    for c, ap in m["ap_raw"].items():
        if ap > 0:
            assert ap == pytest.approx(1.0) and m["ap_context"][c] >= ap - 0.05
    (det_dir / "000001.json").unlink()
    assert main(["eval", "context", "--train", str(streets[5]), "--test", str(streets[6]), "--detections",
                 str(det_dir), "--no-progress"]) != 0


def _adas_folder(seq, out):
    """A folder laid out as ``holoscene adas`` writes it: each frame's non-ignored GT vehicles with score_raw
    0.9 (final score 0.1), and one false alarm in the sky with score_raw 0.05 (final score 0.99)."""
    from holoscene.pipelines.eval_detect import street_ground_truth

    frames = out / "frames"
    frames.mkdir(parents=True)
    n_vehicles = 0
    for f in sorted((seq / "labels").glob("*.json")):
        lab = json.loads(f.read_text())
        gt = [g for g in street_ground_truth(lab, 50.0, 0.5) if g.category == "vehicle" and not g.ignore]
        n_vehicles += len(gt)
        rows = [{"category": "vehicle", "score": 0.1, "box": list(g.box), "score_raw": 0.9, "score_context": 0.2,
                 "suppressed": False, "track_id": None} for g in gt]
        rows.append({"category": "vehicle", "score": 0.99, "box": [0, 0, 30, 20], "score_raw": 0.05,
                     "score_context": 0.99, "suppressed": True})
        (frames / f.name).write_text(json.dumps(rows))
    return n_vehicles


def test_eval_context_real_detector_reads_raw_scores_of_an_adas_folder(streets, tmp_path):
    """``--detector real --detections DIR`` on a ``holoscene adas`` folder: the raw score (``score_raw``) is the
    one evaluated, not the pipeline's final ``score``; pedestrians and vehicles are scored as ``holoscene eval
    detect`` scores them; ``--train-detections`` gives the calibration its training detections."""
    assert _adas_folder(streets[6], tmp_path / "adas") > 0
    _adas_folder(streets[5], tmp_path / "adas_train")
    dst = tmp_path / "m.json"
    args = ["eval", "context", "--train", str(streets[5]), "--test", str(streets[6]), "--detector", "real",
            "--detections", str(tmp_path / "adas"), "--no-track", "--no-progress"]
    assert main(args + ["--json", str(dst)]) == 0
    m = json.loads(dst.read_text())
    assert m["source"] == "real" and m["calibration"] is None        # no training detections given
    assert m["ap_raw"]["vehicle"] == pytest.approx(1.0)              # ranked by score_raw: the alarm last
    assert m["ap_raw"]["pedestrian"] == 0.0 and m["ceiling_mean_ap_gain"] == pytest.approx(0.0, abs=1e-6)
    assert main(args + ["--train-detections", str(tmp_path / "adas_train"), "--json", str(dst)]) == 0
    m = json.loads(dst.read_text())
    assert set(m["calibration"]) == set(m["ap_raw"]) and m["uncalibrated"] is not None
    assert m["ap_context"]["vehicle"] >= m["ap_raw"]["vehicle"] - 0.05


def test_eval_context_real_detector_runs_the_adas_detectors(streets, tmp_path):
    """``--detector real`` runs the ADAS pipeline's detectors on the test and the training sequence (the
    latter for the calibration), keeps their output in the cache and reuses it."""
    cache = tmp_path / "cache"
    args = ["eval", "context", "--train", str(streets[5]), "--test", str(streets[6]), "--detector", "real",
            "--real-cache", str(cache), "--max-frames", "2", "--no-track", "--no-progress"]
    assert main(args + ["--json", str(tmp_path / "a.json")]) == 0
    m = json.loads((tmp_path / "a.json").read_text())
    assert m["source"] == "real" and m["frames"] == 2 and isinstance(m["calibration"], dict)
    assert m["uncalibrated"] is not None and set(m["ap_raw"]) == set(m["ap_context"])
    saved = sorted(p.name for p in (cache / streets[6].name / "frames").glob("*.json"))
    assert saved == ["000000.json", "000001.json"] and (cache / streets[5].name / "frames" / "000002.json").exists()
    rows = json.loads((cache / streets[6].name / "frames" / "000000.json").read_text())
    assert {r["category"] for r in rows} <= {"pedestrian", "vehicle", "road", "sidewalk", "sky", "building", "tree"}
    mtime = (cache / streets[6].name / "frames" / "000000.json").stat().st_mtime_ns
    assert main(args + ["--json", str(tmp_path / "b.json")]) == 0             # from the cache
    assert (cache / streets[6].name / "frames" / "000000.json").stat().st_mtime_ns == mtime
    assert json.loads((tmp_path / "b.json").read_text())["ap_raw"] == m["ap_raw"]


def test_eval_context_box_refinement_block(streets, tmp_path):
    """Box refinement (on by default; ``--no-refine-boxes`` = ``context: {refine_boxes: false}``): the box model is fitted on the training sequence's detections; the
    report's AP without refinement is the plain run's AP exactly (the scores do not depend on it), and the
    counts of detections turned correct / wrong add up to the refined classes' changes."""
    cfg = tmp_path / "plain.yaml"
    cfg.write_text("context:\n  refine_boxes: false\n")
    base = ["eval", "context", "--train", str(streets[5]), "--test", str(streets[6]), "--no-track", "--no-progress"]
    assert main(base + ["--json", str(tmp_path / "a.json"), "--no-refine-boxes"]) == 0
    assert main(base + ["--json", str(tmp_path / "b.json")]) == 0
    assert main(base + ["--json", str(tmp_path / "c.json"), "--config", str(cfg)]) == 0
    a, b = json.loads((tmp_path / "a.json").read_text()), json.loads((tmp_path / "b.json").read_text())
    assert json.loads((tmp_path / "c.json").read_text())["ap_context"] == a["ap_context"]
    assert a["refinement"] is None and a["config"]["context"]["refine_boxes"] is False
    assert b["config"]["context"]["refine_boxes"] is True
    r = b["refinement"]
    assert r["ap_context_without"] == a["ap_context"] and r["mean_ap_gain_without"] == a["mean_ap_gain"]
    assert set(r["guard"]) == set(a["ap_raw"]) and set(r["classes"]) <= {c for c, v in r["guard"].items() if v > 0}
    for c in a["ap_raw"]:
        if c not in r["classes"]:   # an unrefined class: same boxes, same AP, nothing turned
            assert b["ap_context"][c] == a["ap_context"][c] and r["ap_raw_refined"][c] == a["ap_raw"][c]
            assert r["fp_to_tp"][c] == r["tp_to_fp"][c] == 0


def test_real_detector_low_hog_threshold_reaches_the_pipeline(monkeypatch, tmp_path):
    """``real: {hog_low_threshold: x}`` (permissive pedestrian candidates) is the pipeline's pedestrians
    low_threshold; null keeps the pipeline's own."""
    import holoscene.pipelines.adas as adas
    from holoscene.pipelines.eval_context_real import RealDetectorConfig, _adas_folder

    seen = []
    monkeypatch.setattr(adas, "run_adas", lambda seq, out, cfg, progress: seen.append(cfg))
    _adas_folder(tmp_path, RealDetectorConfig(hog_threshold=-0.5, hog_low_threshold=-1.0), tmp_path / "o", 2)
    _adas_folder(tmp_path, RealDetectorConfig(), tmp_path / "p", 2)
    assert seen[0].pedestrians.low_threshold == -1.0 and seen[0].hog_threshold == -0.5
    assert seen[1].pedestrians.low_threshold == adas.AdasConfig().pedestrians.low_threshold == -0.5


@pytest.mark.parametrize("l2", ["-1", "nan", "inf"])
def test_learn_context_bad_calibration_l2_is_refused_before_any_work(monkeypatch, tmp_path, capsys, l2):
    """--calibration-l2 must be finite and >= 0, checked before the scenes are read and the model is fitted."""
    import holoscene.context as ctx

    seq = tmp_path / "seq"
    (seq / "labels").mkdir(parents=True)  # no labels: reading the scenes would fail with another error
    monkeypatch.setattr(ctx, "read_scenes_or_street", lambda src: pytest.fail("scenes read before the check"))
    assert main(["learn-context", str(seq), "--out", str(tmp_path / "m.json"), "--calibrate-with",
                 str(tmp_path / "adas"), "--calibration-l2", l2]) == 2
    assert "--calibration-l2" in capsys.readouterr().err


def test_eval_context_split_block(streets, tmp_path):
    """Split hypotheses (on by default; ``--no-split-boxes`` = ``context: {split_boxes: false}``): fitted on the training
    sequence's detections; the report's AP without them is the plain run's AP exactly (they come after the
    detections and change nothing else), a class without splits keeps its AP, and the hypotheses' counts are
    those of the split classes."""
    base = ["eval", "context", "--train", str(streets[5]), "--test", str(streets[6]), "--no-track", "--no-progress"]
    assert main(base + ["--json", str(tmp_path / "a.json"), "--no-split-boxes"]) == 0
    assert main(base + ["--json", str(tmp_path / "b.json")]) == 0
    a, b = json.loads((tmp_path / "a.json").read_text()), json.loads((tmp_path / "b.json").read_text())
    assert a["splits"] is None and a["config"]["context"]["split_boxes"] is False
    s = b["splits"]
    assert b["config"]["context"]["split_boxes"] is True and set(s["guard"]) == set(a["ap_raw"])
    assert s["ap_context_without"] == a["ap_context"] and s["mean_ap_gain_without"] == a["mean_ap_gain"]
    assert set(s["classes"]) == {c for c, g in s["guard"].items() if g["placement"] is not None}
    for c in a["ap_raw"]:
        assert s["correct"][c] <= s["count"][c]
        if c not in s["classes"]:
            assert b["ap_context"][c] == a["ap_context"][c] and s["count"][c] == 0
        elif s["placement"][c] == "below":  # ranked after every other detection of the class: cannot lower AP
            assert b["ap_context"][c] >= a["ap_context"][c]
