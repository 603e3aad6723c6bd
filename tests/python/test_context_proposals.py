"""Context proposals (holoscene.context.proposals): on toy street frames whose detector misses the road in
some frames, the model learns to propose a road box under the detected vehicles where no road detection
explains it; the proposal is in the right place (IoU >= 0.5 with the labelled road), raises the road's AP on
held-out frames and carries ``source: "context"`` and a reason; a frame where nothing is missing gets none; a
class the cross-fitted guard rejects gets none; the model file round-trips; bad input is refused."""
import dataclasses
import json

import numpy as np
import pytest

from holoscene.cli import main
from holoscene.config import ConfigError
from holoscene.context import ContextConfig, ContextModel, LabelledScene
from holoscene.context.proposals import (PLACEMENTS, PROPOSAL_SOURCE, PROPOSALS_VERSION, ProposalModel,
                                        context_features, propose)
from holoscene.context.proposals_fit import fit_proposal_model
from holoscene.detect.detection import Detection, detections_to_json, read_detections, write_detections
from holoscene.detect.evaluate import GroundTruthBox, evaluate_detections, iou_matrix

from test_context_model import SIZE, toy_scenes

SKY_ONLY = ("sky", "pedestrian")


def _scenes(n=80, seed=0):
    """toy_scenes with every fifth scene looking at the sky only (its sky and pedestrians)."""
    return [LabelledScene(sc.id, sc.image_size, [o for o in sc.objects if k % 5 or o.category in SKY_ONLY])
            for k, sc in enumerate(toy_scenes(n, seed=seed))]


def _frames(seed, n=40, p_miss=0.4, miss_from=0):
    """Toy frames: every labelled object detected (scores 0.5-0.9), except that the road is missed with
    probability ``p_miss`` in the frames from ``miss_from`` on; every fifth scene looks at the sky only (no
    road, no vehicles: a frame where no road is to be proposed)."""
    rng = np.random.default_rng(seed)
    frames, gts = [], []
    for k, sc in enumerate(_scenes(n, seed)):
        objs = sc.objects
        miss_road = k >= miss_from and rng.random() < p_miss
        frames.append([Detection(o.category, float(rng.uniform(0.5, 0.9)), o.box) for o in objs
                       if not (o.category == "road" and miss_road)])
        gts.append([GroundTruthBox(o.category, o.box) for o in objs])
    return frames, gts


@pytest.fixture(scope="module")
def fitted():
    model = ContextModel.fit(_scenes(), ContextConfig(propose=True))
    frames, gts = _frames(1, n=80)
    return model, model.fit_proposals(frames, gts, SIZE)


def _road_frame():
    """Sky and two vehicles on the road (horizon ~185), the road itself not detected."""
    return [Detection("sky", 0.8, (0, 0, 640, 160)), Detection("vehicle", 0.7, (300, 230, 380, 280)),
            Detection("vehicle", 0.6, (100, 240, 190, 300))]


def test_missing_road_is_proposed_under_the_vehicles(fitted):
    _, m = fitted
    assert "road" in m.proposal_model.classes and m.proposal_model.guard["road"] > 0
    # the detector never misses sky or vehicles: no positives, no proposals of them
    assert not {"sky", "vehicle"} & set(m.proposal_model.classes)
    res = m.infer(_road_frame(), seed=3)
    new = res.detections[3:]
    assert [d.category for d in new] == ["road"] * len(new) and 1 <= len(new) <= m.config.propose_per_class
    assert all(d.source == PROPOSAL_SOURCE for d in new)
    truth = (0.0, 188.0, 640.0, 360.0)
    assert iou_matrix([new[0].box], [truth])[0, 0] >= 0.5
    assert new[0].box[1] > 160 and new[0].box[3] > 300       # below the sky, down to the image bottom
    assert 0.0 < new[0].score <= 1.0
    assert res.detections[:3] == m.infer(_road_frame(), seed=3).detections[:3]
    why = res.proposals[0]
    assert why["category"] == "road" and why["probability"] == pytest.approx(new[0].score, abs=1e-4)
    assert why["explained_iou"] < 0.5 and "road" in why["reason"]


