"""S-AOG priors (eq. 7), back-off, MAP parse graph (eq. 1-6), labelled scenes, Visual Genome importer and
the learn-priors command."""
from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

import pytest

from holoscene.cli import main
from holoscene.scenegraph import SCENE_TYPES
from holoscene.scenegraph.parse import CandidateObject, CandidateRelation, map_parse_graph
from holoscene.scenegraph.priors import (DEFAULT_PRIORS_FILE, PriorsConfig, ScenePriors, branching_probabilities,
                                         default_priors, learn_priors)
from holoscene.scenegraph.scenes import (LabelledObject as O, LabelledRelation as R, LabelledScene, read_scenes,
                                         scenes_from_graph, write_scenes)
from holoscene.scenegraph.visual_genome import import_visual_genome

ROOT = Path(__file__).resolve().parents[2]


def toy_scenes() -> list[LabelledScene]:
    """3 offices (desks: 1, 1, 2; a cup on a desk in two), 1 kitchen (counter, cup on it)."""
    office = [
        LabelledScene("o1", "office", [O("desk", {"color": "brown"}), O("cup", {"color": "red"})],
                      [R(1, 0, "support", "on")]),
        LabelledScene("o2", "office", [O("desk", {"color": "brown"}), O("chair")], [R(1, 0, "adjacency")]),
        LabelledScene("o3", "office", [O("desk", {"color": "brown"}), O("desk", {"color": "white"}), O("cup")],
                      [R(2, 1, "support", "on")]),
    ]
    kitchen = [LabelledScene("k1", "kitchen", [O("counter", {"color": "white"}), O("cup", {"color": "red"})],
                             [R(1, 0, "support", "on")])]
    return office + kitchen


def test_eq7_branching_probabilities_are_normalised_counts():
    assert branching_probabilities({"a": 2, "b": 6}) == {"a": 0.25, "b": 0.75}
    assert branching_probabilities({"a": 0, "b": 3}, smoothing=1.0) == {"a": 0.2, "b": 0.8}
    with pytest.raises(ValueError, match="counts"):
        branching_probabilities({"a": -1, "b": 2})
    with pytest.raises(ValueError, match="at least one"):
        branching_probabilities({"a": 0})


def test_eq7_on_counted_toy_scenes():
    p = learn_priors(toy_scenes(), PriorsConfig(smoothing=0.0, min_instance_probability=0.0))
    prior = p.scene_prior()
    assert prior["office"] == pytest.approx(3 / 4) and prior["kitchen"] == pytest.approx(1 / 4)
    assert sum(prior.values()) == pytest.approx(1.0) and prior["bedroom"] == 0.0
    # instance-count Or-node of desks in offices: one desk in 2 of 3 offices, two in 1 of 3
    assert p.count_distribution("office", "desk") == pytest.approx({0: 0.0, 1: 2 / 3, 2: 1 / 3})
    assert p.count_distribution("office", "chair") == pytest.approx({0: 2 / 3, 1: 1 / 3})
    assert p.instance_probability("office", "desk", 1) == pytest.approx(1.0)
    assert p.instance_probability("office", "desk", 2) == pytest.approx(1 / 3)  # P(N >= 2 | N >= 1)
    assert p.instance_probability("office", "desk", 3) == pytest.approx(0.0)
    floored = learn_priors(toy_scenes(), PriorsConfig(smoothing=0.0, min_instance_probability=0.02))
    assert floored.instance_probability("office", "desk", 3) == 0.02  # more desks than ever seen: possible
    assert floored.instance_probability("kitchen", "desk", 1) == 0.0  # the first one is not floored
    assert p.instance_probability("office", "cup", 1) == pytest.approx(2 / 3)
    # attribute Or-node: desks in offices are brown 3 times out of 4
    assert p.attribute_probability("office", "desk", "color", "brown") == pytest.approx(3 / 4)
    # relation: 2 of the 2 office cups are on a desk; chairs: 1 of 1 adjacent to a desk (and the desk to it)
    assert p.relation_probability("office", "cup", "support", "desk") == pytest.approx(1.0)
    assert p.relation_probability("office", "desk", "adjacency", "chair") == pytest.approx(1 / 4)
    assert p.relation_probability("office", "desk", "support", "cup") == pytest.approx(0.0)
    # the raw counts over all scene types: 3 cups, 2 on a desk (offices), 1 on a counter (kitchen)
    assert p.relation_counts_of("cup", "support", "desk") == (2, 3)
    assert p.relation_counts_of("cup", "support", "counter") == (1, 3)
    assert p.relation_counts_of("cup", "parent", "desk") == (0, 3)
    with pytest.raises(ValueError, match="type"):
        p.relation_counts_of("cup", "under", "desk")
    # bare counts give zero probabilities; MAP still decides (a zero-prior scene type is never chosen)
    r = map_parse_graph([CandidateObject("counter", 0.9), CandidateObject("desk", 0.2)], [], p)
    assert r.scene_type == "kitchen" and r.scene_posterior["bedroom"] == 0.0 and r.objects == [0]


