"""Spatial relations on hand-placed boxes (Python and C++ definitions agree), learned potentials on
hand-made scenes, and the labelled-scenes JSON."""
import json

import numpy as np
import pytest

from holoscene import _core
from holoscene.context import (RELATIONS, LabelledScene, SceneObject, box_states, learn_potentials, load_scenes,
                               relations, write_scenes)
from holoscene.context.potentials import Potentials

ROAD = (0, 200, 640, 360)
CAR = (100, 250, 200, 300)
SKY = (0, 0, 640, 150)
SIDE = (300, 190, 400, 230)  # centre row 210 lies within the road's rows, only 75 % of it inside the road


@pytest.mark.parametrize("a, b, rel", [(CAR, ROAD, "inside"), (ROAD, CAR, "around"), (SKY, ROAD, "above"),
                                       (ROAD, SKY, "below"), (SIDE, ROAD, "beside"), (CAR, CAR, "inside"),
                                       ((0, 0, 10, 10), (100, 100, 110, 110), "above"),
                                       ((100, 100, 110, 110), (0, 0, 10, 10), "below"),
                                       ((0, 100, 10, 110), (50, 90, 60, 120), "beside")])
def test_relations_of_hand_placed_boxes(a, b, rel):
    assert RELATIONS[int(relations([a], [b])[0, 0])] == rel
    assert RELATIONS[_core.context.relation_of_boxes(np.array(a, float), np.array(b, float))] == rel


def test_python_and_cpp_relations_agree_on_random_boxes():
    rng = np.random.default_rng(1)
    xy = rng.uniform(0, 100, (200, 2, 2))
    boxes = np.concatenate([xy.min(axis=1), xy.max(axis=1) + 1], axis=1)
    R = relations(boxes[:100], boxes[100:])
    for i in range(0, 100, 7):
        for j in range(0, 100, 3):
            assert R[i, j] == _core.context.relation_of_boxes(boxes[i], boxes[100 + j])


def test_box_states():
    s = box_states([[100, 50, 300, 150]], (400, 200))
    assert s[0] == pytest.approx([0.5, 0.5, np.log(0.5), np.log(0.5)])
    with pytest.raises(ValueError, match="image_size"):
        box_states([[0, 0, 1, 1]], (0, 10))


def _scenes():
    size = (640, 360)
    return [LabelledScene("0", size, [SceneObject("sky", SKY), SceneObject("road", ROAD), SceneObject("car", CAR)]),
            LabelledScene("1", size, [SceneObject("sky", SKY), SceneObject("road", ROAD)]),
            LabelledScene("2", size, [SceneObject("road", ROAD), SceneObject("car", CAR),
                                      SceneObject("car", (300, 260, 380, 320))])]


def test_cooccurrence_relations_and_offsets_on_hand_made_scenes():
    P = learn_potentials(_scenes())
    assert P.classes == ["car", "road", "sky"]
    c, r, s = (P.index(k) for k in ("car", "road", "sky"))
    assert P.cooccurrence.tolist() == [[2, 2, 1], [2, 3, 2], [1, 2, 2]]  # scenes holding both
    assert P.relation_counts[c, r].tolist() == [3, 0, 0, 0, 0]            # three cars inside the road
    assert P.relation_counts[r, c].tolist() == [0, 3, 0, 0, 0]            # the road around them
    assert P.relation_counts[s, r].tolist() == [0, 0, 2, 0, 0]            # the sky above the road, twice
    assert P.relation_counts[c, c].sum() == 0
    assert P.relation[c, r] == pytest.approx(np.array([4, 1, 1, 1, 1]) / 8)  # Laplace-smoothed
    assert P.phi[r, s] == pytest.approx(2 / np.sqrt(3 * 2))
    # Offsets of the road's state given a car's: the road centre is 30 .. 10 px (of 360) below.
    road_cv, car_cvs = 280 / 360, np.array([275, 275, 290]) / 360
    assert P.offset_lo[c, r, 1] == pytest.approx(np.quantile(road_cv - car_cvs, 0.02))
    assert P.offset_hi[c, r, 1] == pytest.approx(np.quantile(road_cv - car_cvs, 0.98))
    assert np.all(P.offset_lo <= P.offset_hi) and np.all(P.volume > 0)
    # A pair never seen together keeps an uninformative interval.
    assert Potentials.from_dict(json.loads(json.dumps(P.to_dict()))).to_dict() == P.to_dict()


def test_learn_potentials_bad_input():
    with pytest.raises(ValueError, match="scenes must not be empty"):
        learn_potentials([])
    with pytest.raises(ValueError, match="quantiles"):
        learn_potentials(_scenes(), quantiles=(0.9, 0.1))


def test_scenes_json_round_trip(tmp_path):
    path = write_scenes(tmp_path / "s.json", _scenes())
    back = load_scenes(path)
    assert [s.to_dict() for s in back] == [s.to_dict() for s in _scenes()]
    doc = json.loads(path.read_text())
    assert doc["format"] == "holoscene.labelled_scenes" and doc["version"] == 1
    doc["scenes"][0]["objects"][0]["box"] = [5, 5, 1, 1]
    (tmp_path / "bad.json").write_text(json.dumps(doc))
    with pytest.raises(ValueError, match=r"scenes\[0\].objects\[0\]: box"):
        load_scenes(tmp_path / "bad.json")
    doc["version"] = 7
    (tmp_path / "v7.json").write_text(json.dumps(doc))
    with pytest.raises(ValueError, match="unsupported version 7"):
        load_scenes(tmp_path / "v7.json")
    with pytest.raises(OSError):
        load_scenes(tmp_path / "missing.json")


def test_visual_genome_import(tmp_path):
    from holoscene.context import scenes_from_visual_genome

    objs = [{"image_id": 7, "objects": [{"object_id": 1, "x": 10, "y": 20, "w": 30, "h": 40, "names": ["Man"]},
                                        {"object_id": 2, "x": 0, "y": 100, "w": 200, "h": 50, "names": ["road"]},
                                        {"object_id": 3, "x": 5, "y": 5, "w": 0, "h": 9, "names": ["dot"]}]},
            {"image_id": 8, "objects": [{"object_id": 4, "x": 1, "y": 2, "w": 3, "h": 4, "names": ["sky"]}]}]
    (tmp_path / "objects.json").write_text(json.dumps(objs))
    (tmp_path / "image_data.json").write_text(json.dumps([{"image_id": 7, "width": 800, "height": 600}]))
    s = scenes_from_visual_genome(tmp_path / "objects.json", tmp_path / "image_data.json",
                                  class_map={"man": "pedestrian", "road": "road"})
    assert [x.id for x in s] == ["7", "8"] and s[0].image_size == (800, 600)
    assert s[0].objects == [SceneObject("pedestrian", (10, 20, 40, 60)), SceneObject("road", (0, 100, 200, 150))]
    assert s[1].objects == [] and s[1].image_size == (1, 1)
    kept = scenes_from_visual_genome(tmp_path / "objects.json")
    assert [o.category for o in kept[0].objects] == ["man", "road"] and kept[1].image_size == (4, 6)
    (tmp_path / "bad.json").write_text(json.dumps({"objects": []}))
    with pytest.raises(ValueError, match="must be a list"):
        scenes_from_visual_genome(tmp_path / "bad.json")
