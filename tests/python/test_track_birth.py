"""The tracker's score-weighted birth and its occlusion-aware death (holoscene.track.tracker)."""
import numpy as np

from holoscene.detect.detection import Detection
from holoscene.track import LiftedDetections, MultiObjectTracker, TrackerConfig

DT = 0.1
A_BOX = (100.0, 100.0, 140.0, 130.0)        # a parked car at 20 m
OCCLUDER_BOX = (80.0, 90.0, 170.0, 160.0)   # a nearer car (8 m) standing in front of it
ASIDE_BOX = (300.0, 90.0, 390.0, 160.0)     # the same car, not in front of it


def lifted(objs):
    """objs: (score, box, position, depth) per detection."""
    dets = [Detection("car", s, box) for s, box, _, _ in objs]
    pos = np.array([p for _, _, p, _ in objs], float).reshape(-1, 2)
    depth = np.array([d for _, _, _, d in objs], float)
    cov = np.broadcast_to(np.eye(2) * 0.09, (len(objs), 2, 2)).copy()
    return LiftedDetections(dets, pos, cov, depth, np.ones(len(objs), bool), ["given"] * len(objs))


def last_box(position, anchor, box):
    return box      # a parked object seen from a parked vehicle: its box stays where it was


def confirmed_at(scores, config=None):
    """Frame of the first report of a static target detected with these scores."""
    tr = MultiObjectTracker(config)
    for k, s in enumerate(scores):
        if tr.update(lifted([(s, A_BOX, (20.0, 0.0), 20.0)]), k * DT).tracks:
            return k
    return None


def test_confident_detections_confirm_sooner_weak_ones_need_m_hits():
    assert confirmed_at([0.9] * 4) == 1                 # 0.9 + 0.9 >= birth_score 1.2: at the second hit
    assert confirmed_at([0.4] * 4) == 2                 # 1.2 only after three weak hits: M of N as before
    assert confirmed_at([0.3] * 4) == 2                 # the hit count still confirms a weak but steady one
    # birth_score <= 1: one detection that confident confirms at once; a weaker one waits
    assert confirmed_at([0.9] * 4, TrackerConfig(birth_score=0.85)) == 0
    assert confirmed_at([0.8, 0.8, 0.8], TrackerConfig(birth_score=0.85)) == 1
    # above M: off (M of N alone)
    assert confirmed_at([1.0] * 4, TrackerConfig(birth_score=3.5)) == 2


def test_confident_one_frame_false_positive_makes_no_track():
    tr = MultiObjectTracker()
    out = [tr.update(lifted([(0.99, A_BOX, (20.0, 0.0), 20.0)] if k == 3 else []), k * DT) for k in range(8)]
    assert not any(f.tracks for f in out)
    assert tr.num_tracks == 0


def test_early_confirmed_track_is_not_reported_coasting():
    # confirmed on two hits by score, then missed: its two-frame velocity is no basis for a predicted box
    tr = MultiObjectTracker()
    seen = [tr.update(lifted([(0.9, A_BOX, (20.0, 0.0), 20.0)] if k < 2 else []), k * DT, last_box).tracks
            for k in range(3)]
    assert [len(s) for s in seen] == [0, 1, 0]


def occlusion_run(occluder_box, occluder_depth=8.0, config=None):
    """A parked car at 20 m, undetected in frames 8-17 (10 frames, more than max_misses) while another car at
    ``occluder_depth`` is detected with ``occluder_box``. The car's reported id per frame (None: not reported)."""
    tr = MultiObjectTracker(config)
    ids = []
    for k in range(40):
        if 8 <= k < 18:
            objs = [(0.9, occluder_box, (occluder_depth, 0.5), occluder_depth)]
        else:
            objs = [(0.9, A_BOX, (20.0, 0.0), 20.0)]
        f = tr.update(lifted(objs), k * DT, last_box)
        ids.append(next((t.id for t in f.tracks if abs(t.position[0] - 20.0) < 2.0), None))
    return ids


def test_track_hidden_behind_a_nearer_object_survives_and_keeps_its_id():
    assert TrackerConfig().max_misses < 10 <= TrackerConfig().occluded_max_misses
    behind = occlusion_run(OCCLUDER_BOX)
    assert behind[1] is not None and set(behind[1:8]) == {behind[1]}
    assert behind[8:18] == [None] * 10                 # hidden: not reported (not even its coasting box)
    assert set(behind[18:]) == {behind[1]}             # seen again: the same id


def test_unexplained_gap_still_ends_the_track():
    for ids in (occlusion_run(ASIDE_BOX),                                    # the other car is beside it
                occlusion_run(OCCLUDER_BOX, occluder_depth=30.0),            # ... or farther than it
                occlusion_run(OCCLUDER_BOX, config=TrackerConfig(occlusion_cover=1.5))):   # feature off
        assert ids[1] is not None and ids[19] is not None and ids[19] != ids[1]
    assert occlusion_run(ASIDE_BOX)[8] == occlusion_run(ASIDE_BOX)[1]      # one missed frame: coasting report
