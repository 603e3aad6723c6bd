"""The error analysis of ``holoscene eval context`` (pipelines/eval_context_errors.py) on hand-made frames whose
AP, perfectly ranked AP, recall ceiling and localisation misses are known by hand."""
import pytest

from holoscene.detect.detection import Detection
from holoscene.detect.evaluate import GroundTruthBox
from holoscene.pipelines.eval_context_errors import error_analysis


def _frames():
    """Four labelled vehicles: A found by a low-scored box (behind a high-scored wrong one), B found, C only
    by a box at IoU 0.4 (a localisation miss), D by nothing; and a don't-care vehicle that a box matches."""
    gt = [GroundTruthBox("vehicle", (0, 0, 10, 10)), GroundTruthBox("vehicle", (100, 0, 110, 10)),
          GroundTruthBox("vehicle", (200, 0, 210, 10)), GroundTruthBox("vehicle", (300, 0, 310, 10)),
          GroundTruthBox("vehicle", (400, 0, 410, 10), ignore=True)]
    dets = [Detection("vehicle", 0.9, (500, 0, 510, 10)),        # wrong, ranked first
            Detection("vehicle", 0.2, (0, 0, 10, 10)),           # A
            Detection("vehicle", 0.5, (100, 0, 110, 10)),        # B
            Detection("vehicle", 0.8, (200, 0, 210, 4)),         # C at IoU 0.4
            Detection("vehicle", 0.7, (400, 0, 410, 10))]        # don't care
    return [dets], [gt]


def test_error_analysis_against_hand_counts():
    dets, gts = _frames()
    e = error_analysis(dets, gts, ["vehicle", "sky"])["vehicle"]
    # ranked: wrong (0.9), C wrong (0.8), B (0.5) -> P 1/3 at R 1/4, A (0.2) -> P 1/2 at R 1/2: AP = 1/4 * 1/2 * 2
    assert e["ap"] == pytest.approx(0.25, abs=1e-6)
    assert e["ap_ranked"] == pytest.approx(0.5, abs=1e-6)       # A and B first: precision 1 up to recall 1/2
    assert e["recall_ceiling"] == pytest.approx(0.5)            # 2 of the 4 cared-for vehicles have a box
    assert (e["localisation_misses"], e["misses"], e["labelled"]) == (1, 1, 4)
    s = error_analysis(dets, gts, ["sky"])["sky"]
    assert s == {"ap": 0.0, "ap_ranked": 0.0, "recall_ceiling": 0.0, "localisation_misses": 0, "misses": 0,
                 "labelled": 0}


def test_error_analysis_refuses_bad_input():
    dets, gts = _frames()
    with pytest.raises(ValueError, match="loose"):
        error_analysis(dets, gts, ["vehicle"], iou=0.5, loose=0.6)
    with pytest.raises(ValueError, match="gts"):
        error_analysis(dets, gts * 2, ["vehicle"])