def test_proposals_raise_the_road_ap_on_held_out_frames(fitted):
    _, m = fitted
    frames, gts = _frames(7)
    off = dataclasses.replace(m.config, propose=False)
    plain = ContextModel(m.potentials, m.tree, off, m.image_size, m.calibration, m.geometry, m.box_model)
    with_p = [m.infer(d, seed=k).detections for k, d in enumerate(frames)]
    without = [plain.infer(d, seed=k).detections for k, d in enumerate(frames)]
    assert [w[:len(d)] for w, d in zip(with_p, frames)] == without   # the detections themselves are unchanged
    ap0 = evaluate_detections(without, gts, "road", 0.5).ap
    ap1 = evaluate_detections(with_p, gts, "road", 0.5).ap
    assert ap1 > ap0 + 0.1
    # each proposal is a prediction: at most per_class per class and frame, most of them right here
    props = [(d, g) for w, d0, g in zip(with_p, frames, gts) for d in w[len(d0):]]
    assert all(len(w) - len(d) <= m.config.propose_per_class for w, d in zip(with_p, frames))
    hits = [iou_matrix([d.box], [x.box for x in g if x.category == "road"]).max() >= 0.5
            if any(x.category == "road" for x in g) else False for d, g in props]
    assert props and np.mean(hits) > 0.5


def test_nothing_missing_gets_no_proposal(fitted):
    _, m = fitted
    full = _road_frame() + [Detection("road", 0.8, (0, 188, 640, 360))]
    res = m.infer(full, seed=3)
    assert len(res.detections) == len(full) and res.proposals == []
    sky_only = [Detection("sky", 0.8, (0, 0, 640, 200)), Detection("pedestrian", 0.7, (40, 150, 70, 240))]
    assert m.infer(sky_only, seed=3).proposals == []        # no vehicle stands on a road there


def test_context_features_follow_the_learned_relations(fitted):
    model, _ = fitted
    road = np.array([[0.0, 188.0, 640.0, 360.0], [0.0, 0.0, 640.0, 150.0]])  # under the vehicles / in the sky
    f = context_features(model.potentials, road, ["road", "road"], _road_frame(), SIZE)
    assert f.shape == (2, 3) and f[0, 0] > f[1, 0] and f[0, 1] > f[1, 1]
    assert (context_features(model.potentials, road, ["road", "road"], [], SIZE) == 0).all()


def test_guard_rejects_a_class_whose_proposals_do_not_transfer():
    """The road is missed only in the second half of the training frames: fitted on the first half the
    model never proposes, fitted on the second it proposes on frames whose road was detected (explained),
    so the held-back AP does not rise and the road gets no proposals, though the full fit has a score model."""
    model = ContextModel.fit(_scenes(), ContextConfig(propose=True))
    frames, gts = _frames(2, n=80, miss_from=40, p_miss=0.5)
    m = model.fit_proposals(frames, gts, SIZE)
    assert "road" in m.proposal_model.coef and m.proposal_model.guard["road"] <= 0
    assert m.proposal_model.classes == []
    assert m.infer(_road_frame(), seed=3).proposals == []


def test_guard_keeps_the_ranks_that_are_predictions_and_a_placement(fitted):
    """With up to 4 proposals per class and frame allowed, the guard keeps only the ranks whose held-back
    proposals were predictions: a frame has one road, so a second road proposal is wrong and the road keeps
    one. ``below`` scores a proposal by its probability times the class's floor (half the lowest training
    score); a version-1 file (no placement, no limit) proposes as before, scored by the probability."""
    model, m = fitted
    frames, gts = _frames(1, n=80)
    m4 = dataclasses.replace(model.config, propose_per_class=4)
    m4 = ContextModel(model.potentials, model.tree, m4, model.image_size, model.calibration, model.geometry)
    pm = m4.fit_proposals(frames, gts, SIZE).proposal_model
    assert pm.per_class == 4 and pm.limit["road"] == 1 and "road" in pm.classes
    assert pm.placement["road"] in PLACEMENTS
    res = propose(pm, _road_frame(), SIZE, m4.infer(_road_frame(), seed=3).horizon)[0]
    assert len(res) == 1 and res[0].category == "road"
    # the placements' scores
    rescored = [m.infer(d, seed=k).detections for k, d in enumerate(frames)]
    floor = 0.5 * min(d.score for f in rescored for d in f if d.category == "road" and d.source != PROPOSAL_SOURCE)
    assert pm.floor["road"] == pytest.approx(floor, abs=1e-6)
    hz = m.infer(_road_frame(), seed=3).horizon
    within = dataclasses.replace(pm, placement={"road": "within"})
    below = dataclasses.replace(pm, placement={"road": "below"})
    (a, why), (b, _) = propose(within, _road_frame(), SIZE, hz), propose(below, _road_frame(), SIZE, hz)
    assert a[0].score == pytest.approx(why[0]["probability"], abs=1e-4)
    assert b[0].score == pytest.approx(a[0].score * pm.floor["road"]) and b[0].box == a[0].box
    # a version-1 file
    d = {k: v for k, v in m.proposal_model.to_dict().items() if k not in ("placement", "floor", "limit")}
    old = ProposalModel.from_dict({**d, "version": 1})
    assert old.placement == {} and old.limit == {}
    got, why = propose(old, _road_frame(), SIZE, hz)
    assert 1 <= len(got) <= old.per_class and all(x.score == pytest.approx(w["probability"], abs=1e-4)
                                                   for x, w in zip(got, why))
    with pytest.raises(ValueError, match="placement"):
        ProposalModel.from_dict({**m.proposal_model.to_dict(), "placement": {"road": "above"}})


