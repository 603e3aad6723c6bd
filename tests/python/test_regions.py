"""Scene regions (issue 9): the shipped classifier on held-out rendered street frames against the renderer's
per-pixel GT, the GT map against the simulator's own region labels, training, CLI and bad input."""
from __future__ import annotations

import json
import subprocess
from pathlib import Path
import sys

import numpy as np
import pytest

from holoscene.detect import Detection
from holoscene.detect.regions import DEFAULT_MODEL, LABELS, REGION_CLASSES, RegionClassifier, RegionDetector, label_regions
from holoscene.detect.regions_train import (RegionTrainConfig, evaluate_regions, render_region_frames,
                                            train_region_classifier)

HELD_OUT_SEEDS = (4243,)  # never used in training (the shipped model's seeds are 11..22)

# Floors below what the shipped model measured on these 3 frames with GT disparity (pixel accuracy 0.951; IoU road
# 0.97, sky 0.92, building 0.83, tree 0.80, sidewalk 0.61; AP road 1.0, sky 1.0, building 0.62, sidewalk 0.52, tree
# 0.30; monocular pixel accuracy 0.950), with margin.
PIXEL_ACCURACY_FLOOR = 0.90
IOU_FLOORS = {"road": 0.9, "sky": 0.85, "building": 0.7, "tree": 0.65, "sidewalk": 0.45}
AP_FLOORS = {"road": 0.8, "sky": 0.8, "building": 0.35, "tree": 0.15, "sidewalk": 0.4}


@pytest.fixture(scope="module")
def frames():
    return render_region_frames(HELD_OUT_SEEDS, 5, 2)


@pytest.fixture(scope="module")
def detector():
    return RegionDetector.load_default()


def test_shipped_model_meets_floors_on_held_out_frames(frames, detector):
    assert not set(HELD_OUT_SEEDS) & set(detector.classifier.meta["seeds"])
    m = evaluate_regions(detector, frames, use_disparity=True)
    assert m["pixel_accuracy"] >= PIXEL_ACCURACY_FLOOR, m
    for cls, floor in AP_FLOORS.items():
        assert m["classes"][cls]["ap"] >= floor, (cls, m["classes"][cls])
        assert m["classes"][cls]["iou"] >= IOU_FLOORS[cls], (cls, m["classes"][cls])
    mono = evaluate_regions(detector, frames, use_disparity=False)
    assert mono["pixel_accuracy"] >= PIXEL_ACCURACY_FLOOR - 0.05, mono


def test_detections_are_scored_region_boxes(frames, detector):
    fr = frames[0]
    dets = detector.detect(fr.image, fr.disparity)
    assert dets and all(isinstance(d, Detection) and d.category in REGION_CLASSES for d in dets)
    assert all(0 < d.score <= 1 and d.source == "regions" for d in dets)
    assert {"road", "sky"} <= {d.category for d in dets}
    H, W = fr.labels.shape
    sky = max((d for d in dets if d.category == "sky"), key=lambda d: d.width * d.height)
    road = max((d for d in dets if d.category == "road"), key=lambda d: d.width * d.height)
    assert sky.box[1] < road.box[1] and road.box[3] >= H - 2  # sky above, road reaching the bottom


def test_gt_map_reproduces_simulator_region_labels(frames, tmp_path):
    """The per-pixel GT behind the metrics agrees with the simulator's own region boxes (sky, road, sidewalk)."""
    from holoscene.sim.street import generate_street
    from holoscene.sim.street.config import StreetConfig

    # the fixture's frames 0, 2, 4 are rendered as 3 frames at 5 Hz (render_region_frames)
    generate_street(tmp_path, StreetConfig(seed=HELD_OUT_SEEDS[0], frames=3, fps=5.0), progress=False)
    labels = json.loads((tmp_path / "labels" / "000000.json").read_text())
    ours = label_regions(frames[0].labels)
    for cls in ("sky", "road", "sidewalk"):
        sim = sorted(tuple(r["box"]) for r in labels["regions"] if r["class"] == cls)
        got = sorted(tuple(int(v) for v in d.box) for d in ours if d.category == cls)
        assert got == sim, cls


