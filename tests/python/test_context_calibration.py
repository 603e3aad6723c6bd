"""Score calibration of the context model (holoscene.context.calibration): greedy matching on hand-placed
boxes, the logistic score model recovered from data drawn from it, a context that carries no information
kept out (c = 0), and a calibrated model that ranks a toy detector's context-inconsistent false positives
below its correct detections when the detector's own scores cannot tell them apart."""
import json

import numpy as np
import pytest

from holoscene.context import ContextModel
from holoscene.context.calibration import MIN_EACH, context_guard, fit_score_model, match_detections, raw_score_model
from holoscene.detect.detection import Detection
from holoscene.detect.evaluate import GroundTruthBox, evaluate_detections

from test_context_model import SIZE, toy_scenes


def test_match_detections_on_hand_placed_boxes():
    gts = [GroundTruthBox("vehicle", (0, 0, 10, 10)), GroundTruthBox("vehicle", (50, 50, 60, 60), ignore=True),
           GroundTruthBox("sky", (0, 0, 100, 20))]
    dets = [Detection("vehicle", 0.5, (0, 0, 10, 10)),      # correct
            Detection("vehicle", 0.9, (0, 0, 10, 11)),      # higher score: takes the box first
            Detection("vehicle", 0.7, (50, 50, 60, 60)),    # an ignored box: don't care
            Detection("vehicle", 0.8, (200, 0, 210, 10)),   # no box: wrong
            Detection("road", 0.8, (0, 0, 100, 20))]        # no road GT: wrong
    assert match_detections(dets, gts).tolist() == [0, 1, -1, 0, 0]
    assert match_detections([], gts).tolist() == []


def test_fit_score_model_recovers_the_logistic_model():
    rng = np.random.default_rng(0)
    n = 4000
    s = rng.uniform(0.05, 0.95, n)
    llr = rng.normal(0, 1.5, n)
    z = -0.5 + 1.5 * np.log(s / (1 - s)) + 0.8 * llr
    y = (rng.random(n) < 1 / (1 + np.exp(-z))).astype(float)
    a, b, c = fit_score_model(s, llr, y, beta=0.5, l2=0.01)
    assert a == pytest.approx(-0.5, abs=0.15) and b == pytest.approx(1.5, abs=0.15) and c == pytest.approx(0.8, abs=0.1)
    # A context that points the wrong way is not learned inverted: c = 0, the raw ranking stays.
    _, b2, c2 = fit_score_model(s, -llr, y, beta=0.5, l2=0.01)
    assert c2 == 0.0 and b2 > 1.0
    # Too few correct (or wrong) detections: no model.
    few = np.zeros(50)
    few[: MIN_EACH - 1] = 1
    assert fit_score_model(s[:50], llr[:50], few, beta=0.5) is None


def _toy_frames(seed):
    """Frames of the toy scenes seen by a detector whose scores say nothing: every GT object detected,
    plus one vehicle in the sky per frame, all with uniform random scores."""
    rng = np.random.default_rng(seed)
    frames, gts = [], []
    for sc in toy_scenes(30, seed=seed):
        d = [Detection(o.category, float(rng.uniform(0.3, 0.9)), o.box) for o in sc.objects]
        x = rng.uniform(0, 500)
        d.append(Detection("vehicle", float(rng.uniform(0.3, 0.9)), (x, 10.0, x + 80.0, 60.0)))
        frames.append(d)
        gts.append([GroundTruthBox(o.category, o.box) for o in sc.objects])
    return frames, gts


def test_calibrated_model_ranks_inconsistent_false_positives_last(tmp_path):
    model = ContextModel.fit(toy_scenes())
    train, train_gt = _toy_frames(1)
    cal = model.calibrate(train, train_gt)
    assert set(cal.calibration) == set(model.classes)
    a, b, c, d, e = cal.calibration["vehicle"]
    assert b > 0 and c > 0          # the context separates the sky vehicles, the raw score does not
    assert d >= 0 and e >= 0        # geometry and containment exponents: never inverted
    assert cal.calibration["pedestrian"] == (0.0, 1.0, 0.0, 0.0, 0.0)   # never wrong in training: its score is kept
    # Cross-fitted ratios (a model per frame) are used as given; one per frame is required.
    half = ContextModel.fit(toy_scenes(30, seed=7))
    crossed = model.calibrate(train, train_gt, ratio_models=[half] * len(train))
    assert crossed.calibration["vehicle"] != cal.calibration["vehicle"] and crossed.calibration["vehicle"][2] > 0
    with pytest.raises(ValueError, match="ratio_models"):
        model.calibrate(train, train_gt, ratio_models=[half])
    test, test_gt = _toy_frames(2)
    raw = evaluate_detections(test, test_gt, "vehicle").ap
    out = [cal.infer(d, seed=k).detections for k, d in enumerate(test)]
    assert evaluate_detections(out, test_gt, "vehicle").ap > raw + 0.05
    # Save / load keeps the calibration and gives identical inference; a malformed one is refused.
    back = ContextModel.load(cal.save(tmp_path / "cal.json"))
    assert back.calibration == cal.calibration
    assert [d.score for d in back.infer(test[0], seed=4).detections] == \
        [d.score for d in cal.infer(test[0], seed=4).detections]
    doc = json.loads((tmp_path / "cal.json").read_text())
    doc["calibration"]["vehicle"] = [1.0, "x"]
    (tmp_path / "bad.json").write_text(json.dumps(doc))
    with pytest.raises(ValueError, match="calibration"):
        ContextModel.load(tmp_path / "bad.json")
    with pytest.raises(ValueError, match="ground_truth"):
        model.calibrate(train, train_gt[:-1])
    assert "calibration" not in model.to_dict()   # an uncalibrated model's file is unchanged


