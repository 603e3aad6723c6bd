"""Tracking metrics (holoscene.track.metrics) equal the peer implementations on the same data: motmetrics for
CLEAR-MOT and IDF1, TrackEval for HOTA (both PyPI)."""
import numpy as np
import pytest

from holoscene.track.metrics import FrameBoxes, clear_mot, hota, identity, iou_matrix, tracking_metrics

mm = pytest.importorskip("motmetrics", reason="motmetrics (test extra) is the CLEAR-MOT/IDF1 peer")


def synthetic(seed, frames=40, objects=8):
    """GT boxes moving across the image and a noisy tracker output: jitter, misses, false positives, id swaps
    and fragmented tracks."""
    rng = np.random.default_rng(seed)
    start = rng.uniform([0, 50], [500, 300], (objects, 2))
    vel = rng.normal(0, 4, (objects, 2))
    size = rng.uniform(20, 80, (objects, 2))
    life = [(int(a), int(a) + int(b)) for a, b in zip(rng.integers(0, frames // 2, objects),
                                                      rng.integers(5, frames, objects))]
    gt, hyp = [], []
    swap_at = frames // 2
    for k in range(frames):
        gids, gb, hids, hb = [], [], [], []
        for o in range(objects):
            if not life[o][0] <= k < life[o][1]:
                continue
            c = start[o] + vel[o] * k
            box = np.r_[c - size[o] / 2, c + size[o] / 2]
            gids.append(o)
            gb.append(box)
            if rng.uniform() < 0.15:
                continue                                          # missed
            hid = 100 + o
            if o in (0, 1) and k >= swap_at:
                hid = 101 if o == 0 else 100                      # an identity swap
            if o == 2 and k >= swap_at + 5:
                hid = 500                                         # fragmentation: a new id
            hids.append(hid)
            hb.append(box + rng.normal(0, 0.12, 4) * np.r_[size[o], size[o]])
        for _ in range(rng.poisson(0.7)):                         # false positives
            c = rng.uniform([0, 0], [600, 400])
            hids.append(int(rng.integers(1000, 1003)))
            hb.append(np.r_[c, c + rng.uniform(10, 60, 2)])
        gt.append(FrameBoxes(np.array(gids, np.int64), np.array(gb).reshape(-1, 4)))
        hyp.append(FrameBoxes(np.array(hids, np.int64), np.array(hb).reshape(-1, 4)))
    return gt, hyp


@pytest.fixture(autouse=True)
def numpy2_for_motmetrics(monkeypatch):
    """motmetrics 1.4 (the last release) still calls np.asfarray, which NumPy 2 removed."""
    if not hasattr(np, "asfarray"):
        monkeypatch.setattr(np, "asfarray", lambda a, dtype=float: np.asarray(a, dtype=dtype), raising=False)


def motmetrics_summary(gt, hyp):
    acc = mm.MOTAccumulator(auto_id=True)
    for g, h in zip(gt, hyp):
        to_xywh = lambda b: np.c_[b[:, :2], b[:, 2:] - b[:, :2]]  # noqa: E731
        d = mm.distances.iou_matrix(to_xywh(g.boxes), to_xywh(h.boxes), max_iou=0.5)
        acc.update(g.ids.tolist(), h.ids.tolist(), d)
    s = mm.metrics.create().compute(acc, metrics=["mota", "motp", "idf1", "num_switches", "num_false_positives",
                                                  "num_misses"], name="x")
    return {k: float(s[k].iloc[0]) for k in s.columns}


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_clear_mot_and_idf1_equal_motmetrics(seed):
    gt, hyp = synthetic(seed)
    ref = motmetrics_summary(gt, hyp)
    ours = {**clear_mot(gt, hyp), **identity(gt, hyp)}
    assert ref["num_switches"] > 0 and ref["num_false_positives"] > 0   # the data exercises every term
    assert ours["id_switches"] == ref["num_switches"]
    assert ours["num_false_positives"] == ref["num_false_positives"]
    assert ours["num_misses"] == ref["num_misses"]
    assert ours["mota"] == pytest.approx(ref["mota"], abs=1e-12)
    assert ours["motp"] == pytest.approx(1.0 - ref["motp"], abs=1e-9)   # motmetrics reports 1 - IoU
    assert ours["idf1"] == pytest.approx(ref["idf1"], abs=1e-12)


@pytest.mark.parametrize("seed", [0, 4])
def test_hota_equals_trackeval(seed):
    te = pytest.importorskip("trackeval.metrics", reason="TrackEval is the HOTA peer")
    gt, hyp = synthetic(seed)
    gmap, hmap = {}, {}
    data = {"gt_ids": [], "tracker_ids": [], "similarity_scores": []}
    for g, h in zip(gt, hyp):
        data["gt_ids"].append(np.array([gmap.setdefault(i, len(gmap)) for i in g.ids.tolist()], int))
        data["tracker_ids"].append(np.array([hmap.setdefault(i, len(hmap)) for i in h.ids.tolist()], int))
        data["similarity_scores"].append(iou_matrix(g.boxes, h.boxes))
    data.update(num_gt_ids=len(gmap), num_tracker_ids=len(hmap), num_gt_dets=sum(len(g.ids) for g in gt),
                num_tracker_dets=sum(len(h.ids) for h in hyp), num_timesteps=len(gt))
    ref = te.HOTA().eval_sequence(data)
    ours = hota(gt, hyp)
    assert ours["hota"] == pytest.approx(float(np.mean(ref["HOTA"])), abs=1e-12)
    assert ours["deta"] == pytest.approx(float(np.mean(ref["DetA"])), abs=1e-12)
    assert ours["assa"] == pytest.approx(float(np.mean(ref["AssA"])), abs=1e-12)


def test_perfect_tracking_scores_one_and_ignored_boxes_count_nothing():
    gt, _ = synthetic(5)
    perfect = tracking_metrics(gt, gt)
    assert perfect["mota"] == 1.0 and perfect["idf1"] == 1.0 and perfect["hota"] == pytest.approx(1.0)
    assert perfect["id_switches"] == 0
    # a track on an ignored box is neither a false positive nor a match
    extra = [FrameBoxes(np.r_[g.ids, 999], np.vstack([g.boxes, [[0, 0, 30, 30]]])) for g in gt]
    ign = [np.array([[1, 1, 30, 31]]) for _ in gt]
    assert tracking_metrics(gt, extra, ign)["mota"] == 1.0
    assert tracking_metrics(gt, extra)["num_false_positives"] == len(gt)
    with pytest.raises(ValueError, match="one entry per frame"):
        tracking_metrics(gt, extra[:-1])
