"""VOC all-point average precision (holoscene.detect.evaluate) against hand-computed values."""
import numpy as np
import pytest

from holoscene.detect import Detection
from holoscene.detect.evaluate import GroundTruthBox, average_precision, evaluate_detections, iou_matrix


def D(score, box, category="x"):
    return Detection(category, score, box)


def G(box, category="x", ignore=False):
    return GroundTruthBox(category, box, ignore)


def test_ap_of_a_ranked_list_by_hand():
    # image 0: one object, found, then found again (a duplicate is a false positive);
    # image 1: two objects, one found, one missed, plus a false alarm. Ranked: TP FP TP FP over 3 objects:
    # recall 1/3 1/3 2/3 2/3, precision 1 1/2 2/3 1/2 -> envelope 1, 1, 2/3, 2/3 -> AP = 1/3 + 2/9 = 5/9.
    dets = [[D(0.9, (0, 0, 10, 10)), D(0.8, (0, 0, 10, 10))], [D(0.7, (20, 20, 30, 30)), D(0.6, (50, 50, 60, 60))]]
    gts = [[G((0, 0, 10, 10))], [G((0, 0, 10, 10)), G((20, 20, 30, 30))]]
    m = evaluate_detections(dets, gts, "x")
    assert m.ap == pytest.approx(5 / 9)
    assert m.recall == pytest.approx(2 / 3) and m.precision == pytest.approx(0.5) and m.num_gt == 3
    # the curve after each ranked detection (what the demo report plots), by hand as above
    assert m.recall_curve == pytest.approx([1 / 3, 1 / 3, 2 / 3, 2 / 3])
    assert m.precision_curve == pytest.approx([1, 1 / 2, 2 / 3, 1 / 2])
    # other classes are not counted; a perfect list has AP 1
    assert evaluate_detections([[D(1.0, (0, 0, 10, 10), "y")]], [[G((0, 0, 10, 10))]], "x").ap == 0.0
    assert evaluate_detections([[D(0.5, (0, 0, 10, 10))]], [[G((1, 0, 10, 10))]], "x").ap == pytest.approx(1.0)


def test_iou_threshold_and_ignored_boxes():
    gts = [[G((0, 0, 10, 10)), G((100, 100, 110, 110), ignore=True)]]
    # IoU of (0,0,10,10) with (5,0,15,10) is 50/150 = 1/3: a hit at 0.3, a false alarm at 0.5
    assert iou_matrix([(0, 0, 10, 10)], [(5, 0, 15, 10)])[0, 0] == pytest.approx(1 / 3)
    assert evaluate_detections([[D(0.9, (5, 0, 15, 10))]], gts, "x", iou=0.3).ap == pytest.approx(1.0)
    assert evaluate_detections([[D(0.9, (5, 0, 15, 10))]], gts, "x", iou=0.5).ap == 0.0
    # a detection on an ignored box is neither a hit nor a false alarm; the ignored box is no miss
    m = evaluate_detections([[D(0.95, (100, 100, 110, 110)), D(0.9, (0, 0, 10, 10))]], gts, "x")
    assert m.ap == pytest.approx(1.0) and m.num_gt == 1 and m.num_detections == 1


def test_interpolation_and_bad_arguments():
    assert average_precision(np.array([]), np.array([])) == 0.0
    assert average_precision(np.array([1.0, 0.5]), np.array([0.5, 0.5])) == pytest.approx(0.5)
    with pytest.raises(ValueError, match="same images"):
        evaluate_detections([[]], [[], []], "x")
    with pytest.raises(ValueError, match="iou"):
        evaluate_detections([[]], [[]], "x", iou=0.0)
