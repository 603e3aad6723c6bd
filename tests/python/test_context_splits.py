"""Split hypotheses of the context model (holoscene.context.splits): on toy streets whose detector merges two
touching buildings into one box (the outer building at the box's outer edge, a lower one towards the image
centre), the learned templates propose both buildings, and the AP of held-out frames rises against the same
output without them; a class whose learned hypotheses do not help on held-back frames gets none (the
cross-fitted guard); bad input is a ValueError naming it; save / load keeps the inference identical."""
import numpy as np
import pytest

from holoscene.context import ContextConfig, ContextModel
from holoscene.context.scenes import LabelledScene, SceneObject
from holoscene.context.splits import (MIN_PRECISION, WITHIN_MARGIN, SplitClass, SplitModel, fit_split_model, split_hypotheses,
                                      template_pool, with_splits)
from holoscene.detect.detection import Detection
from holoscene.detect.evaluate import GroundTruthBox, evaluate_detections, iou_matrix

SIZE = (640, 360)


def _pair(rng, right: bool):
    """Two touching buildings on one side of the street: the outer (at the image edge) and a lower inner
    one; their union box."""
    foot = rng.uniform(200, 230)
    w_out, w_in = rng.uniform(90, 110), rng.uniform(130, 160)
    top_out, top_in = rng.uniform(10, 40), rng.uniform(70, 100)
    if right:
        outer = (640 - w_out, top_out, 640.0, foot)
        inner = (640 - w_out - w_in, top_in, 640 - w_out, foot - 4)
    else:
        outer = (0.0, top_out, w_out, foot)
        inner = (w_out, top_in, w_out + w_in, foot - 4)
    union = (min(outer[0], inner[0]), outer[1], max(outer[2], inner[2]), foot)
    return outer, inner, union


def _frames(seed, n=40, merge=0.5, with_inner=True):
    """Per frame: a sky and a road detected exactly, a building pair on each side; with probability ``merge``
    a pair is detected as one box (its union: a false positive, both buildings missed), else each building
    exactly. ``with_inner`` False: the merged box holds no inner building (a single wide one)."""
    rng = np.random.default_rng(seed)
    frames, gts = [], []
    for _ in range(n):
        dets = [Detection("sky", 0.9, (0, 0, 640, 60)), Detection("road", 0.9, (0, 230, 640, 360))]
        gt = [GroundTruthBox("sky", (0, 0, 640, 60)), GroundTruthBox("road", (0, 230, 640, 360))]
        for right in (False, True):
            outer, inner, union = _pair(rng, right)
            gt += [GroundTruthBox("building", outer)] + ([GroundTruthBox("building", inner)] if with_inner else [])
            if rng.random() < merge:
                if not with_inner:
                    gt[-1] = GroundTruthBox("building", union)
                dets.append(Detection("building", float(rng.uniform(0.5, 0.9)), union))
            else:
                dets.append(Detection("building", float(rng.uniform(0.5, 0.9)), outer))
                if with_inner:
                    dets.append(Detection("building", float(rng.uniform(0.5, 0.9)), inner))
        frames.append(dets)
        gts.append(gt)
    return frames, gts


def _boxes(frames):
    return [[d.box for d in f] for f in frames]


def _iou(a, b):
    return float(iou_matrix(np.array([a], float), np.array([b], float))[0, 0])


@pytest.fixture(scope="module")
def fitted():
    frames, gts = _frames(1)
    return fit_split_model(_boxes(frames), frames, gts, SIZE, ["building", "sky", "road"])


def test_merged_box_gets_both_buildings_proposed(fitted):
    model, guard = fitted
    assert sorted(model.classes) == ["building"]  # sky and road are exact: nothing to propose
    assert guard["building"]["placement"] in ("within", "below") and guard["sky"]["placement"] is None
    rng = np.random.default_rng(11)
    for right in (False, True):
        outer, inner, union = _pair(rng, right)
        assert _iou(union, outer) < 0.5 and _iou(union, inner) < 0.5
        boxes, cats, scores, parent = split_hypotheses(model, [union], ["building"], SIZE)
        assert set(cats) == {"building"} and (parent == 0).all() and ((scores > 0) & (scores <= 1)).all()
        assert max(_iou(b, outer) for b in boxes) >= 0.5 and max(_iou(b, inner) for b in boxes) >= 0.5
        # every hypothesis lies inside the detector's box
        assert (boxes[:, 0] >= union[0] - 1e-9).all() and (boxes[:, 2] <= union[2] + 1e-9).all()


