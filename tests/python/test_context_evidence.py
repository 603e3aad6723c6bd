"""The evidence guards (holoscene.context.evidence; ContextConfig.evidence_context / evidence_boxes): the
weighted AP of reweighted frames against the evaluation of the frames actually repeated; a step whose held-back
gain rests on one box is not kept while a gain seen on many boxes is; at the model level a thin class's box
refinement, which the net-hit guard passes, is left as the detector gave it, while a well-evidenced class keeps
its refinement and its calibrated context terms, and with the options off the model is as before."""
import numpy as np
import pytest

from holoscene.context import ContextConfig, ContextModel
from holoscene.context.boxes import fit_box_model
from holoscene.context.evidence import TOLERANCE, Evidence, ap_gain_evidence, weighted_ap
from holoscene.context.evidence import _outcomes
from holoscene.detect.detection import Detection
from holoscene.detect.evaluate import GroundTruthBox, evaluate_detections, iou_matrix

from test_context_boxes import _frames as merged_vehicle_frames
from test_context_calibration import _toy_frames
from test_context_model import SIZE, toy_scenes


def _random_frames(rng, n):
    frames, gts = [], []
    for _ in range(n):
        g = [GroundTruthBox("vehicle", (100.0 * j, 50.0, 100.0 * j + 60.0, 110.0), ignore=j == 3)
             for j in range(int(rng.integers(0, 5)))]
        d = [Detection("vehicle", float(rng.random()), (100.0 * j + rng.normal(0, 12), 50.0, 100.0 * j + 60.0, 110.0))
             for j in range(int(rng.integers(0, 6)))]
        frames.append(d)
        gts.append(g)
    return frames, gts


def test_weighted_ap_is_the_ap_of_the_repeated_frames():
    rng = np.random.default_rng(0)
    frames, gts = _random_frames(rng, 15)
    out = _outcomes(frames, gts, "vehicle", 0.5)
    assert weighted_ap(*out, np.ones((1, 15)))[0] == pytest.approx(evaluate_detections(frames, gts, "vehicle").ap)
    w = rng.integers(0, 3, size=(5, 15)).astype(float)
    ap = weighted_ap(*out, w)
    for b in range(5):
        idx = np.repeat(np.arange(15), w[b].astype(int))
        peer = evaluate_detections([frames[i] for i in idx], [gts[i] for i in idx], "vehicle").ap
        assert ap[b] == pytest.approx(peer, abs=1e-12)


def _ranked_frames(n, rng, gain_in=None):
    """``n`` frames with 3 labelled vehicles each, every one detected plus 2 false positives; raw scores
    random, the step's scores put the correct ones first in the frames of ``gain_in`` (default all)."""
    raw, step, gts = [], [], []
    for k in range(n):
        boxes = [(100.0 * j, 50.0, 100.0 * j + 60.0, 110.0) for j in range(5)]
        gts.append([GroundTruthBox("vehicle", b) for b in boxes[:3]])
        s = rng.random(5)
        raw.append([Detection("vehicle", float(v), b) for v, b in zip(s, boxes)])
        good = gain_in is None or k in gain_in
        step.append([Detection("vehicle", float((v + (1.0 if good and j < 3 else 0.0)) / 2), b)
                     for j, (v, b) in enumerate(zip(s, boxes))])
    return raw, step, gts


def test_one_box_is_not_evidence_but_many_boxes_are():
    rng = np.random.default_rng(1)
    raw, step, gts = _ranked_frames(40, rng)
    many = ap_gain_evidence(step, raw, gts, "vehicle")
    assert many.labelled == 120 and many.gain > 10 and many.lcb > 0 and many.keep
    # One labelled pedestrian in 40 frames, ranked below a false positive by the detector and above it by the
    # step: the held-back AP doubles (+50 points) on the strength of one box. Its bound is far below -1.
    ped_gt = [[GroundTruthBox("pedestrian", (10.0, 10.0, 30.0, 70.0))] if k == 5 else [] for k in range(40)]
    fp = Detection("pedestrian", 0.6, (500.0, 10.0, 520.0, 70.0))
    ped_raw = [[Detection("pedestrian", 0.4, (10.0, 10.0, 30.0, 70.0))] if k == 5 else [fp] if k == 6 else []
               for k in range(40)]
    ped_step = [[Detection("pedestrian", 0.9, d.box) for d in f] if k == 5 else f for k, f in enumerate(ped_raw)]
    thin = ap_gain_evidence(ped_step, ped_raw, ped_gt, "pedestrian")
    assert thin.labelled == 1 and thin.gain == pytest.approx(50.0) and thin.lcb < -TOLERANCE and not thin.keep
    # The same one-box change among many well-ranked boxes moves the class by less than the tolerance: kept.
    # A step that changes nothing has no gain and is not taken; a loss is never kept.
    assert ap_gain_evidence(raw, raw, gts, "vehicle") == Evidence(0.0, 0.0, 120)
    assert not ap_gain_evidence(raw, step, gts, "vehicle").keep
    # The same frames with the gain in a few of them only: a smaller gain and a bound below it.
    few = ap_gain_evidence(*_ranked_frames(40, np.random.default_rng(1), gain_in={3, 17})[1::-1], gts, "vehicle")
    assert 0 < few.gain < many.gain and few.gain - few.lcb > 0
    # No frames or no labelled box: no evidence; frames that do not line up: ValueError.
    assert ap_gain_evidence([], [], [], "vehicle") == Evidence(0.0, 0.0, 0)
    one_block = ap_gain_evidence(step[:2], raw[:2], gts[:2], "vehicle")   # nothing to leave out: no bound
    assert one_block.gain > 0 and one_block.lcb == -100.0 and not one_block.keep
    with pytest.raises(ValueError, match="with_step"):
        ap_gain_evidence(step[:3], raw, gts, "vehicle")
    with pytest.raises(ValueError, match="block"):
        ap_gain_evidence(step, raw, gts, "vehicle", block=0)


