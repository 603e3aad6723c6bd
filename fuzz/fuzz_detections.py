"""Fuzz harness: per-frame detections JSON (detect.read_detections)."""
import sys

import numpy as np  # noqa: F401

from _common import feed_file, floats, main, rejected, scratch  # noqa: F401

from holoscene.detect.detection import detections_to_json, read_detections


def test_one_input(data: bytes) -> None:
    dets = feed_file(data, "d.json", read_detections)
    if dets is not None:  # writing is a fixed point after one round (the writer rounds coordinates)
        text = detections_to_json(dets)
        p = scratch("again.json")
        p.write_text(text, encoding="utf-8")
        assert detections_to_json(read_detections(p)) == text

if __name__ == "__main__":
    main(test_one_input)