def test_backoff_formula_with_smoothing():
    """Scene ratio x/n backs off to the all-scene ratio g: (x + a g) / (n + a), g = (X + a u) / (N + a)."""
    a, u = 2.0, 0.5
    p = learn_priors(toy_scenes(), PriorsConfig(smoothing=a, unseen_probability=u))
    g = (3 + a * u) / (4 + a)  # desk present in 3 of 4 scenes
    assert p.instance_probability("kitchen", "desk", 1) == pytest.approx((0 + a * g) / (1 + a))
    g_cup_on_desk = (2 + a * u) / (3 + a)  # 2 of 3 cups are on desks
    assert p.relation_probability("kitchen", "cup", "support", "desk") == pytest.approx(
        (0 + a * g_cup_on_desk) / (1 + a))
    assert p.scene_prior()["bedroom"] == pytest.approx(a / (4 + 7 * a))


def test_unseen_category_backs_off_to_a_neutral_prior():
    p = learn_priors(toy_scenes())
    assert not p.knows("xylophone")
    for s in SCENE_TYPES:
        assert p.instance_probability(s, "xylophone", 1) == 0.5
        assert p.relation_probability(s, "xylophone", "support", "desk") == 0.5
        assert p.attribute_ratio(s, "xylophone", {"color": "red"}) == pytest.approx(1.0)
    base = [CandidateObject("desk", 0.9), CandidateObject("cup", 0.6)]
    r0 = map_parse_graph(base, [], p)
    r1 = map_parse_graph(base + [CandidateObject("xylophone", 0.3, {"color": "red"})], [], p)
    assert 2 in r1.objects and r1.object_posterior[2] == pytest.approx(0.3, abs=1e-6)  # the detector decides
    assert r1.scene_type == r0.scene_type
    for s in SCENE_TYPES:  # and it is no evidence for any scene type
        assert r1.scene_posterior[s] == pytest.approx(r0.scene_posterior[s], rel=1e-9, abs=1e-12)


def rooms_priors() -> ScenePriors:
    """Bedrooms always have a bed and a nightstand, mostly a lamp on the nightstand; kitchens a refrigerator
    and a counter, often a cup on the counter."""
    scenes = []
    for i in range(20):
        objs = [O("bed"), O("nightstand")] + ([O("lamp", {"color": "white"})] if i % 4 else [])
        rels = [R(2, 1, "support", "on")] if i % 4 else []
        scenes.append(LabelledScene(f"b{i}", "bedroom", objs, rels))
        objs = [O("refrigerator"), O("counter")] + ([O("cup")] if i % 2 else [])
        scenes.append(LabelledScene(f"k{i}", "kitchen", objs, [R(2, 1, "support", "on")] if i % 2 else []))
    return learn_priors(scenes)


def test_map_drops_implausible_low_score_objects_keeps_plausible_ones_and_picks_the_scene_type():
    p = rooms_priors()
    objs = [CandidateObject("bed", 0.9), CandidateObject("nightstand", 0.7),
            CandidateObject("lamp", 0.25, {"color": "white"}),  # low score, plausible in a bedroom
            CandidateObject("refrigerator", 0.25)]  # same low score, implausible in a bedroom
    rels = [CandidateRelation(2, 1, "support", 0.8), CandidateRelation(3, 0, "support", 0.3)]
    r = map_parse_graph(objs, rels, p)
    assert r.scene_type == "bedroom"
    assert max(r.scene_posterior, key=r.scene_posterior.get) == "bedroom"
    assert sum(r.scene_posterior.values()) == pytest.approx(1.0)
    assert r.objects == [0, 1, 2]  # the refrigerator is dropped
    assert r.object_posterior[3] < 0.05 <= r.object_posterior[2]
    assert r.object_posterior[2] > 0.25  # the grammar raised the plausible lamp above its detection score
    assert r.relations == [0]  # lamp on nightstand kept, the relation of the dropped refrigerator not
    # the same candidates seen as a kitchen: the refrigerator becomes plausible, the bed does not
    k = map_parse_graph([CandidateObject("refrigerator", 0.9), CandidateObject("counter", 0.8),
                         CandidateObject("bed", 0.25)], [], p)
    assert k.scene_type == "kitchen" and k.objects == [0, 1]
    fixed = map_parse_graph(objs, rels, p, scene_type="kitchen")  # a scene type known from a room tag
    assert fixed.scene_type == "kitchen" and 3 in fixed.objects and 0 in fixed.objects


