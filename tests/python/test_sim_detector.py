"""Simulated detector: statistics against its configuration, determinism, output format."""
import json

import numpy as np
import pytest

from holoscene.sim.detector import DetectorConfig, GTBox, SimulatedDetector


def scene(rng, n=12, occ=None):
    out = []
    for i in range(n):
        x0, y0 = rng.uniform(0, 500), rng.uniform(0, 380)
        w, h = rng.uniform(40, 120), rng.uniform(40, 100)
        out.append(GTBox(i, ["cup", "chair", "car", "monitor"][i % 4], (x0, y0, min(x0 + w, 640), min(y0 + h, 480)),
                         occlusion=float(rng.uniform(0, 1) if occ is None else occ)))
    return out


def test_miss_rate_grows_with_occlusion():
    det = SimulatedDetector(DetectorConfig(seed=3, fp_fraction=0.0, duplicate_rate=0.0))
    rng = np.random.default_rng(0)
    rates = []
    for occ in (0.0, 0.3, 0.6, 0.85):
        n_gt = n_missed = 0
        for f in range(150):
            gts = scene(rng, occ=occ)
            r = det.detect(gts, (640, 480), frame_index=f)
            n_gt += len(gts)
            n_missed += len(r.missed)
        rates.append(n_missed / n_gt)
    assert all(a < b for a, b in zip(rates, rates[1:])), rates
    assert rates[0] == pytest.approx(0.05, abs=0.02)  # miss_base for big, unoccluded boxes
    # Above max_occlusion nothing is detected.
    r = det.detect(scene(rng, occ=0.95), (640, 480))
    assert not r.detections and len(r.missed) == 12


def test_small_objects_missed_more():
    det = SimulatedDetector(DetectorConfig(seed=1, fp_fraction=0.0))
    big = [GTBox(i, "cup", (10 * i, 10, 10 * i + 80, 90)) for i in range(20)]
    small = [GTBox(i, "cup", (10 * i, 10, 10 * i + 10, 20)) for i in range(20)]
    miss_big = sum(len(det.detect(big, (640, 480), f).missed) for f in range(100))
    miss_small = sum(len(det.detect(small, (640, 480), f).missed) for f in range(100))
    assert miss_small > 3 * miss_big


@pytest.mark.parametrize("fp_fraction", [0.1, 0.3])
def test_false_positive_fraction_matches_config(fp_fraction):
    det = SimulatedDetector(DetectorConfig(seed=5, fp_fraction=fp_fraction))
    rng = np.random.default_rng(1)
    n_fp = n_all = n_ctx = 0
    for f in range(300):
        r = det.detect(scene(rng), (640, 480), frame_index=f)
        kinds = [rec["kind"] for rec in r.records]
        n_all += len(kinds)
        n_fp += sum(k.startswith("fp") for k in kinds)
        n_ctx += sum(k == "fp_context" for k in kinds)
    assert n_fp / n_all == pytest.approx(fp_fraction, abs=0.03)
    assert n_ctx / n_fp == pytest.approx(0.5, abs=0.08)


def test_context_fps_in_implausible_regions():
    det = SimulatedDetector(DetectorConfig(seed=2, fp_fraction=0.5, fp_context_fraction=1.0, fp_size_px=(10, 20)))
    rng = np.random.default_rng(2)
    mask = np.zeros((480, 640), bool)
    mask[:100, 200:400] = True  # e.g. the ceiling
    for f in range(20):
        gts = scene(rng)
        r1 = det.detect(gts, (640, 480), frame_index=f)
        for d, rec in zip(r1.detections, r1.records):
            if rec["kind"] == "fp_context":
                x0, y0, x1, y1 = d.box
                assert d.category in {"cup", "chair", "car", "monitor"}
                assert y0 < 0.3 * 480  # implausible band: upper part of the image
        r2 = det.detect(gts, (640, 480), frame_index=f, implausible_mask=mask)
        for d, rec in zip(r2.detections, r2.records):
            if rec["kind"] == "fp_context":
                cx, cy = (d.box[0] + d.box[2]) / 2, (d.box[1] + d.box[3]) / 2
                assert 190 <= cx <= 410 and cy <= 110


