"""HOG pedestrian detector: rendered people are found with tight boxes, an empty textured road gives nothing,
candidate windows on a person outscore windows elsewhere, and bad input is a ValueError naming the argument."""
import dataclasses
import math

import numpy as np
import pytest

import holoscene
from holoscene import _core
from holoscene.config import ConfigError
from holoscene.detect import (Detection, HOGConfig, HOGPedestrianDetector, hog_tight_box, hog_window_for_box,
                              hog_window_geometry)
from holoscene.sim.people import Person, render_people

H, W = 300, 480


def iou(a, b) -> float:
    iw = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    ih = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = iw * ih
    return inter / ((a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter)


def scene(height: float, cx: float = 240.0, seed: int = 0, **kw):
    feet = min(H - 8.0, 0.6 * H + height / 2)
    img, boxes = render_people(H, W, [Person(cx=cx, top=feet - height, height=height, **kw)], seed=seed)
    return img, boxes[0]


@pytest.fixture(scope="module")
def det():
    return HOGPedestrianDetector()


@pytest.mark.parametrize("height", [60, 80, 100, 125, 150])
def test_finds_rendered_person_with_tight_box(det, height):
    img, truth = scene(height, cx=150.0 + height, seed=height)
    dets = det.detect(img)
    assert dets, f"no detection of a {height} px person"
    best = max(dets, key=lambda d: iou(d.box, truth))
    assert iou(best.box, truth) >= 0.5
    assert best.category == "pedestrian" and best.source == "hog"
    assert 0.5 < best.score <= 1.0
    # Nothing else in the image is a pedestrian.
    assert all(iou(d.box, truth) > 0 for d in dets)


def test_person_touching_the_image_border_is_found(det):
    # The feet touch the bottom row: the model window reaches below the image, inside the mirrored border.
    img, boxes = render_people(H, W, [Person(cx=200.0, top=H - 121.0, height=120.0)], seed=8)
    assert boxes[0][3] == H
    dets = det.detect(img)
    assert dets and iou(dets[0].box, boxes[0]) >= 0.5
    assert HOGPedestrianDetector(border=0).detect(img) == []  # no window below the image without the border


def test_grey_and_colour_input(det):
    img, truth = scene(100, seed=3)
    grey = np.ascontiguousarray((img.astype(np.float64) @ [0.299, 0.587, 0.114]).round().astype(np.uint8))
    for im in (img, grey):
        dets = det.detect(im)
        assert dets and iou(dets[0].box, truth) >= 0.5


@pytest.mark.parametrize("seed", [11, 12, 13])
def test_empty_textured_road_has_no_detection(det, seed):
    img, _ = render_people(H, W, [], seed=seed)
    assert det.detect(img) == []


def test_detections_are_sorted_and_scores_calibrated(det):
    img, truth = scene(110, seed=5)
    r = HOGPedestrianDetector(hit_threshold=-0.5, nms_iou=1.0).detect_arrays(img)
    assert len(r) > 3
    assert np.all(np.diff(r.svm_scores) <= 0)
    c = det.config
    expected = 1.0 / (1.0 + np.exp(-(c.calibration_slope * r.svm_scores + c.calibration_offset)))
    np.testing.assert_allclose(r.scores, expected, rtol=1e-12)
    assert np.all((r.scores >= 0) & (r.scores <= 1))
    assert all(isinstance(d, Detection) for d in r.detections())


def test_nms_leaves_one_box_per_person(det):
    img, boxes = render_people(H, W, [Person(120, 80, 110), Person(360, 100, 120)], seed=9)
    dets = det.detect(img)
    for t in boxes:
        assert sum(iou(d.box, t) >= 0.5 for d in dets) == 1
    for i, a in enumerate(dets):
        for b in dets[i + 1:]:
            assert iou(a.box, b.box) <= det.config.nms_iou


def test_tight_boxes_beat_raw_windows(det):
    ious_tight, ious_raw = [], []
    for h in (70, 100, 130):
        img, truth = scene(h, seed=20 + h)
        r = det.detect_arrays(img)
        k = int(np.argmax([iou(b, truth) for b in r.boxes]))
        ious_tight.append(iou(r.boxes[k], truth))
        ious_raw.append(iou(r.windows[k], truth))
    assert min(ious_tight) >= 0.5
    assert max(ious_raw) < 0.5
    assert all(t > r + 0.2 for t, r in zip(ious_tight, ious_raw))


def test_hypothesis_windows_on_the_person_score_highest(det):
    img, truth = scene(100, cx=240.0, seed=31)
    x0, y0, x1, y1 = truth
    w = x1 - x0
    others = [(x0 + dx, y0, x1 + dx, y1) for dx in (-200, -120, -60, 60, 120, 200)]
    others += [(x0, y0 - 90, x1, y1 - 90), (x0 - 150, y0 + 40, x1 - 150 + 0.5 * w, y1 + 60)]
    boxes = np.array([truth] + others)
    r = det.score_windows(img, boxes)
    assert len(r) == len(boxes)
    assert r.svm_scores[0] > det.config.hit_threshold
    assert r.svm_scores[0] > r.svm_scores[1:].max() + 1.0
    # The window is placed by the box's height and centre, the tight box keeps both.
    np.testing.assert_allclose(r.boxes[0, [1, 3]], truth[1::2], atol=1e-9)
    hits = det.detect_windows(img, boxes)
    assert len(hits) == 1 and iou(hits[0].box, truth) >= 0.5
    assert hits[0].category == "pedestrian" and hits[0].source == "hog"


def test_hypothesis_mode_agrees_with_full_image_mode(det):
    img, truth = scene(120, seed=41)
    full = det.detect_arrays(img)
    again = det.score_windows(img, full.boxes[:1])
    # Resampling a window alone or within the pyramid differs a little, the decision does not.
    assert abs(again.svm_scores[0] - full.svm_scores[0]) < 0.5
    assert again.svm_scores[0] > det.config.hit_threshold


def test_boxes_outside_the_image_are_scored_low(det):
    img, _ = scene(100, seed=42)
    r = det.score_windows(img, np.array([[-500.0, -400.0, -460.0, -300.0], [470.0, 250.0, 540.0, 400.0]]))
    assert np.all(r.svm_scores < det.config.hit_threshold)
    assert det.detect_windows(img, np.zeros((0, 4))) == []


def test_results_do_not_depend_on_thread_count():
    img, truth = scene(90, seed=51)
    det = HOGPedestrianDetector(hit_threshold=-0.3)
    boxes = np.array([truth, (10.0, 10.0, 50.0, 110.0), (300.0, 50.0, 340.0, 150.0)] * 4)
    before = holoscene.get_num_threads()
    try:
        out = []
        for n in (1, 2):
            holoscene.set_num_threads(n)
            out.append((det.detect_arrays(img), det.score_windows(img, boxes)))
    finally:
        holoscene.set_num_threads(before)
    for a, b in zip(out[0], out[1]):
        np.testing.assert_array_equal(a.boxes, b.boxes)
        np.testing.assert_array_equal(a.svm_scores, b.svm_scores)


def test_geometry_round_trip():
    g = hog_window_geometry()
    assert 0.5 < g["height_fraction"] < 0.85 and 0.4 < g["width_fraction"] < 0.7
    win = np.array([[10.0, 20.0, 74.0, 148.0]])
    tight = hog_tight_box(win)
    np.testing.assert_allclose(tight[0, 3] - tight[0, 1], 128 * g["height_fraction"])
    np.testing.assert_allclose(tight[0, 2] - tight[0, 0], 64 * g["width_fraction"])
    np.testing.assert_allclose(hog_window_for_box(tight), win, atol=1e-9)


def test_config_defaults_and_fields_match_the_core():
    core = _core.detect.HOGConfig()
    cfg = HOGConfig()
    for f in dataclasses.fields(HOGConfig):
        assert hasattr(core, f.name), f.name
        want = getattr(core, f.name)
        got = getattr(cfg, f.name)
        assert (got is None and want == 0.0) or got == want, f.name
    core_fields = {n for n in dir(core) if not n.startswith("_") and n != "validate"}
    assert core_fields == {f.name for f in dataclasses.fields(HOGConfig)}
    assert HOGConfig.from_dict(cfg.to_dict()) == cfg


@pytest.mark.parametrize("kw, key", [({"stride": 12}, "stride"), ({"border": 4}, "border"), ({"scale_step": 1.0}, "scale_step"),
                                     ({"upscale": 0.0}, "upscale"), ({"nms_iou": 1.5}, "nms_iou"),
                                     ({"min_height": -1.0}, "min_height"), ({"max_height": 20.0}, "max_height"),
                                     ({"calibration_slope": 0.0}, "calibration_slope"),
                                     ({"hit_threshold": math.nan}, "hit_threshold")])
def test_config_errors_name_the_field(kw, key):
    with pytest.raises(ConfigError) as e:
        HOGConfig(**kw)
    assert e.value.key == key


def test_bad_images_raise_value_error_naming_image(det):
    img, truth = scene(80)
    bad = [img.astype(np.float32), img[:, :, :2].copy(), img[:, ::2], np.zeros((0, 10), np.uint8),
           np.zeros((4, 4, 4), np.uint8), img.tolist()]
    for b in bad:
        with pytest.raises(ValueError, match="image"):
            det.detect(b)
        with pytest.raises(ValueError, match="image"):
            det.detect_windows(b, np.array([truth]))


def test_bad_boxes_raise_value_error_naming_boxes(det):
    img, truth = scene(80)
    for b in (np.zeros((3, 3)), np.array([[0.0, 0.0, np.nan, 10.0]]), np.array([[10.0, 0.0, 5.0, 10.0]]),
              np.array([[0.0, 10.0, 5.0, 10.0]]), "abc", [[0.0, 0.0, np.inf, 1.0]]):
        with pytest.raises(ValueError, match="boxes"):
            det.score_windows(img, b)
        with pytest.raises(ValueError, match="boxes"):
            det.detect_windows(img, b)


def test_core_rejects_bad_boxes_too():
    core = _core.detect.HOGPedestrianDetector(_core.detect.HOGConfig())
    img = np.zeros((130, 70), np.uint8)
    with pytest.raises(ValueError, match="boxes"):
        core.score_windows(img, np.array([[0.0, 0.0, np.nan, 1.0]]))
    with pytest.raises(ValueError, match="boxes"):
        core.score_windows(img, np.array([[5.0, 0.0, 1.0, 1.0]]))
    with pytest.raises(ValueError, match="boxes"):
        core.score_windows(img, np.zeros((2, 4), np.float32))


def test_detect_around_finds_a_person_from_an_offset_hypothesis():
    """A stereo hypothesis is rarely the exact window: detect_around searches its neighbourhood, so a box
    shifted by 15 % of the height and 10 % too tall still yields the person, tight and alone."""
    from holoscene.detect.evaluate import iou_matrix

    img, boxes = render_people(360, 640, [Person(cx=300.0, top=150.0, height=110.0)], seed=21)
    truth = np.asarray(boxes[0], np.float64)
    h = truth[3] - truth[1]
    off = truth + np.array([0.15 * h, -0.05 * h, 0.15 * h, 0.05 * h])
    det = HOGPedestrianDetector()
    exact = det.score_windows(img, off[None]).svm_scores[0]
    found = det.detect_around(img, off[None])
    assert len(found) >= 1
    assert iou_matrix([found[0].box], [truth])[0, 0] >= 0.5
    assert det.score_windows(img, np.asarray([found[0].box])).svm_scores[0] > exact
    far = truth + np.array([200.0, 0, 200.0, 0])  # a hypothesis on empty road
    assert all(iou_matrix([d.box], [truth])[0, 0] < 0.1 for d in det.detect_around(img, far[None]))
    with pytest.raises(ValueError, match="scale_range"):
        det.detect_around(img, off[None], scale_range=(1.1, 1.2))


@pytest.mark.parametrize("kw, key", [({"merge_scale": "2"}, "merge_scale"), ({"merge_scale": None}, "merge_scale"),
                                     ({"merge_scale": float("nan")}, "merge_scale"), ({"merge_scale": 0.5}, "merge_scale"),
                                     ({"scale_step": "1.1"}, "scale_step"), ({"scale_step": float("inf")}, "scale_step"),
                                     ({"scale_step": 1.0}, "scale_step")])
def test_detect_around_bad_search_options_raise_value_error_naming_them(det, kw, key):
    img = np.zeros((240, 320), np.uint8)
    with pytest.raises(ValueError, match=key):
        det.detect_around(img, np.array([[100.0, 50.0, 140.0, 150.0]]), **kw)
