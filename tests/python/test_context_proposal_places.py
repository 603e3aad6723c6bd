"""The proposals' guard chooses per class between the place sets of holoscene.context.proposals.PLACES: on toy
frames with vehicles parked at 20 recurring places (more than the first set's templates), each missed at
random, the guard takes the larger set, and a missed vehicle at a place only that set holds is proposed;
with the first set alone it is not; a missed vehicle at a place never seen in training is not proposed."""
import numpy as np
import pytest

from holoscene.context.proposals import MAX_TEMPLATES, PLACES, PROPOSAL_SOURCE, propose
from holoscene.context.proposals_fit import fit_proposal_model
from holoscene.detect.detection import Detection
from holoscene.detect.evaluate import GroundTruthBox, iou_matrix

SIZE = (640, 360)
#: 20 parking places in one row, further apart than a box is wide (so no side-by-side relation is learned)
SLOTS = [(20.0 + 30 * i, 200.0, 32.0 + 30 * i, 214.0) for i in range(20)]
UNSEEN = (300.0, 40.0, 312.0, 54.0)  # a place no training vehicle was ever at


def _frames(seed, n=80, present=0.9, detected=0.7):
    rng = np.random.default_rng(seed)
    frames, gts = [], []
    for _ in range(n):
        boxes = [b for b in SLOTS if rng.random() < present]
        gts.append([GroundTruthBox("vehicle", b) for b in boxes])
        frames.append([Detection("vehicle", float(rng.uniform(0.5, 0.9)), b) for b in boxes
                       if rng.random() < detected])
    return frames, gts


@pytest.fixture(scope="module")
def models():
    frames, gts = _frames(0)
    fit = {name: fit_proposal_model(frames, gts, [None] * len(frames), SIZE, ["vehicle"], per_class=4,
                                    places=places) for name, places in (("first", PLACES[:1]), ("both", PLACES))}
    return fit


def _missing_one(slot):
    """Every parking place taken and detected except ``slot`` (the vehicle at UNSEEN is not detected either)."""
    return [Detection("vehicle", 0.8, b) for k, b in enumerate(SLOTS) if k != slot]


def test_the_guard_takes_more_places_where_the_class_has_them(models):
    first, both = models["first"], models["both"]
    assert len(first.templates["vehicle"]) == MAX_TEMPLATES == PLACES[0][0]
    assert MAX_TEMPLATES < len(both.templates["vehicle"]) <= PLACES[1][0]  # every recurring place: 20
    assert "vehicle" in both.classes and both.guard["vehicle"] > first.guard["vehicle"] > 0
    # the first set's templates are the larger set's first ones (the same greedy cover, stopped later)
    np.testing.assert_array_equal(both.templates["vehicle"][:MAX_TEMPLATES], first.templates["vehicle"])


def test_a_missed_vehicle_at_a_learned_place_is_proposed_and_one_elsewhere_is_not(models):
    first, both = models["first"], models["both"]
    known = {tuple(np.round(t * [640, 360, 640, 360], 3)) for t in first.templates["vehicle"]}
    extra = [k for k, b in enumerate(SLOTS) if tuple(np.round(b, 3)) not in known]
    assert extra  # places only the larger set holds
    for slot in extra:
        dets = _missing_one(slot)
        out, why = propose(both, dets, SIZE, None)
        assert out and all(d.source == PROPOSAL_SOURCE and d.category == "vehicle" for d in out)
        assert iou_matrix([d.box for d in out], [SLOTS[slot]]).max() >= 0.5
        assert iou_matrix([d.box for d in out], [UNSEEN]).max() < 0.3   # the unseen place: no proposal
        assert why[0]["kind"] == "template" and why[0]["index"] >= MAX_TEMPLATES
        assert propose(first, dets, SIZE, None)[0] == []               # the first set has no candidate there


def test_more_places_raise_the_held_out_recall(models):
    frames, gts = _frames(5, n=40)
    found = {}
    for name, m in models.items():
        hit = 0
        for d, g in zip(frames, gts):
            out = propose(m, d, SIZE, None)[0]
            missed = [x.box for x in g if not d or iou_matrix([x.box], [y.box for y in d]).max() < 0.5]
            if out and missed:
                hit += int((iou_matrix([y.box for y in out], missed) >= 0.5).any(axis=0).sum())
        found[name] = hit
    assert found["both"] > found["first"] > 0


def test_bad_places_are_refused():
    frames, gts = _frames(1, n=4)
    with pytest.raises(ValueError, match="places"):
        fit_proposal_model(frames, gts, [None] * 4, SIZE, ["vehicle"], places=[])
    with pytest.raises(ValueError, match="places"):
        fit_proposal_model(frames, gts, [None] * 4, SIZE, ["vehicle"], places=[(12, -1)])
