"""Scene geometry (horizon / height) and same-class containment factors of the context model."""
import json

import numpy as np
import pytest

from holoscene.context import ContextConfig, ContextModel, LabelledScene, SceneObject
from holoscene.context.calibration import fit_score_model
from holoscene.context.geometry import GeometryModel, containment, geometry_factors, learn_geometry
from holoscene.context.geometry_reference import numpy_containment, numpy_geometry_factors
from holoscene.detect.detection import Detection
from holoscene.pipelines.adas import DEFAULT_CONTEXT_MODEL

W, H = 640, 360
K = {"vehicle": 0.35, "pedestrian": 0.9}  # image height / (foot row - horizon row): metric height / camera height


def _object(cat, vh, vf):
    h = K[cat] * (vf - vh) * H
    x = float(np.random.default_rng(int(vf * 1e6)).uniform(0, W - 2 * h))
    return SceneObject(cat, (x, vf * H - h, x + (1.6 if cat == "vehicle" else 0.4) * h, vf * H))


def scene(vh, feet, k=0):
    objs = [SceneObject("sky", (0.0, 0.0, W, vh * H - 5)), SceneObject("road", (0.0, vh * H, W, H))]
    objs += [_object("vehicle" if i % 3 else "pedestrian", vh, vf) for i, vf in enumerate(feet)]
    return LabelledScene(f"s{k}", (W, H), objs)


@pytest.fixture(scope="module")
def scenes():
    rng = np.random.default_rng(0)
    horizons = rng.uniform(0.42, 0.58, 30)  # the camera pitches from scene to scene
    return [scene(v, rng.uniform(v + 0.05, 0.98, 6), k) for k, v in enumerate(horizons)], horizons


def test_containment_on_hand_placed_boxes():
    boxes = np.array([[0, 0, 100, 100], [10, 10, 50, 50], [50, 0, 150, 100], [300, 300, 310, 310]], float)
    np.testing.assert_allclose(containment(boxes), [0.5, 1.0, 0.5, 0.0])
    # Only inside a better-ranked box: the big box (rank 1) is not inside anything better than itself.
    np.testing.assert_allclose(containment(boxes, order=np.array([1, 2, 0, 3])), [0.5, 1.0, 0.0, 0.0])
    assert containment(boxes[:1]).tolist() == [0.0]


def test_learned_horizon_and_heights_recover_the_scenes_geometry(scenes):
    sc, horizons = scenes
    g = learn_geometry(sc, ["pedestrian", "road", "sky", "vehicle"])
    assert g.horizon[0] == pytest.approx(horizons.mean(), abs=0.01)
    assert g.horizon[1] == pytest.approx(horizons.std(), abs=0.01)
    assert {"vehicle", "pedestrian", "road"} <= set(g.ground) and "sky" not in g.ground
    # A new scene with its horizon at 0.53: the detections alone locate it.
    test = scene(0.53, [0.62, 0.7, 0.8, 0.9, 0.95, 0.75], 99)
    boxes = np.array([o.box for o in test.objects])
    cats = [o.category for o in test.objects]
    _, _, horizon = geometry_factors(g, boxes, cats, np.full(len(cats), 0.9), H, 0.2)
    assert horizon == pytest.approx(0.53, abs=0.01)
    # A vehicle twice as tall as its foot row allows, and one floating above the horizon, lose against the
    # consistent ones; the sky (above the horizon by nature) does not.
    x0, y0, x1, y1 = test.objects[2].box
    tall = [x0, y1 - 2 * (y1 - y0), x1, y1]
    floating = [x0, 0.3 * H - (y1 - y0), x1, 0.3 * H]
    fg2, _, _ = geometry_factors(g, np.vstack([boxes, [tall, floating]]), cats + ["vehicle", "vehicle"],
                                 np.full(len(cats) + 2, 0.9), H, 0.2)
    consistent = fg2[[i for i, c in enumerate(cats) if c == "vehicle"]]
    assert fg2[-2] < 0.5 * consistent.min() and fg2[-1] < 0.5 * consistent.min()
    assert consistent.min() > 1 and fg2[0] > 1