def test_map_weak_detection_is_weak_evidence_for_the_rooms_that_expect_it():
    """False detections happen in any room: a low score lowers the evidence, it never reverses it."""
    p = rooms_priors()
    base = [CandidateObject("nightstand", 0.6), CandidateObject("counter", 0.6)]
    r0 = map_parse_graph(base, [], p)
    ratios = []
    for score in (0.2, 0.4, 0.8):
        r = map_parse_graph(base + [CandidateObject("bed", score)], [], p)
        ratios.append(r.scene_posterior["bedroom"] / r.scene_posterior["kitchen"])
    assert r0.scene_posterior["bedroom"] / r0.scene_posterior["kitchen"] < ratios[0] < ratios[1] < ratios[2]
    with pytest.raises(ValueError, match="base_rate"):
        map_parse_graph(base, [], p, base_rate=1.0)


def test_map_second_instance_of_a_single_object_category_is_less_plausible():
    p = rooms_priors()  # one bed per bedroom, always
    r = map_parse_graph([CandidateObject("bed", 0.9), CandidateObject("bed", 0.4), CandidateObject("nightstand", 0.9)],
                        [], p)
    assert r.object_posterior[0] > 0.9 and r.object_posterior[1] < 0.05  # the weaker duplicate is the 2nd bed
    assert r.objects == [0, 2]


def test_map_keeps_a_confident_instance_beyond_the_training_counts():
    p = default_priors()  # simulated conference rooms have at most 6 chairs
    assert p.count_distribution("conference_room", "chair").keys() <= {0, 1, 2, 3, 4, 5, 6}
    chairs = [CandidateObject("chair", 0.95 - 0.01 * i) for i in range(6)]
    r = map_parse_graph([CandidateObject("table", 0.9), *chairs, CandidateObject("chair", 0.9),
                         CandidateObject("chair", 0.3)], [], p, scene_type="conference_room")
    assert r.objects == [0, 1, 2, 3, 4, 5, 6, 7]  # the confident 7th chair stays, the weak 8th does not


def test_map_rejects_bad_candidates():
    p = rooms_priors()
    with pytest.raises(ValueError, match=r"objects\[0\].score"):
        map_parse_graph([CandidateObject("bed", 1.5)], [], p)
    with pytest.raises(ValueError, match=r"relations\[0\].object"):
        map_parse_graph([CandidateObject("bed", 0.5)], [CandidateRelation(0, 3, "support", 0.5)], p)
    with pytest.raises(ValueError, match=r"relations\[0\].type"):
        map_parse_graph([CandidateObject("bed", 0.5), CandidateObject("lamp", 0.5)],
                        [CandidateRelation(0, 1, "touching", 0.5)], p)
    with pytest.raises(ValueError, match="scene_type"):
        map_parse_graph([], [], p, scene_type="garage")
    import numpy as np  # scores and indices straight from numpy arrays are fine

    r = map_parse_graph([CandidateObject("lamp", np.float32(0.6)), CandidateObject("nightstand", np.float64(0.9))],
                        [CandidateRelation(np.int64(0), np.int64(1), "support", np.float32(0.9))], p)
    assert r.scene_type == "bedroom" and r.relations == [0]
    empty = map_parse_graph([], [], p)  # no evidence: the scene prior
    assert empty.objects == [] and empty.scene_posterior == pytest.approx(p.scene_prior())