def _thin_pedestrian_frames(seed, n=60):
    """The merged-vehicle frames (test_context_boxes) with every pedestrian detected 10 % of its height too
    low (IoU 0.82: correct, and a shift the refinement learns) except one in frame 7, 35 % too low (IoU 0.48:
    a false positive that the learned shift brings to IoU 0.6)."""
    frames, gts = merged_vehicle_frames(seed, n)
    for k, f in enumerate(frames):
        first = True
        for i, d in enumerate(f):
            if d.category == "pedestrian":
                x0, y0, x1, y1 = d.box
                dy = (0.35 if (k == 7 and first) else 0.1) * (y1 - y0)
                first = False
                f[i] = Detection("pedestrian", d.score, (x0, y0 + dy, x1, min(y1 + dy, SIZE[1])))
    return frames, gts


def test_thin_class_refinement_is_left_alone_and_a_well_evidenced_one_kept():
    frames, gts = _thin_pedestrian_frames(1)
    _, net = fit_box_model(frames, gts, SIZE, ["vehicle", "pedestrian"])
    model = ContextModel.fit(toy_scenes())
    plain = model.fit_boxes(frames, gts, SIZE)
    guarded = ContextModel(model.potentials, model.tree, ContextConfig(evidence_boxes=True), model.image_size,
                           geometry=model.geometry).fit_boxes(frames, gts, SIZE)
    ev = guarded.evidence["boxes"]
    assert net["pedestrian"] >= 1 and "pedestrian" in plain.box_model.classes  # the hit count passes it
    assert not ev["pedestrian"].keep and ev["pedestrian"].lcb < -TOLERANCE        # one box: thin evidence
    assert ev["vehicle"].keep and ev["vehicle"].lcb > 0
    assert guarded.box_model.classes == ["vehicle"] and guarded.box_guard == plain.box_guard
    # The vehicle refinement still raises matches on new frames; the pedestrian boxes are the detector's.
    test, test_gt = _thin_pedestrian_frames(9, 20)
    for dets in test[:5]:
        out = guarded.infer(dets, SIZE, seed=0).detections
        for d, o in zip(dets, out):
            if d.category == "pedestrian":
                assert o.box == d.box
    vb = lambda fr: [[d for d in f if d.category == "vehicle"] for f in fr]
    refined = [guarded.infer(d, SIZE, seed=k).detections for k, d in enumerate(test)]
    ap_raw = evaluate_detections(vb(test), test_gt, "vehicle").ap
    assert evaluate_detections(vb(refined), test_gt, "vehicle").ap > ap_raw + 0.1


def test_calibration_keeps_well_evidenced_context_and_is_unchanged_when_off():
    model = ContextModel.fit(toy_scenes())
    train, train_gt = _toy_frames(1)
    on = ContextModel(model.potentials, model.tree, ContextConfig(evidence_context=True), model.image_size,
                      geometry=model.geometry).calibrate(train, train_gt)
    off = model.calibrate(train, train_gt)
    ev = on.evidence["context"]
    # The sky vehicles: the context separates them on every held-back block, so vehicle keeps its context term.
    assert ev["vehicle"].keep and on.calibration["vehicle"] == off.calibration["vehicle"]
    assert on.calibration["vehicle"][2] > 0
    for c, p in on.calibration.items():  # every other class with a score model ranks by its raw score
        if c not in ev or not ev[c].keep:
            assert p[2:] == (0.0, 0.0, 0.0)
    assert off.evidence == {}
    # A detector that already ranks the sky vehicles last: the context cannot raise the held-back AP.
    ranked = [[Detection(d.category, 0.05 if k == len(f) - 1 else 0.95, d.box) for k, d in enumerate(f)]
              for f in train]
    guarded = ContextModel(model.potentials, model.tree, ContextConfig(evidence_context=True), model.image_size,
                           geometry=model.geometry).calibrate(ranked, train_gt)
    assert not guarded.evidence["context"]["vehicle"].keep and guarded.calibration["vehicle"][2:] == (0.0, 0.0, 0.0)
