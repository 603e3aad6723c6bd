"""Issue 13: what the fuzzers of the later formats and kernels found (context model, street scenes, S-AOG
priors, tracker); the priors input is also replayed from fuzz/regressions/priors/ by the smoke test."""
import json
from pathlib import Path

import numpy as np
import pytest

import holoscene.context as ctx
from holoscene.context import ContextModel
from holoscene.context.scenes import load_scenes
from holoscene.detect.detection import Detection
from holoscene.scenegraph.priors import ScenePriors
from holoscene.track.lift import LiftedDetections
from holoscene.track.tracker import MultiObjectTracker

MODEL = Path(ctx.__file__).parent / "models" / "street_context.json"


def test_context_model_with_a_merge_of_an_unknown_node_is_valueerror(tmp_path):
    d = json.loads(MODEL.read_text())
    d["tree"]["merges"][0][0] = ["s0ky"]  # was a KeyError deep in inference
    (tmp_path / "m.json").write_text(json.dumps(d))
    with pytest.raises(ValueError, match=r"merges\[0\] must join two current nodes"):
        ContextModel.load(tmp_path / "m.json")
    assert ContextModel.load(MODEL).classes  # the shipped model still loads


def test_context_model_with_a_link_outside_its_nodes_is_valueerror(tmp_path):
    d = json.loads(MODEL.read_text())
    a, b, _ = d["tree"]["merges"][0]
    d["tree"]["merges"][0][2] = [b[0], a[0]]  # the link reversed: its ends are not in (left, right)
    (tmp_path / "m.json").write_text(json.dumps(d))
    with pytest.raises(ValueError, match="merges"):
        ContextModel.load(tmp_path / "m.json")


@pytest.mark.parametrize("size", ["1e999", "3e9"])
def test_street_scene_with_a_huge_image_size_is_valueerror(tmp_path, size):
    p = tmp_path / "s.json"
    p.write_text('{"format": "holoscene.labelled_scenes", "version": 1, "scenes": [{"id": "a", "image_size": '
                 f'[{size}, 10], "objects": []}}]}}')  # was OverflowError (int(inf))
    with pytest.raises(ValueError, match="image_size"):
        load_scenes(p)


def test_priors_counting_instances_in_scenes_that_do_not_exist_is_valueerror(tmp_path):
    p = tmp_path / "p.json"
    p.write_text(json.dumps({"format": "holoscene.scene_priors", "version": 1, "scene_counts": {"kitchen": 1},
                             "instance_counts": {"kitchen": {"cup": {"1": 3}}}}))
    with pytest.raises(ValueError, match=r"instance_counts.kitchen.cup: counts 3 scenes, more than"):
        ScenePriors.load(p)  # was accepted: instance_probability 1.5


def test_priors_with_more_related_subjects_than_instances_is_valueerror(tmp_path):
    p = tmp_path / "p.json"
    p.write_text(json.dumps({"format": "holoscene.scene_priors", "version": 1, "scene_counts": {"kitchen": 2},
                             "instance_counts": {"kitchen": {"cup": {"1": 1}, "table": {"1": 2}}},
                             "relation_counts": {"kitchen": {"cup": {"support": {"table": 5}}}}}))
    with pytest.raises(ValueError, match=r"relation_counts.kitchen.cup.support.table: 5 subjects"):
        ScenePriors.load(p)  # was accepted: relation_probability > 1
    ok = json.loads(p.read_text())
    ok["relation_counts"]["kitchen"]["cup"]["support"]["table"] = 1
    p.write_text(json.dumps(ok))
    assert 0 < ScenePriors.load(p).relation_probability("kitchen", "cup", "support", "table") <= 1


def test_tracker_timestamp_jump_that_overflows_the_prediction_is_valueerror():
    tr = MultiObjectTracker()
    dets = [Detection("car", 0.9, (10.0, 10.0, 50.0, 40.0))]
    lifted = LiftedDetections.from_positions(dets, [[5.0, 1.0]], np.eye(2) * 0.1)
    tr.update(lifted, 0.0)
    tr.update(lifted, 0.1)
    with pytest.raises(ValueError, match="timestamp jumps by"):
        tr.update(lifted, 1e300)  # was OverflowError in dt ** 4
    r = tr.update(lifted, 0.2)  # the tracker state is untouched by the rejected frame
    assert all(np.isfinite(t.position).all() for t in r.tracks)


@pytest.mark.parametrize("obj", [{"object_id": 1, "names": 2}, {"object_id": 1, "names": ["cup"], "attributes": 5},
                                 {"object_id": [1], "names": ["cup"]}])
def test_visual_genome_field_of_the_wrong_type_is_valueerror(tmp_path, obj):
    from holoscene.scenegraph.visual_genome import import_visual_genome

    (tmp_path / "o.json").write_text(json.dumps([{"image_id": 1, "objects": [obj]}]))
    (tmp_path / "r.json").write_text(json.dumps([{"image_id": 1, "relationships": []}]))
    with pytest.raises(ValueError, match="o.json"):  # were TypeError tracebacks
        import_visual_genome(tmp_path / "o.json", tmp_path / "r.json")


def test_context_model_with_a_count_beyond_int64_is_valueerror(tmp_path):
    d = json.loads(MODEL.read_text())
    d["potentials"]["cooccurrence"][0][0] = 10**30  # was OverflowError from numpy
    (tmp_path / "m.json").write_text(json.dumps(d))
    with pytest.raises(ValueError, match="malformed field"):
        ContextModel.load(tmp_path / "m.json")
