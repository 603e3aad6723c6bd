"""ContextModel: an inconsistent detection (a vehicle in the sky) is down-weighted and a consistent one is
not; save / load gives identical inference; defined behaviour on unknown classes, empty frames, single
detections and degenerate covariances."""
import json

import numpy as np
import pytest

from holoscene.context import ContextConfig, ContextModel, LabelledScene, SceneObject
from holoscene.detect.detection import Detection

SIZE = (640, 360)


def toy_scenes(n=60, seed=0):
    """Street-like labelled scenes: sky on top, road below the horizon, vehicles standing on the road
    (the nearer, the bigger), pedestrians on the road's sides."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        horizon = rng.uniform(170, 200)
        objs = [SceneObject("sky", (0, 0, 640, horizon - rng.uniform(5, 40))),
                SceneObject("road", (0, horizon + rng.uniform(0, 8), 640, 360))]
        for _ in range(int(rng.integers(1, 5))):
            bottom = rng.uniform(horizon + 10, 350)
            h = 0.55 * (bottom - horizon)
            w = h * rng.uniform(1.2, 2.0)
            cx = rng.uniform(w / 2, 640 - w / 2)
            objs.append(SceneObject("vehicle", (cx - w / 2, bottom - h, cx + w / 2, bottom)))
        for _ in range(int(rng.integers(0, 3))):
            bottom = rng.uniform(horizon + 10, 340)
            h = 1.2 * (bottom - horizon)
            cx = rng.choice([rng.uniform(20, 150), rng.uniform(490, 620)])
            objs.append(SceneObject("pedestrian", (cx - h / 6, bottom - h, cx + h / 6, bottom)))
        out.append(LabelledScene(str(k), SIZE, objs))
    return out


@pytest.fixture(scope="module")
def model():
    return ContextModel.fit(toy_scenes())


def frame():
    return [Detection("sky", 0.8, (0, 0, 640, 160)), Detection("road", 0.8, (0, 188, 640, 360)),
            Detection("vehicle", 0.6, (300, 230, 380, 280)),   # on the road: consistent
            Detection("vehicle", 0.6, (200, 40, 280, 90)),     # in the sky: inconsistent
            Detection("pedestrian", 0.6, (55, 171, 91, 280))]  # on the roadside, its height fits


def test_vehicle_in_the_sky_is_down_weighted(model):
    dets = frame()
    res = model.infer(dets)
    road_car, sky_car = res.detections[2], res.detections[3]
    assert sky_car.score < 0.5 * dets[3].score        # strongly down-weighted
    assert road_car.score >= dets[2].score             # the consistent one is not
    assert res.ratios[3] < 1 < res.ratios[2]
    assert res.detections[4].score >= dets[4].score    # pedestrian beside the road: consistent
    # The root configuration is the consistent scene: the vehicle on the road.
    assert res.configuration["vehicle"] == dets[2].box and res.configuration["sky"] == dets[0].box
    # The re-weighting is learned, not a rule: with no sky-road-vehicle context learned, nothing changes.
    flat = ContextModel.fit([LabelledScene("x", SIZE, [SceneObject("vehicle", (0, 0, 10, 10))])])
    again = flat.infer(dets)
    assert [d.score for d in again.detections if d.category == "vehicle"] == pytest.approx([0.6, 0.6], rel=1e-12)
    assert again.unknown == ["pedestrian", "road", "sky"]


def test_same_seed_same_result_and_exact_agrees(model):
    a = model.infer(frame(), seed=3)
    b = model.infer(frame(), seed=3)
    assert [d.score for d in a.detections] == [d.score for d in b.detections]
    exact = ContextModel(model.potentials, model.tree, ContextConfig(exact=True), model.image_size,
                         geometry=model.geometry)
    e = exact.infer(frame(), seed=3)
    assert np.allclose([d.score for d in a.detections], [d.score for d in e.detections], atol=0.05)


def test_save_load_round_trip_gives_identical_inference(model, tmp_path):
    path = model.save(tmp_path / "model.json")
    doc = json.loads(path.read_text())
    assert doc["format"] == "holoscene.context_model" and doc["version"] == 2
    back = ContextModel.load(path)
    assert back.tree.levels == model.tree.levels and back.classes == model.classes
    r1, r2 = model.infer(frame(), seed=5), back.infer(frame(), seed=5)
    assert [d.to_dict() for d in r1.detections] == [d.to_dict() for d in r2.detections]
    assert r1.configuration == r2.configuration
    doc["version"] = 99
    (tmp_path / "v99.json").write_text(json.dumps(doc))
    with pytest.raises(ValueError, match="unsupported version 99"):
        ContextModel.load(tmp_path / "v99.json")
    with pytest.raises(OSError):
        ContextModel.load(tmp_path / "missing.json")


def test_defined_behaviour_on_odd_input(model):
    assert model.infer([]).detections == [] and model.infer([]).configuration == {}
    one = [Detection("vehicle", 0.7, (300, 230, 380, 280))]
    no_geometry = ContextModel(model.potentials, model.tree, model.config, model.image_size)
    assert no_geometry.infer(one).detections[0].score == pytest.approx(0.7)  # no other detection to compare with
    alone = model.infer(one)  # the learned horizon still judges it: only the geometry factor acts
    assert 0 < alone.detections[0].score < 1 and alone.horizon is not None
    assert alone.ratios[0] == pytest.approx(model.infer(one, seed=5).ratios[0])  # no particles involved
    odd = frame() + [Detection("cyclist", 0.5, (10, 10, 30, 40))]
    res = model.infer(odd)
    assert res.unknown == ["cyclist"] and res.detections[-1] == odd[-1]
    degenerate = ContextModel(model.potentials, model.tree, ContextConfig(sigma=(0, 0, 0, 0)), model.image_size,
                              geometry=model.geometry)
    scores = [d.score for d in degenerate.infer(frame()).detections]
    assert np.isfinite(scores).all() and all(0 <= s <= 1 for s in scores)
    many = [Detection("vehicle", 0.5, (300 + i, 230, 380 + i, 280)) for i in range(300)] + frame()
    small_l = ContextModel(model.potentials, model.tree, ContextConfig(particles=20), model.image_size,
                           geometry=model.geometry)
    assert np.isfinite([d.score for d in small_l.infer(many).detections]).all()
    with pytest.raises(ValueError, match="image_size"):
        model.infer(frame(), image_size=(0, 10))