def test_training_learns_and_is_deterministic(frames):
    cfg = RegionTrainConfig(epochs=8, hidden=16, seed=3)
    a = train_region_classifier(cfg, frames[:1])
    b = train_region_classifier(cfg, frames[:1])
    np.testing.assert_array_equal(a.classifier.W1, b.classifier.W1)
    majority = max(a.class_cells.values()) / a.n_cells
    assert a.train_cell_accuracy > majority + 0.1


def test_model_round_trip(tmp_path, detector):
    p = tmp_path / "m.npz"
    detector.classifier.save(p)
    m = RegionClassifier.load(p)
    X = np.random.default_rng(0).normal(size=(5, m.mu.shape[0])).astype(np.float32)
    np.testing.assert_array_equal(m.predict_proba(X), detector.classifier.predict_proba(X))


def test_bad_input(tmp_path, detector):
    img = np.zeros((64, 80, 3), np.uint8)
    with pytest.raises(ValueError, match="image must be a uint8"):
        detector.detect(img.astype(np.float32))
    with pytest.raises(ValueError, match="disparity must be"):
        detector.detect(img, np.zeros((10, 10), np.float32))
    with pytest.raises(OSError, match="model"):
        RegionClassifier.load(tmp_path / "missing.npz")
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a model")
    with pytest.raises(ValueError, match="model"):
        RegionClassifier.load(bad)
    with pytest.raises(ValueError, match="features must be"):
        detector.classifier.predict_proba(np.zeros((2, 3)))
    assert len(LABELS) == len(REGION_CLASSES) + 1


def test_cli_detect_regions(tmp_path, frames):
    import cv2

    img = tmp_path / "street.png"
    cv2.imwrite(str(img), cv2.cvtColor(frames[0].image, cv2.COLOR_RGB2BGR))
    out = tmp_path / "det.json"
    r = subprocess.run([sys.executable, "-m", "holoscene", "detect", str(img), "--detector", "regions",
                        "--out", str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    recs = json.loads(out.read_text())
    assert recs and {d["category"] for d in recs} <= set(REGION_CLASSES)
    assert (tmp_path / "det.png").is_file()


def test_shipped_model_is_tracked():
    """The model the package loads is the committed file (it ships in the wheel, also when installed)."""
    assert DEFAULT_MODEL.is_file()
    root = Path(__file__).resolve().parents[2]
    rel = Path("python/holoscene/detect/models") / DEFAULT_MODEL.name
    out = subprocess.run(["git", "ls-files", "--error-unmatch", str(rel)], cwd=root, capture_output=True)
    assert out.returncode == 0
    assert (root / rel).read_bytes() == DEFAULT_MODEL.read_bytes()


def test_eval_detect_scores_regions(tmp_path):
    from holoscene.pipelines.eval_detect import EvalDetectConfig, run_eval_detect
    from holoscene.sim.street import generate_street
    from holoscene.sim.street.config import StreetConfig

    generate_street(tmp_path, StreetConfig(seed=HELD_OUT_SEEDS[0] + 1, frames=2), progress=False)
    m = run_eval_detect(tmp_path, None, EvalDetectConfig(regions=True))
    reg = m["regions"]
    assert set(reg) == {"road", "sidewalk", "sky"} and reg["road"]["num_gt"] >= 2
    assert reg["road"]["ap"] >= 0.8 and reg["sky"]["ap"] >= 0.5, reg
    assert m["ms_per_frame"]["regions"] > 0
    assert "regions" not in run_eval_detect(tmp_path, None, EvalDetectConfig(max_frames=1))


def test_context_model_takes_region_detections(frames, detector, tmp_path):
    """The context model, learned from street labels, knows every region class the detector reports."""
    from holoscene.context.model import ContextModel
    from holoscene.context.scenes import scenes_from_street
    from holoscene.sim.street import generate_street
    from holoscene.sim.street.config import StreetConfig

    generate_street(tmp_path, StreetConfig(seed=HELD_OUT_SEEDS[0] + 2, frames=2), progress=False)
    model = ContextModel.fit(scenes_from_street(tmp_path))
    assert set(REGION_CLASSES) <= set(model.classes)
    dets = detector.detect(frames[0].image, frames[0].disparity)
    res = model.infer(dets, seed=0)
    assert not res.unknown
    assert len(res.detections) == len(dets) and {d.category for d in res.detections} == {d.category for d in dets}