def test_priors_save_load_round_trip(tmp_path):
    p = learn_priors(toy_scenes(), PriorsConfig(smoothing=0.5, unseen_probability=0.4), {"note": "toy"})
    path = tmp_path / "priors.json"
    p.save(path)
    q = ScenePriors.load(path)
    assert q.to_dict() == p.to_dict() and q.config == p.config and q.source == {"note": "toy"}
    for s in SCENE_TYPES:
        for c in ("desk", "cup", "chair", "counter", "unknown"):
            assert q.instance_probability(s, c, 1) == p.instance_probability(s, c, 1)
            assert q.relation_probability(s, c, "support", "desk") == p.relation_probability(s, c, "support", "desk")
    doc = json.loads(path.read_text())
    doc["version"] = 2
    path.write_text(json.dumps(doc))
    with pytest.raises(ValueError, match="version: 2 is not supported"):
        ScenePriors.load(path)
    doc["version"] = 1
    doc["instance_counts"]["office"]["desk"] = {"0": 3}
    path.write_text(json.dumps(doc))
    with pytest.raises(ValueError, match=r"instance_counts.office.desk"):
        ScenePriors.load(path)


def test_labelled_scenes_round_trip_and_validation(tmp_path):
    scenes = toy_scenes()
    write_scenes(tmp_path / "s.json", scenes, {"source": "toy"})
    assert read_scenes(tmp_path / "s.json") == scenes
    doc = json.loads((tmp_path / "s.json").read_text())
    doc["scenes"][0]["relations"][0]["object"] = 9
    (tmp_path / "bad.json").write_text(json.dumps(doc))
    with pytest.raises(ValueError, match=r"scenes\[0\].*relations\[0\].object"):
        read_scenes(tmp_path / "bad.json")
    with pytest.raises(ValueError, match="scene_type"):
        LabelledScene("x", "garage")


def test_simulator_ground_truth_becomes_one_scene_per_room():
    from holoscene.sim.indoor import build_world

    graph = build_world(["office", "kitchen", "bedroom"], 5).to_scene_graph()
    scenes = scenes_from_graph(graph, prefix="sim5/")
    assert [s.scene_type for s in scenes] == [r.scene_type for r in graph.rooms.values()]
    for s, room in zip(scenes, graph.rooms.values()):
        members = [o for o in graph.objects.values() if o.room == room.id]
        assert sorted(o.category for o in s.objects) == sorted(o.category for o in members)
        assert all("color" in o.attributes for o in s.objects)
        ids = [o.id for o in members]
        want = sorted((graph.objects[r.source].category, r.type, graph.objects[r.target].category)
                      for r in graph.relations if r.source in ids and r.target in ids)
        got = sorted((s.objects[r.subject].category, r.type, s.objects[r.object].category) for r in s.relations)
        assert got == want and got


def write_vg(d: Path) -> None:
    """A small dataset in Visual Genome's objects/relationships/attributes layout."""
    objects = [
        {"image_id": 1, "objects": [{"object_id": 10, "x": 0, "y": 0, "w": 9, "h": 9, "names": ["bed"]},
                                    {"object_id": 11, "names": ["night stand"], "synsets": ["table.n.02"]},
                                    {"object_id": 12, "names": ["lamp"]},
                                    {"object_id": 13, "names": ["bookshelf"]}]},
        {"image_id": 2, "objects": [{"object_id": 20, "names": ["tree"]}, {"object_id": 21, "names": ["sky"]}]},
        {"image_id": 3, "objects": [{"object_id": 30, "names": ["Couch"]}, {"object_id": 31, "names": ["cat"]}]},
    ]
    relationships = [
        {"image_id": 1, "relationships": [
            {"relationship_id": 1, "predicate": "ON", "subject": {"object_id": 12, "name": "lamp"},
             "object": {"object_id": 11, "names": ["night stand"]}},
            {"relationship_id": 2, "predicate": "has", "subject": {"object_id": 13, "names": ["bookshelf"]},
             "object": {"object_id": 14, "names": ["book"]}},  # an object only the relationship names
            {"relationship_id": 3, "predicate": "next to", "subject": {"object_id": 11, "names": ["night stand"]},
             "object": {"object_id": 10, "names": ["bed"]}},
            {"relationship_id": 4, "predicate": "wearing", "subject": {"object_id": 12, "names": ["lamp"]},
             "object": {"object_id": 10, "names": ["bed"]}}]},
        {"image_id": 2, "relationships": [
            {"relationship_id": 5, "predicate": "under", "subject": {"object_id": 20, "names": ["tree"]},
             "object": {"object_id": 21, "names": ["sky"]}}]},
        {"image_id": 3, "relationships": [
            {"relationship_id": 6, "predicate": "sitting on", "subject": {"object_id": 31, "names": ["cat"]},
             "object": {"object_id": 30, "names": ["Couch"]}}]},
    ]
    attributes = [{"image_id": 1, "attributes": [{"object_id": 12, "names": ["lamp"], "attributes": ["White", "tall"]},
                                                 {"object_id": 10, "names": ["bed"], "attributes": ["big"]}]}]
    for name, doc in (("objects", objects), ("relationships", relationships), ("attributes", attributes)):
        (d / f"{name}.json").write_text(json.dumps(doc))