def test_propose_off_is_bit_identical_and_save_load_keeps_inference(fitted, tmp_path):
    base, m = fitted
    off = dataclasses.replace(m.config, propose=False)
    a = ContextModel(m.potentials, m.tree, off, m.image_size, m.calibration, m.geometry, m.box_model)
    b = ContextModel(m.potentials, m.tree, off, m.image_size, m.calibration, m.geometry, m.box_model)
    b.proposal_model = m.proposal_model
    assert a.infer(_road_frame(), seed=5).detections == b.infer(_road_frame(), seed=5).detections
    path = m.save(tmp_path / "m.json")
    d = json.loads(path.read_text())
    assert d["proposals"]["version"] == PROPOSALS_VERSION and "road" in d["proposals"]["templates"]
    back = ContextModel.load(path)
    r1, r2 = m.infer(_road_frame(), seed=4), back.infer(_road_frame(), seed=4)
    assert r1.detections == r2.detections and r1.proposals == r2.proposals and r1.proposals
    assert back.to_dict() == m.to_dict()
    # a file without the field (older files) loads without proposals and writes no field
    old = base.save(tmp_path / "old.json")
    assert "proposals" not in json.loads(old.read_text())
    assert ContextModel.load(old).proposal_model is None


def test_proposals_in_the_output_json_and_rescore_cli(fitted, tmp_path, capsys):
    _, m = fitted
    rows = json.loads(detections_to_json(m.infer(_road_frame(), seed=3).detections))
    assert [r.get("source") for r in rows] == [None, None, None] + ["context"] * (len(rows) - 3)
    model = m.save(tmp_path / "m.json")
    det = tmp_path / "det.json"
    write_detections(det, _road_frame())
    assert main(["rescore", str(det), "--model", str(model), "--out", str(tmp_path / "out.json"), "--seed", "3"]) == 0
    out = read_detections(tmp_path / "out.json")
    assert [d.source for d in out[3:]] == ["context"] * (len(out) - 3) and len(out) > 3
    assert "proposal" in capsys.readouterr().out


def test_bad_input_is_refused(fitted, tmp_path):
    model, m = fitted
    frames, gts = _frames(1, n=6)
    with pytest.raises(ValueError, match="ground_truth"):
        model.fit_proposals(frames, gts[:3], SIZE)
    with pytest.raises(ValueError, match="horizons"):
        fit_proposal_model(frames, gts, [0.5], SIZE, model.classes)
    with pytest.raises(ValueError, match="image_size"):
        fit_proposal_model(frames, gts, [0.5] * 6, (0, 360), model.classes)
    with pytest.raises(ValueError, match="image_size"):
        propose(m.proposal_model, _road_frame(), (640, float("nan")), 0.5)
    with pytest.raises(ValueError, match="per_class"):
        fit_proposal_model(frames, gts, [0.5] * 6, SIZE, model.classes, per_class=0)
    with pytest.raises(ConfigError):
        ContextConfig(propose_per_class=5).validate()
    d = m.proposal_model.to_dict()
    with pytest.raises(ValueError, match="version"):
        ProposalModel.from_dict({**d, "version": 99})
    with pytest.raises(ValueError, match="road"):
        ProposalModel.from_dict({**d, "prior": {**d["prior"], "road": [0.5, 0.5, 0.5]}})
    bad = m.to_dict()
    bad["proposals"]["coef"]["road"] = [1.0, 2.0]
    (tmp_path / "bad.json").write_text(json.dumps(bad))
    with pytest.raises(ValueError, match="bad.json"):
        ContextModel.load(tmp_path / "bad.json")
    # empty frame, a NaN-free frame of unknown classes: defined output
    assert m.infer([], seed=1).detections == [] or all(d.source == "context" for d in m.infer([], seed=1).detections)
    res = m.infer([Detection("cat", 0.5, (1, 1, 20, 20))], seed=1)
    assert res.unknown == ["cat"] and all(np.isfinite(d.score) for d in res.detections)


