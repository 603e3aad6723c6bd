"""Box refinement of the context model (holoscene.context.boxes): on toy street scenes whose detector merges
some vehicles with the space beside them (a box too wide, reaching towards the image centre), the learned
correction moves such a box back onto its vehicle (its IoU with the labelled box rises) and leaves exact
boxes where they are; classes whose boxes are already right are not refined (the cross-fitted guard); with
``refine_boxes`` off the output is bit-identical to a model without a box model; save / load keeps it."""
import numpy as np
import pytest

from holoscene.context import ContextConfig, ContextModel
from holoscene.context.boxes import BoxModel, fit_box_model, refine_boxes
from holoscene.detect.detection import Detection
from holoscene.detect.evaluate import GroundTruthBox, iou_matrix

from test_context_model import SIZE, toy_scenes


def _widen_inner(box, factor):
    """The box grown by ``factor`` x its width on the side towards the image centre column."""
    x0, y0, x1, y1 = box
    w = x1 - x0
    if (x0 + x1) / 2 < SIZE[0] / 2:
        return (x0, y0, min(x1 + factor * w, SIZE[0]), y1)
    return (max(x0 - factor * w, 0.0), y0, x1, y1)


def _frames(seed, n=40):
    """Every labelled object detected; half of the vehicles merged with their inner neighbourhood (box 2.2x
    as wide: IoU 0.45, a false positive), the rest and the sky / road exact."""
    rng = np.random.default_rng(seed)
    frames, gts = [], []
    for sc in toy_scenes(n, seed=seed):
        dets = []
        for o in sc.objects:
            box = o.box
            if o.category == "vehicle" and rng.random() < 0.5:
                box = _widen_inner(box, 1.2)
            dets.append(Detection(o.category, float(rng.uniform(0.4, 0.9)), box))
        frames.append(dets)
        gts.append([GroundTruthBox(o.category, o.box) for o in sc.objects])
    return frames, gts


@pytest.fixture(scope="module")
def fitted():
    model = ContextModel.fit(toy_scenes())
    frames, gts = _frames(1)
    return model, model.fit_boxes(frames, gts, SIZE)


def test_merged_vehicle_box_moves_onto_its_vehicle(fitted):
    _, m = fitted
    assert m.box_model.classes == ["vehicle"]  # sky, road and pedestrians were exact: nothing to refine
    assert m.box_guard["vehicle"] > 0 and m.box_guard["sky"] == 0
    refined = ContextModel(m.potentials, m.tree, ContextConfig(refine_boxes=True), m.image_size, m.calibration,
                           m.geometry, m.box_model)
    truth = (400.0, 220.0, 470.0, 260.0)                 # a vehicle right of the centre, on the road
    merged = _widen_inner(truth, 1.2)                     # reaches 84 px further towards the centre
    frame = [Detection("sky", 0.8, (0, 0, 640, 160)), Detection("road", 0.8, (0, 188, 640, 360)),
             Detection("vehicle", 0.6, merged), Detection("vehicle", 0.7, (100, 230, 180, 280))]
    out = refined.infer(frame, seed=3).detections
    iou = lambda a, b: float(iou_matrix(np.array([a]), np.array([b]))[0, 0])
    assert iou(merged, truth) < 0.5 < iou(out[2].box, truth)
    assert iou(out[3].box, frame[3].box) > 0.8          # an exact box stays on its vehicle
    assert out[0].box == frame[0].box and out[1].box == frame[1].box  # unrefined classes untouched
    # the scores are the unrefined model's: refinement moves boxes only
    plain = m.infer(frame, seed=3).detections
    assert [d.score for d in out] == [d.score for d in plain]


def test_refinement_raises_matches_on_held_out_frames(fitted):
    _, m = fitted
    frames, gts = _frames(7, n=20)
    before = after = 0
    for dets, g in zip(frames, gts):
        G = np.array([x.box for x in g if x.category == "vehicle"])
        b = np.array([d.box for d in dets if d.category == "vehicle"])
        r = refine_boxes(m.box_model, b, ["vehicle"] * len(b), SIZE)
        before += int((iou_matrix(b, G).max(axis=1) >= 0.5).sum())
        after += int((iou_matrix(r, G).max(axis=1) >= 0.5).sum())
    assert after > before + 0.3 * before