def test_visual_genome_importer_applies_table_i(tmp_path):
    write_vg(tmp_path)
    scenes, summary = import_visual_genome(tmp_path / "objects.json", tmp_path / "relationships.json",
                                           tmp_path / "attributes.json", scene_types={3: "living_room"})
    by_id = {s.id: s for s in scenes}
    assert set(by_id) == {"vg/1", "vg/3"}  # image 2 has no anchor object and no given scene type
    assert summary["images"] == 3 and summary["images_without_scene_type"] == 1
    bedroom = by_id["vg/1"]
    assert bedroom.scene_type == "bedroom"  # inferred: bed and nightstand are bedroom anchors
    cats = [o.category for o in bedroom.objects]
    assert sorted(cats) == ["bed", "book", "lamp", "nightstand", "shelf"]  # synonyms resolved
    lamp = bedroom.objects[cats.index("lamp")]
    assert lamp.attributes == {"color": "white"}  # "tall" is no colour or size word
    assert bedroom.objects[cats.index("bed")].attributes == {"size": "large"}
    rels = sorted((cats[r.subject], r.type, r.specific, cats[r.object]) for r in bedroom.relations)
    assert rels == [("book", "parent", "inside", "shelf"),  # "bookshelf has book": reversed
                    ("lamp", "support", "on", "nightstand"),
                    ("nightstand", "adjacency", "next to", "bed")]
    assert summary["predicates_unmapped"] == 1 and summary["top_unmapped_predicates"] == [("wearing", 1)]
    living = by_id["vg/3"]
    assert living.scene_type == "living_room" and [o.category for o in living.objects] == ["sofa", "cat"]
    assert [(r.subject, r.type) for r in living.relations] == [(1, "support")]
    with pytest.raises(ValueError, match="scene_types"):
        import_visual_genome(tmp_path / "objects.json", tmp_path / "relationships.json", scene_types={1: "attic"})
    (tmp_path / "broken.json").write_text(json.dumps({"objects": []}))
    with pytest.raises(ValueError, match="Visual Genome's layout"):
        import_visual_genome(tmp_path / "broken.json", tmp_path / "relationships.json")


def test_learn_priors_cli_from_sim_seeds_visual_genome_and_files(tmp_path, capsys):
    write_vg(tmp_path)
    write_scenes(tmp_path / "toy.json", toy_scenes())
    out = tmp_path / "out" / "priors.json"
    rc = main(["learn-priors", str(tmp_path / "toy.json"), "--visual-genome", str(tmp_path), "--sim-seeds", "5:7",
               "--sim-rooms", "2", "--smoothing", "0.5", "--out", str(out), "--write-scenes",
               str(tmp_path / "used.json")])
    assert rc == 0
    p = ScenePriors.load(out)
    assert p.n_scenes == 4 + 2 + 2 * 2 and p.config.smoothing == 0.5  # toy + VG images 1 and 3 (a couch) + sim
    assert p.source["sim_seeds"] == [5, 7] and len(read_scenes(tmp_path / "used.json")) == p.n_scenes
    assert (out.parent / "priors_config.yaml").is_file()
    again = tmp_path / "again.json"  # deterministic: the same seeds give the same counts
    assert main(["learn-priors", "--sim-seeds", "5:7", "--sim-rooms", "2", "--out", str(again)]) == 0
    sim_only = ScenePriors.load(again)
    assert sim_only.n_scenes == 4
    assert main(["learn-priors", "--sim-seeds", "5:7", "--sim-rooms", "2", "--out", str(tmp_path / "b.json")]) == 0
    assert ScenePriors.load(tmp_path / "b.json").to_dict() == sim_only.to_dict()
    from holoscene.sim.indoor import build_world

    seq = tmp_path / "seq"  # a simulated sequence directory: its gt_graph.json, one scene per room
    seq.mkdir()
    build_world(["office", "kitchen"], 9).to_scene_graph().save(seq / "gt_graph.json")
    assert main(["learn-priors", str(seq), "--out", str(tmp_path / "seq.json")]) == 0
    from_seq = ScenePriors.load(tmp_path / "seq.json")
    assert from_seq.n_scenes == 2 and from_seq.scene_counts["office"] == from_seq.scene_counts["kitchen"] == 1
    capsys.readouterr()
    assert main(["learn-priors", "--out", str(tmp_path / "none.json")]) == 2
    assert "no labelled scenes" in capsys.readouterr().err
    assert main(["learn-priors", "--sim-seeds", "7:5", "--out", str(tmp_path / "none.json")]) == 2
    (tmp_path / "junk.json").write_text("{not json")
    (tmp_path / "other.json").write_text(json.dumps({"format": "something.else", "version": 1}))
    capsys.readouterr()
    for bad, message in (("junk.json", "not valid JSON"), ("other.json", "format 'something.else'"),
                         ("missing.json", "missing.json")):
        assert main(["learn-priors", str(tmp_path / bad), "--out", str(tmp_path / "none.json")]) == 2
        assert message in capsys.readouterr().err
    assert not (tmp_path / "none.json").exists()