def test_a_fragment_inside_a_better_box_of_its_class_is_down_weighted(scenes):
    sc, _ = scenes
    model = ContextModel.fit(sc)
    test = scene(0.5, [0.7, 0.85, 0.95], 7)
    car = next(o for o in test.objects if o.category == "vehicle")
    x0, y0, x1, y1 = car.box
    fragment = (x0 + 0.1 * (x1 - x0), y0, x0 + 0.6 * (x1 - x0), y1)  # the left half of the same car
    dets = [Detection(o.category, 0.8, o.box) for o in test.objects] + [Detection("vehicle", 0.7, fragment)]
    res = model.infer(dets, seed=1)
    off = ContextModel(model.potentials, model.tree, ContextConfig(containment=False), model.image_size,
                       geometry=model.geometry).infer(dets, seed=1)
    # the fragment: a containment factor of about eps^beta (never wholly inside a car of its own in training)
    eps, beta = model.config.outlier, model.config.context_weight
    assert res.ratios[-1] / off.ratios[-1] == pytest.approx(eps ** beta, rel=0.1)
    assert res.detections[-1].score < off.detections[-1].score
    i = dets.index(next(d for d in dets if d.box == car.box))
    assert res.detections[i].score == pytest.approx(off.detections[i].score)  # the whole car: unaffected
    assert res.horizon == pytest.approx(0.5, abs=0.02)


def test_version_1_model_files_load_and_infer_as_before(tmp_path, scenes):
    doc = json.loads(open(DEFAULT_CONTEXT_MODEL).read())
    assert doc["version"] == 2 and "geometry" in doc  # the shipped model uses the geometry factors
    doc["version"] = 1  # the same model as a version 1 file: no geometry
    del doc["geometry"]
    # uncalibrated and without box corrections, so the scores below follow the plain Bayes rule
    doc.pop("calibration", None)
    doc.pop("boxes", None)
    (tmp_path / "v1.json").write_text(json.dumps(doc))
    shipped = ContextModel.load(tmp_path / "v1.json")
    assert shipped.geometry is None
    from holoscene.context.nbp import run_nbp
    from holoscene.context.relations import box_states

    dets = [Detection("sky", 0.9, (0, 0, 640, 150)), Detection("road", 0.8, (0, 190, 640, 360)),
            Detection("vehicle", 0.6, (300, 200, 380, 260)), Detection("vehicle", 0.6, (100, 20, 160, 60))]
    res = shipped.infer(dets, (640, 360), seed=2)
    cfg = shipped.config
    cls = [d.category for d in dets]
    states = {c: box_states([d.box for d in dets if d.category == c], (640, 360)) for c in set(cls)}
    scores = {c: np.array([d.score for d in dets if d.category == c]) for c in set(cls)}
    nbp = run_nbp(shipped.tree, shipped.potentials, states, scores, particles=cfg.particles, votes=cfg.votes,
                  sigma=cfg.sigma, proposals=cfg.proposals, outlier=cfg.outlier, seed=2)
    lr = nbp.ratio["vehicle"] ** cfg.context_weight
    s = np.array([0.6, 0.6])
    assert [d.score for d in res.detections[2:len(dets)]] == pytest.approx(s * lr / (s * lr + 1 - s), rel=1e-12)
    assert res.horizon is None
    # Written again it is version 2; a version 2 file round-trips its geometry and inference exactly.
    model = ContextModel.fit(sc := scenes[0])
    model.save(tmp_path / "m.json")
    again = ContextModel.load(tmp_path / "m.json")
    assert again.to_dict() == json.loads((tmp_path / "m.json").read_text()) and again.geometry is not None
    frame = [Detection(o.category, 0.7, o.box) for o in sc[3].objects]
    assert [d.score for d in again.infer(frame, seed=4).detections] == \
        [d.score for d in model.infer(frame, seed=4).detections]
    doc = model.to_dict()
    doc["geometry"]["horizon"] = [0.5, -1.0]
    (tmp_path / "bad.json").write_text(json.dumps(doc))
    with pytest.raises(ValueError, match="bad.json.*horizon"):
        ContextModel.load(tmp_path / "bad.json")
    del doc["geometry"]["r_prob"]
    (tmp_path / "bad2.json").write_text(json.dumps(doc))
    with pytest.raises(ValueError, match="bad2.json"):
        ContextModel.load(tmp_path / "bad2.json")
    assert GeometryModel.from_dict(model.geometry.to_dict()).to_dict() == model.geometry.to_dict()
    # a histogram of the wrong length: the error names the field (was: numpy's "cannot reshape array of size")
    c = next(iter(model.geometry.cont_prob))
    for field, bad in (("r_any", [0.5]), ("cont_prob", {c: [[0.1] * 10]})):
        doc = model.to_dict()
        doc["geometry"][field] = bad if field == "r_any" else {**doc["geometry"][field], **bad}
        (tmp_path / "bad3.json").write_text(json.dumps(doc))
        with pytest.raises(ValueError, match=f"bad3.json.*{field}"):
            ContextModel.load(tmp_path / "bad3.json")