def _guard_frames(seed, informative_score):
    """40 frames of 6 vehicles each (3 labelled, 3 far from any label) with per detection a context feature
    log LR = +-2 (+ noise) that tells correct from wrong, and a raw score that does (``informative_score``:
    correct 0.8-0.9, wrong 0.1-0.2) or does not (uniform 0.3-0.9)."""
    rng = np.random.default_rng(seed)
    frames, gts, feats = [], [], []
    for _ in range(40):
        dets, g, f = [], [], []
        for j in range(6):
            ok = j < 3
            box = (100.0 * j, 50.0, 100.0 * j + 60.0, 110.0)
            s = rng.uniform(0.8, 0.9) if (ok and informative_score) else rng.uniform(0.1, 0.2) \
                if informative_score else rng.uniform(0.3, 0.9)
            dets.append(Detection("vehicle", float(s), box))
            if ok:
                g.append(GroundTruthBox("vehicle", box))
            f.append([(2.0 if ok else -2.0) * (0 if informative_score else 1) + rng.normal(0, 3.0), 0.0, 0.0])
        frames.append(dets)
        gts.append(g)
        feats.append({"vehicle": (list(range(6)), np.array(f))})
    return frames, gts, feats


def test_context_guard_keeps_a_context_that_helps_both_halves_and_drops_noise():
    # Raw score says nothing, the context feature does: held-back AP rises on both halves.
    frames, gts, feats = _guard_frames(0, informative_score=False)
    g = context_guard(frames, gts, feats, ["vehicle"], beta=0.5)
    assert len(g["vehicle"]) == 2 and min(g["vehicle"]) > 5.0
    # The raw score ranks perfectly (AP 1), the feature is noise: its terms can only lower the held-back AP.
    frames, gts, feats = _guard_frames(1, informative_score=True)
    g = context_guard(frames, gts, feats, ["vehicle"], beta=0.5)
    assert max(g["vehicle"]) <= 0.0
    # Its fallback ranks like the raw score: logit s' = a + b logit s with b > 0, context terms zero.
    s = np.array([d.score for f in frames for d in f])
    y = np.array([1.0 if j < 3 else 0.0 for f in frames for j in range(6)])
    a, b, *rest = raw_score_model(s, y, beta=0.5)
    assert b > 0 and rest == [0.0, 0.0, 0.0]
    # Too few frames to split, or a class too small to fit on a half: no entry (no evidence either way).
    assert context_guard(frames[:1], gts[:1], feats[:1], ["vehicle"], beta=0.5) == {}
    assert context_guard(frames[:2], gts[:2], feats[:2], ["vehicle"], beta=0.5) == {}  # 3 correct a half


def test_calibrate_guard_reports_per_class_gains_and_is_off_by_default():
    model = ContextModel.fit(toy_scenes())
    train, train_gt = _toy_frames(1)
    cal = model.calibrate(train, train_gt, guard_context=True)
    # The sky vehicles: the context separates them on both halves, so vehicle keeps its context term.
    assert min(cal.context_guard["vehicle"]) > 0 and cal.calibration["vehicle"][2] > 0
    for c, p in cal.calibration.items():   # every class the guard did not pass ranks by its raw score
        if not (c in cal.context_guard and min(cal.context_guard[c]) > 0):
            assert p[2:] == (0.0, 0.0, 0.0)
    off = model.calibrate(train, train_gt)
    assert off.context_guard == {} and off.calibration["vehicle"] == cal.calibration["vehicle"]
    # A detector that already ranks the sky vehicles last (AP 1): the context cannot raise a held-back AP,
    # so the guarded calibration keeps vehicle's raw ranking; unguarded it uses the context.
    ranked = [[Detection(d.category, 0.05 if k == len(f) - 1 else 0.95, d.box) for k, d in enumerate(f)]
              for f in train]
    guarded, plain = model.calibrate(ranked, train_gt, guard_context=True), model.calibrate(ranked, train_gt)
    assert max(guarded.context_guard["vehicle"]) <= 0
    assert guarded.calibration["vehicle"][2:] == (0.0, 0.0, 0.0) != plain.calibration["vehicle"][2:]
    assert guarded.calibration["vehicle"][1] > 0