def test_shipped_default_priors():
    p = default_priors()
    assert p.source["sim_seeds"] == [100000, 100300] and p.source["sim_rooms"] == 3
    assert all(p.scene_counts[s] > 50 for s in SCENE_TYPES)
    assert p.instance_probability("bedroom", "bed") > 0.9 > 0.05 > p.instance_probability("kitchen", "bed")
    assert p.relation_probability("office", "mouse", "support", "desk") > 0.5
    repo_copy = ROOT / "python" / "holoscene" / "scenegraph" / DEFAULT_PRIORS_FILE
    assert repo_copy.is_file()
    if (ROOT / ".git").exists():  # tracked, so scikit-build-core puts it into the wheel
        r = subprocess.run(["git", "check-ignore", "-q", str(repo_copy)], cwd=ROOT)
        assert r.returncode == 1
    assert math.isclose(sum(p.scene_prior().values()), 1.0)


def test_map_frame_evidence_keeps_a_well_seen_counter_in_an_office_and_drops_weak_fakes():
    """A kitchen and an office merged into one room typed "office" (dev seed 106's floor plan): the counter, seen in
    11 frames with score 0.88, is vetoed by the office prior on the score alone but kept when its frames count as
    evidence; a weak one-frame sink and a fake toilet seen in 3 frames at 0.5 are still dropped either way."""
    from holoscene.scenegraph.parse import detection_probability

    p = default_priors()
    for c in ("counter", "sink", "toilet"):  # offices in the priors have none of these
        assert p.instance_probability("office", c, 1) < 0.01
    office = [CandidateObject(c, 0.9, frames=20) for c in ("desk", "chair", "monitor", "keyboard")]
    cands = [*office, CandidateObject("counter", 0.88, frames=11), CandidateObject("sink", 0.4, frames=1),
             CandidateObject("toilet", 0.5, frames=3)]
    score_only = map_parse_graph(cands, [], p, scene_type="office")
    assert score_only.objects == [0, 1, 2, 3]  # main's rule: the well-seen counter is lost too
    seen = map_parse_graph(cands, [], p, scene_type="office", frame_evidence=True)
    assert seen.objects == [0, 1, 2, 3, 4]
    assert seen.object_posterior[5] < 0.05 and seen.object_posterior[6] < 0.05
    # n correlated looks count as sqrt(n) independent ones: 4 looks at 0.5 are as good as 2 independent ones
    assert detection_probability(0.5, 4) == pytest.approx(1 - 0.5 * 0.5)
    assert detection_probability(0.88, 1) == pytest.approx(0.88)
    one_frame = [CandidateObject(o.category, o.score) for o in cands]  # frames = 1: identical to the score alone
    assert map_parse_graph(one_frame, [], p, scene_type="office", frame_evidence=True).object_posterior == \
        pytest.approx(score_only.object_posterior)
    with pytest.raises(ValueError, match=r"objects\[0\].frames"):
        map_parse_graph([CandidateObject("desk", 0.9, frames=0)], [], p)