def test_score_model_weights_each_factor_by_its_evidence():
    rng = np.random.default_rng(3)
    y = rng.random(400) < 0.6
    informative = np.where(y, 1.0, -1.0) + rng.normal(0, 0.5, 400)
    noise = rng.normal(0, 1.0, 400)
    inverted = -informative
    a, b, c1, c2, c3 = fit_score_model(np.full(400, 0.5), np.stack([informative, noise, inverted], 1), y, 0.5, 1.0)
    assert c1 > 1.0 and c2 < 0.5 and c3 == 0.0  # an inverted factor is switched off, not used upside down
    assert fit_score_model(np.full(4, 0.5), np.zeros((4, 3)), np.array([1, 0, 1, 0]), 0.5) is None


def test_core_factors_equal_the_numpy_reference(scenes):
    """The C++ factors (what inference uses) against the plain numpy definition, on jittered frames with
    every class, an unknown class, a NaN score, feet above the horizon and nested boxes."""
    sc, _ = scenes
    g = learn_geometry(sc, ["pedestrian", "road", "sky", "vehicle"])
    rng = np.random.default_rng(5)
    for k in range(12):
        objs = sc[k].objects
        boxes = np.array([o.box for o in objs], np.float64)
        cats = [o.category for o in objs]
        boxes = np.vstack([boxes, boxes[2:] * rng.uniform(0.9, 1.1, (len(boxes) - 2, 4)),
                           [[10, 10, 60, 40], [20, 12, 40, 30], [0, 0, 5, 5]]])
        boxes[:, 2:] = np.maximum(boxes[:, 2:], boxes[:, :2] + 1)
        cats = cats + cats[2:] + ["vehicle", "vehicle", "bicycle"]
        scores = rng.uniform(0, 1, len(cats))
        scores[k % len(cats)] = np.nan
        got = geometry_factors(g, boxes, cats, scores, H, 0.2)
        ref = numpy_geometry_factors(g, boxes, cats, scores, H, 0.2)
        np.testing.assert_allclose(got[0], ref[0], rtol=1e-9)
        np.testing.assert_allclose(got[1], ref[1], rtol=1e-12)
        assert got[2] == pytest.approx(ref[2], rel=1e-12)
        assert (got[0] != 1).sum() > len(objs) and (got[1] < 1).any()  # real factors, not all ones
        order = rng.permutation(len(boxes))
        np.testing.assert_allclose(containment(boxes, order), numpy_containment(boxes, order), rtol=1e-12)
    assert geometry_factors(g, np.zeros((0, 4)), [], np.zeros(0), H, 0.2)[2] == g.horizon[0]
    with pytest.raises(ValueError, match="order"):
        containment(boxes, order[:2])
    with pytest.raises(ValueError, match="height"):
        geometry_factors(g, boxes, cats, scores, 0.0, 0.2)


def test_bad_geometry_arguments_are_value_errors_naming_them():
    g = ContextModel.load(DEFAULT_CONTEXT_MODEL).geometry
    box = np.array([[100, 150, 200, 250.]])
    with pytest.raises(ValueError, match="boxes must be"):
        containment(np.zeros((2, 3)))
    two = np.array([[0, 0, 10, 10], [2, 2, 5, 5.]])
    for order in ([np.nan, 1], [np.inf, 1], ["a", 1], [None, 1], [10**30, 1]):  # were: bare int() errors, TypeError
        with pytest.raises(ValueError, match="order must be"):
            containment(two, order)
    with pytest.raises(ValueError, match="boxes must be"):
        geometry_factors(g, np.zeros((1, 5)), ["vehicle"], np.array([0.9]), 360.0, 0.1)
    for grid in (10**12, 1, 2.5, True):  # 10**12 used to reach pybind as a TypeError, then a grid x n allocation
        with pytest.raises(ValueError, match="grid must be"):
            geometry_factors(g, box, ["vehicle"], np.array([0.9]), 360.0, 0.1, grid=grid)
    # A NaN score counts as 0 (defined); a NaN or inverted box, or a non-finite image height, is an error
    # naming it (it used to get a made-up factor).
    fg, fc, horizon = geometry_factors(g, np.vstack([box, box + 5]), ["vehicle", "pedestrian"],
                                       np.array([np.nan, 0.5]), 360.0, 0.1)
    assert np.all(np.isfinite(fg)) and np.all(np.isfinite(fc)) and np.isfinite(horizon)
    for bad in (np.full((1, 4), np.nan), np.array([[100, 150, 90, 250.]]), np.array([[100, 150, np.inf, 250.]])):
        with pytest.raises(ValueError, match="boxes row 0"):
            geometry_factors(g, bad, ["vehicle"], np.array([0.9]), 360.0, 0.1)
        with pytest.raises(ValueError, match="boxes row 0"):
            containment(bad)
    for H in (np.inf, np.nan, -1.0):
        with pytest.raises(ValueError, match="height"):
            geometry_factors(g, box, ["vehicle"], np.array([0.9]), H, 0.1)