def test_eval_context_proposals_block(tmp_path):
    """``eval context`` (proposals on by default; ``--no-propose``): the report's AP without the proposals is the plain run's exactly, the
    counts add up, and no class has more proposals than per_class per frame."""
    (tmp_path / "small.yaml").write_text("frames: 6\ncamera:\n  width: 320\n  height: 180\n")
    for seed in (5, 6):
        assert main(["sim", "street", "--config", str(tmp_path / "small.yaml"), "--seed", str(seed), "--out",
                     str(tmp_path / f"s{seed}"), "--no-progress"]) == 0
    base = ["eval", "context", "--train", str(tmp_path / "s5"), "--test", str(tmp_path / "s6"), "--no-track",
            "--no-progress"]
    assert main(base + ["--json", str(tmp_path / "a.json"), "--no-propose"]) == 0
    assert main(base + ["--json", str(tmp_path / "b.json")]) == 0
    a, b = json.loads((tmp_path / "a.json").read_text()), json.loads((tmp_path / "b.json").read_text())
    assert a["proposals"] is None and b["config"]["context"]["propose"] is True
    p = b["proposals"]
    assert p["ap_context_without"] == a["ap_context"] and p["mean_ap_gain_without"] == a["mean_ap_gain"]
    assert set(p["guard"]) == set(a["ap_raw"]) and set(p["classes"]) <= {c for c, v in p["guard"].items() if v > 0}
    assert all(0 <= p["correct"][c] <= p["count"][c] <= b["config"]["context"]["propose_per_class"] * b["frames"]
               for c in p["count"])
    assert p["per_frame"] == pytest.approx(sum(p["count"].values()) / b["frames"], abs=1e-3)
    for c in a["ap_raw"]:
        if not p["count"][c]:
            assert b["ap_context"][c] == a["ap_context"][c]


def test_proposal_model_from_dict_rejects_malformed_files():
    """Not an object, missing fields or non-numeric arrays: ValueError naming the proposals field (they used
    to raise AttributeError / KeyError)."""
    from holoscene.context.proposals import PROPOSALS_VERSION, ProposalModel

    for bad, what in ((None, "expected an object"), ("x", "expected an object"),
                      ({"version": PROPOSALS_VERSION}, "missing"),
                      ({"version": PROPOSALS_VERSION, "templates": {"building": [["a", 0, 1, 1]]}, "prior": {},
                        "coef": {}}, "malformed")):
        with pytest.raises(ValueError, match=f"proposals: {what}"):
            ProposalModel.from_dict(bad)


def test_fit_to_detector_fits_the_proposals_as_eval_context_does():
    """``fit_to_detector`` (learn-context --calibrate-with) with ``proposals`` ends with the proposal model that
    ``eval context``'s chain of steps (boxes, calibration, splits, proposals) gives, so a calibrated model
    file carries what the evaluation measured; without it the model has none."""
    from holoscene.pipelines.context_fit import cross_fitted_models, fit_to_detector

    scenes = _scenes()
    model = ContextModel.fit(scenes, ContextConfig(propose=True))
    frames, gts = _frames(1, n=80)
    got = fit_to_detector(model, scenes, frames, gts, SIZE, splits=True, proposals=True)
    peer = model.fit_boxes(frames, gts, SIZE)
    peer = peer.calibrate(frames, gts, SIZE, 0.5, 0, 1.0, cross_fitted_models(peer, scenes, len(frames)))
    peer = peer.fit_splits(frames, gts, SIZE, 0).fit_proposals(frames, gts, SIZE, 0)
    assert "road" in got.proposal_model.classes
    assert got.proposal_model.to_dict() == peer.proposal_model.to_dict()
    assert got.to_dict() == peer.to_dict()
    frame = _road_frame()
    assert [d.box for d in got.infer(frame, SIZE, seed=0).detections] == \
        [d.box for d in peer.infer(frame, SIZE, seed=0).detections]
    assert fit_to_detector(model, scenes, frames, gts, SIZE, splits=True).proposal_model is None