def test_scores_overlap_and_confusions():
    det = SimulatedDetector(DetectorConfig(seed=4, fp_fraction=0.3, confusion_rate=0.2))
    rng = np.random.default_rng(3)
    tp, fp, conf = [], [], 0
    for f in range(200):
        gts = scene(rng, occ=0.0)
        r = det.detect(gts, (640, 480), frame_index=f)
        for d, rec in zip(r.detections, r.records):
            if rec["kind"] == "tp":
                tp.append(d.score)
                assert d.category == rec["gt_category"]
            elif rec["kind"].startswith("fp"):
                fp.append(d.score)
            elif rec["kind"] == "confusion":
                conf += 1
                assert d.category != rec["gt_category"]
                assert d.category in DetectorConfig().confusions[rec["gt_category"]]
    tp, fp = np.array(tp), np.array(fp)
    assert tp.mean() > fp.mean() + 0.2
    # Overlap: a good share of FPs score above the 10th percentile of TPs.
    assert (fp > np.quantile(tp, 0.1)).mean() > 0.1
    assert conf > 0


def test_seeded_determinism_and_format():
    rng = np.random.default_rng(7)
    gts = scene(rng)
    a = SimulatedDetector(DetectorConfig(seed=11)).detect(gts, (640, 480), frame_index=3)
    b = SimulatedDetector(DetectorConfig(seed=11)).detect(gts, (640, 480), frame_index=3)
    c = SimulatedDetector(DetectorConfig(seed=12)).detect(gts, (640, 480), frame_index=3)
    assert json.dumps(a.to_json()) == json.dumps(b.to_json())
    assert a.evaluation() == b.evaluation()
    assert json.dumps(a.to_json()) != json.dumps(c.to_json())
    for d in a.to_json():
        assert set(d) == {"category", "score", "box"}  # no GT leaks into the detector output
        x0, y0, x1, y1 = d["box"]
        assert 0 <= x0 < x1 <= 640 and 0 <= y0 < y1 <= 480 and 0 <= d["score"] <= 1


def test_validation():
    with pytest.raises(ValueError, match="fp_fraction"):
        DetectorConfig(fp_fraction=1.0)
    with pytest.raises(ValueError, match="miss_base"):
        DetectorConfig(miss_base=-0.1)
    with pytest.raises(ValueError, match="box"):
        GTBox(0, "cup", (10, 10, 5, 20))
    with pytest.raises(ValueError, match="occlusion"):
        GTBox(0, "cup", (0, 0, 5, 5), occlusion=2)
    with pytest.raises(ValueError, match="implausible_mask"):
        SimulatedDetector().detect([], (640, 480), implausible_mask=np.zeros((10, 10), bool))


def test_labels_of_both_worlds():
    from holoscene.sim.detector import gt_boxes_from_labels

    indoor = [{"gt_id": "obj_3", "category": "cup", "box": [10, 20, 30, 50], "occlusion": 0.2, "truncation": 0.0,
               "visible_pixels": 300}]
    street = {"frame": 0, "image_size": [1242, 375], "objects": [
        {"id": 4, "class": "car", "box": [100, 150, 300, 260], "box_visible": [150, 150, 300, 260],
         "truncated": 0.1, "occluded": 0.4},
        {"id": 5, "class": "building", "box": [0, 0, 400, 200], "box_visible": [0, 0, 400, 200],
         "truncated": 0.5, "occluded": 0.0},
        {"id": 6, "class": "pedestrian", "box": [500, 160, 520, 220], "box_visible": None,
         "truncated": 0.0, "occluded": 1.0}]}
    g = gt_boxes_from_labels(indoor)
    assert [(b.gt_id, b.category, b.box, b.occlusion) for b in g] == [("obj_3", "cup", (10, 20, 30, 50), 0.2)]
    s = gt_boxes_from_labels(street, categories=["car", "van", "truck", "pedestrian"])
    assert [(b.gt_id, b.category) for b in s] == [(4, "car"), (6, "pedestrian")]
    assert s[0].box == (150, 150, 300, 260) and s[0].truncation == pytest.approx(0.1)
    assert gt_boxes_from_labels(street, visible_box=False)[0].box == (100, 150, 300, 260)
    r = SimulatedDetector(DetectorConfig(seed=0)).detect(s, (1242, 375))
    assert 6 in [m["gt_id"] for m in r.missed]  # fully occluded (1.0 > max_occlusion): always missed
    assert all(rec["gt_id"] != 6 for rec in r.records)
    with pytest.raises(ValueError):
        gt_boxes_from_labels(42)