def test_split_hypotheses_raise_held_out_ap(fitted):
    model, _ = fitted
    frames, gts = _frames(7, n=30)
    ext = [with_splits(model, f, b, SIZE) for f, b in zip(frames, _boxes(frames))]
    before = evaluate_detections(frames, gts, "building").ap
    after = evaluate_detections(ext, gts, "building").ap
    assert after > before + 0.1
    # the detections themselves are kept as they were, in order, before the hypotheses
    assert all(e[:len(f)] == f for e, f in zip(ext, frames))
    assert all(d.source == "split" for e, f in zip(ext, frames) for d in e[len(f):])


def test_guard_leaves_a_class_alone_where_splits_do_not_help():
    # the first half's merged boxes hold two buildings, the second half's wide boxes are one building each:
    # hypotheses learned on the first half are all wrong on the second (ranked within, they lower its AP)
    a, ga = _frames(3, n=20)
    b, gb = _frames(4, n=20, with_inner=False)
    model, guard = fit_split_model(_boxes(a + b), a + b, ga + gb, SIZE, ["building"])
    assert model.classes == {}
    assert guard["building"]["placement"] is None and guard["building"]["gain_within"] < 0
    # the same halves both with merges: split
    c, gc = _frames(5, n=20)
    model, guard = fit_split_model(_boxes(a + c), a + c, ga + gc, SIZE, ["building"])
    assert sorted(model.classes) == ["building"] and guard["building"]["gain_" + guard["building"]["placement"]] > 0


def test_guard_needs_held_back_hypotheses_as_precise_as_they_claim():
    """Held-back hypotheses ranked below every detection cannot lower the AP, so one lucky hit among many
    wrong boxes raises it: the first half has merges, the second only wide single buildings but for one merged
    box. The AP guard alone would pass the class; under MIN_PRECISION (each hypothesis claims P >= MIN_P)
    correct ones it gets none. With merges in both halves the precision is high and the class is split."""
    a, ga = _frames(3, n=40)
    b, gb = _frames(4, n=39, merge=0.9, with_inner=False)
    s = next(s for s in range(100) if sum(d.category == "building" for d in _frames(s, n=1)[0][0]) == 3)
    c, gc = _frames(s, n=1)  # one pair merged, the other detected exactly
    model, guard = fit_split_model(_boxes(a + b + c), a + b + c, ga + gb + gc, SIZE, ["building"])
    g = guard["building"]
    assert g["gain_below"] > 0 and 0 < g["correct"] < MIN_PRECISION * g["hypotheses"]
    assert g["placement"] is None and model.classes == {}
    d, gd = _frames(5, n=40)
    _, guard = fit_split_model(_boxes(a + d), a + d, ga + gd, SIZE, ["building"])
    assert guard["building"]["precision"] >= MIN_PRECISION and guard["building"]["placement"] is not None
    assert guard["building"]["precision"] == round(guard["building"]["correct"] / guard["building"]["hypotheses"], 4)


def test_bad_input_and_edge_cases(fitted):
    model, _ = fitted
    # a NaN or degenerate box adds no hypothesis; the others still do
    boxes, cats, _, parent = split_hypotheses(model, [(np.nan, 0, 10, 10), (5, 5, 5, 9), (300, 20, 640, 220)],
                                              ["building"] * 3, SIZE)
    assert len(boxes) and (parent == 2).all() and np.isfinite(boxes).all()
    with pytest.raises(ValueError, match="categories"):
        split_hypotheses(model, np.zeros((2, 4)), ["building"], SIZE)
    with pytest.raises(ValueError, match="boxes"):
        split_hypotheses(model, np.zeros((2, 3)), ["building"] * 2, SIZE)
    for bad in [(0, 0), (np.nan, 360), (640,), None]:
        with pytest.raises(ValueError, match="image_size"):
            split_hypotheses(model, np.zeros((0, 4)), [], bad)
    with pytest.raises(ValueError, match="frames"):
        fit_split_model([[]], [[], []], [[]], SIZE, ["building"])
    with pytest.raises(ValueError, match="detector_boxes"):
        fit_split_model([[(0, 0, 1, 1)]], [[]], [[]], SIZE, ["building"])
    # empty frames: nothing learned, nothing added
    empty, guard = fit_split_model([[], []], [[], []], [[], []], SIZE, ["building"])
    assert empty.classes == {} and guard["building"]["placement"] is None
    assert with_splits(model, [], [], SIZE) == []
    # a malformed model field: ValueError naming the class
    good = model.classes["building"].to_dict()
    for bad in [{**good, "placement": "top"}, {**good, "templates": [[0.5, 0, 0.2, 1]] * len(good["coef"])},
                {**good, "coef": [[np.nan, 0]] * len(good["coef"])}, {**good, "templates": [[0, 0, 1]]},
                {**good, "floor": 2.0}]:
        with pytest.raises(ValueError, match="building"):
            SplitModel.from_dict({"version": 1, "classes": {"building": bad}})
    with pytest.raises(ValueError, match="version"):
        SplitModel.from_dict({"version": 9, "classes": {}})
    assert len(template_pool()) == len({tuple(t) for t in template_pool().tolist()})