def test_refinement_off_is_bit_identical(fitted):
    model, m = fitted
    assert m.config.refine_boxes is True  # the default: a fitted box model is used
    m = ContextModel(m.potentials, m.tree, ContextConfig(refine_boxes=False), m.image_size, m.calibration,
                     m.geometry, m.box_model)
    frame = [Detection("sky", 0.8, (0, 0, 640, 160)), Detection("vehicle", 0.6, (150, 220, 420, 260)),
             Detection("pedestrian", 0.5, (55, 171, 91, 280)), Detection("cone", 0.5, (5, 5, 9, 9))]
    a, b = model.infer(frame, seed=5), m.infer(frame, seed=5)
    assert [(d.category, d.score, d.box) for d in a.detections] == [(d.category, d.score, d.box) for d in b.detections]
    assert a.ratios == b.ratios and a.configuration == b.configuration and a.horizon == b.horizon


def test_save_load_keeps_the_box_model(fitted, tmp_path):
    _, m = fitted
    on = ContextModel(m.potentials, m.tree, ContextConfig(refine_boxes=True), m.image_size, None, m.geometry,
                      m.box_model)
    back = ContextModel.load(on.save(tmp_path / "m.json"))
    assert back.config.refine_boxes and back.box_model.classes == ["vehicle"]
    frame = [Detection("vehicle", 0.6, (150, 220, 420, 260)), Detection("road", 0.8, (0, 188, 640, 360))]
    assert [d.box for d in back.infer(frame, seed=2).detections] == [d.box for d in on.infer(frame, seed=2).detections]


def test_bad_input_and_edge_cases(fitted, tmp_path):
    _, m = fitted
    with pytest.raises(ValueError, match="ground_truth"):
        fit_box_model([[]], [], SIZE, ["vehicle"])
    with pytest.raises(ValueError, match="image_size"):
        fit_box_model([[]], [[]], (0, 10), ["vehicle"])
    with pytest.raises(ValueError, match="categories"):
        refine_boxes(m.box_model, np.zeros((2, 4)), ["vehicle"], SIZE)
    # a bad image size or box array: ValueError naming it (not boxes moved off the image, nor an IndexError)
    for bad in [(0, 0), (-640, 480), (np.nan, 480), (np.inf, 480), (640,), None, ("a", "b")]:
        with pytest.raises(ValueError, match="image_size"):
            refine_boxes(m.box_model, np.zeros((1, 4)) + [1, 1, 5, 5], ["vehicle"], bad)
        with pytest.raises(ValueError, match="image_size"):
            fit_box_model([[]], [[]], bad, ["vehicle"])
    with pytest.raises(ValueError, match="boxes"):
        refine_boxes(m.box_model, np.zeros((2, 3)), ["vehicle"] * 2, SIZE)
    with pytest.raises(ValueError, match="vehicle"):
        BoxModel.from_dict({"coef": {"vehicle": [[0.0] * 4] * 2}})
    # no frames / no detections: an empty model, nothing refined
    empty, net = fit_box_model([[], []], [[], []], SIZE, ["vehicle"])
    assert empty.coef == {} and net == {"vehicle": 0}
    # a NaN box stays as it was; a box at the image edge stays inside the image and at least 1 px wide
    r = refine_boxes(m.box_model, np.array([[np.nan, 1, 2, 3], [630, 300, 640, 301]]), ["vehicle"] * 2, SIZE)
    assert np.isnan(r[0, 0]) and (r[1, 2] <= SIZE[0]) and r[1, 2] - r[1, 0] >= 1 and r[1, 3] - r[1, 1] >= 1
    on = ContextModel(m.potentials, m.tree, ContextConfig(refine_boxes=True), m.image_size, None, m.geometry,
                      m.box_model)
    assert on.infer([], seed=0).detections == []