def test_assembled_office_room_keeps_the_well_seen_counter_with_frame_evidence():
    """The same through assemble_graph, the pipeline's last step: one room fixed to "office", objects with the
    frames they were extracted from; the counter on the floor (11 frames) and its cup on top (8 frames)."""
    from holoscene.scenegraph.assemble import assemble_graph
    from holoscene.scenegraph.extraction import ExtractedObject
    from holoscene.scenegraph.model import Box3D

    def ob(cat, score, center, size, frames):
        return ExtractedObject(cat, Box3D(center, size, 0.0), score, None, list(range(frames)))

    objs = [ob("desk", 0.9, (0.0, 0.0, 0.375), (1.4, 0.7, 0.75), 30),
            ob("chair", 0.9, (0.0, 0.8, 0.45), (0.5, 0.5, 0.9), 30),
            ob("monitor", 0.9, (0.0, 0.1, 0.95), (0.5, 0.1, 0.4), 30),
            ob("counter", 0.88, (4.0, 0.0, 0.45), (2.0, 0.6, 0.9), 11),
            ob("cup", 0.85, (4.0, 0.0, 0.95), (0.08, 0.08, 0.1), 8),
            ob("toilet", 0.45, (2.5, 2.0, 0.4), (0.4, 0.6, 0.8), 2)]
    graphs = {fe: assemble_graph(objs, [0] * len(objs), default_priors(), True, room_types=["office"],
                                 frame_evidence=fe) for fe in (False, True)}
    cats = {fe: sorted(o.category for o in g.objects.values()) for fe, g in graphs.items()}
    assert "counter" not in cats[False] and "counter" in cats[True]
    assert "toilet" not in cats[True]
    g = graphs[True]
    rel = {(g.objects[r.source].category, r.type, g.objects[r.target].category) for r in g.relations}
    assert ("cup", "support", "counter") in rel  # the counter's relation comes back with it


def test_frame_evidence_ignores_the_repeats_of_a_confused_label():
    """A TV seen in 70 frames, read as a "monitor" in 9 of them at the same place (dev seed 106's living room): the
    monitor's repeats are the TV's, so it counts one frame and the living-room prior still removes it; the same
    monitor 2 m away has no such competitor, and its 9 frames keep it."""
    from holoscene.scenegraph.assemble import evidence_frames, parse_objects
    from holoscene.scenegraph.extraction import ExtractedObject
    from holoscene.scenegraph.model import Box3D

    def ob(cat, score, center, size, frames):
        return ExtractedObject(cat, Box3D(center, size, 0.0), score, None, list(range(frames)))

    room = [ob("sofa", 0.95, (0.0, 0.0, 0.4), (2.0, 0.9, 0.8), 60),
            ob("coffee_table", 0.9, (0.0, 1.2, 0.2), (1.0, 0.6, 0.4), 50),
            ob("tv", 0.95, (0.0, 3.0, 1.2), (1.1, 0.1, 0.65), 70)]
    on_tv, apart = ob("monitor", 0.9, (0.02, 3.0, 1.2), (1.0, 0.1, 0.6), 9), ob("monitor", 0.9, (2.0, 3.0, 1.0),
                                                                                 (0.5, 0.1, 0.4), 9)
    assert evidence_frames(room + [on_tv]) == [60, 50, 70, 1]
    assert evidence_frames(room + [apart]) == [60, 50, 70, 9]
    p = default_priors()
    for extra, kept_with_frames in ((on_tv, False), (apart, True)):
        plain = parse_objects(room + [extra], p, scene_type="living_room").objects
        seen = parse_objects(room + [extra], p, scene_type="living_room", frame_evidence=True).objects
        assert [o.category for o in plain] == ["sofa", "coffee_table", "tv"]  # score 0.9 alone: vetoed
        assert (extra in seen) == kept_with_frames and room == [o for o in seen if o is not extra]


def test_detection_probability_rejects_bad_input():
    """A score outside [0, 1] or NaN, and a frame count that is not an integer >= 1, are ValueErrors naming
    them (they used to give NaN, a complex number, or an OverflowError)."""
    from holoscene.scenegraph.parse import detection_probability

    for score in (float("nan"), 1.5, -0.1):
        with pytest.raises(ValueError, match="score"):
            detection_probability(score, 3)
    for frames in (0, 2.5, float("inf"), True, "3"):
        with pytest.raises(ValueError, match="frames"):
            detection_probability(0.5, frames)