def _scenes(n, seed):
    """Labelled street scenes with the buildings of :func:`_pair` (for the context model's potentials)."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        objs = [SceneObject("sky", (0, 0, 640, 60)), SceneObject("road", (0, 230, 640, 360))]
        for right in (False, True):
            outer, inner, _ = _pair(rng, right)
            objs += [SceneObject("building", outer), SceneObject("building", inner)]
        out.append(LabelledScene(str(k), SIZE, objs))
    return out


def test_context_model_fit_splits_round_trip(tmp_path):
    base = ContextModel.fit(_scenes(30, 0), ContextConfig(split_boxes=True))
    frames, gts = _frames(2, n=30)
    m = base.fit_splits(frames, gts, SIZE)
    assert sorted(m.split_model.classes) == ["building"] and m.split_guard["building"]["placement"] is not None
    test, _ = _frames(9, n=3)
    res = m.infer(test[0], seed=4)
    n = len(test[0])
    assert len(res.detections) > n and len(res.ratios) == len(res.detections)
    # the detections are the model's output without splits, the hypotheses after them
    off = ContextModel.load(m.save(tmp_path / "m.json"))
    off.config.split_boxes = False
    plain = off.infer(test[0], seed=4)
    assert [(d.category, d.score, d.box) for d in res.detections[:n]] == \
        [(d.category, d.score, d.box) for d in plain.detections]
    back = ContextModel.load(m.save(tmp_path / "m.json"))
    assert back.config.split_boxes and back.split_model.to_dict() == m.split_model.to_dict()
    for k, f in enumerate(test):
        a, b = m.infer(f, seed=k), back.infer(f, seed=k)
        assert [(d.category, d.score, d.box, d.source) for d in a.detections] == \
            [(d.category, d.score, d.box, d.source) for d in b.detections]
    # a model without splits saves no such field, and an old file (no field) loads without splits
    d = base.to_dict()
    assert "splits" not in d and ContextModel.load(base.save(tmp_path / "o.json")).split_model is None
    assert m.infer([], seed=0).detections == []


def test_below_cannot_lower_the_ap_and_within_needs_a_clear_win_on_both_halves(fitted):
    frames, gts = _frames(1)
    _, guard = fitted
    g = guard["building"]
    diff = [w - b for w, b in zip(g["halves_within"], g["halves_below"])]
    assert len(diff) == 2 and (g["placement"] == "within") == (min(diff) >= WITHIN_MARGIN)
    # Without the margin the larger summed gain wins (the earlier rule); with a huge one always ``below``.
    _, old = fit_split_model(_boxes(frames), frames, gts, SIZE, ["building"], within_margin=0.0)
    ok = [p for p in ("within", "below") if min(old["building"]["halves_" + p]) >= 0]
    assert old["building"]["placement"] == max(ok, key=lambda p: old["building"]["gain_" + p])
    model, safe = fit_split_model(_boxes(frames), frames, gts, SIZE, ["building"], within_margin=100.0)
    assert safe["building"]["placement"] == "below" and model.classes["building"].placement == "below"
    # Why ``below`` is the safe one: on new frames whose detector ranks the buildings any way at all (scores
    # above the class's floor, half its lowest training score), the hypotheses below every detection never
    # lower the AP (they only add recall at the tail).
    rng = np.random.default_rng(5)
    for seed in (7, 8, 9):
        test, tgts = _frames(seed, n=20)
        test = [[Detection(d.category, float(rng.uniform(0.3, 1.0)), d.box) for d in f] for f in test]
        ext = [with_splits(model, f, b, SIZE) for f, b in zip(test, _boxes(test))]
        assert evaluate_detections(ext, tgts, "building").ap >= evaluate_detections(test, tgts, "building").ap


def test_fit_split_model_rejects_a_bad_within_margin():
    for bad in (-1.0, float("nan"), float("inf"), "1"):
        with pytest.raises(ValueError, match="within_margin"):
            fit_split_model([], [], [], SIZE, ["building"], within_margin=bad)
