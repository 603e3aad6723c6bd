"""The one Detection type and its per-frame JSON (holoscene.detect.detection)."""
from __future__ import annotations

import json

import numpy as np
import pytest

from holoscene.detect import Detection, detections_from_json, read_detections, write_detections


def test_json_round_trip_keeps_every_field(tmp_path):
    T = np.eye(4)
    T[:3, 3] = [0.1, -0.2, 2.0]
    dets = [Detection("pedestrian", 0.8125, (10.0, 20.5, 40.0, 100.0), source="hog", depth=12.5),
            Detection("desk", 1.0, (0, 0, 5, 5), source="apriltag", tag_id=7, T_camera_tag=T),
            Detection("car", 0.25, (1, 2, 3, 4), box3d={"center": [1.0, 2.0, 3.0], "size": [4.0, 2.0, 1.5], "yaw": 0.1})]
    p = write_detections(tmp_path / "f.json", dets)
    back = read_detections(p)
    assert [b.to_dict() for b in back] == [d.to_dict() for d in dets]
    np.testing.assert_allclose(back[1].T_camera_tag, T)
    assert json.loads(p.read_text())[0].keys() == {"category", "score", "box", "source", "depth"}
    assert Detection("a", 0.5, (0, 0, 1, 1)).to_dict() == {"category": "a", "score": 0.5, "box": [0.0, 0.0, 1.0, 1.0]}


def test_reads_the_simulators_detection_files(tmp_path):
    from holoscene.cli import main

    out = tmp_path / "seq"
    assert main(["sim", "indoor", "--frames", "2", "--seed", "1", "--out", str(out), "--no-progress"]) == 0
    files = sorted((out / "detections").glob("*.json"))
    assert len(files) == 2
    for f in files:
        dets = read_detections(f)
        assert all(isinstance(d, Detection) and 0 <= d.score <= 1 for d in dets)
        # the reader/writer pair reproduces the simulator's bytes
        write_detections(tmp_path / "again.json", dets)
        assert (tmp_path / "again.json").read_bytes() == f.read_bytes()


@pytest.mark.parametrize("record, message", [
    ({"category": "car", "score": 1.5, "box": [0, 0, 1, 1]}, r"\[0\]: score must be in \[0, 1\], got 1.5"),
    ({"category": "car", "score": 0.5, "box": [0, 0, 1]}, r"\[0\]: box must be 4 finite numbers"),
    ({"category": "car", "score": 0.5, "box": [5, 0, 1, 1]}, r"box must have x1 >= x0"),
    ({"category": "car", "score": 0.5, "box": ["a", 0, 1, 1]}, r"box must be 4 numbers"),
    ({"category": "", "score": 0.5, "box": [0, 0, 1, 1]}, r"category must be a non-empty string"),
    ({"category": "car", "box": [0, 0, 1, 1]}, r"missing key 'score'"),
    ({"category": "car", "score": 0.5, "box": [0, 0, 1, 1], "colour": 3}, r"unknown keys \['colour'\]"),
    ({"category": "car", "score": True, "box": [0, 0, 1, 1]}, r"score must be a number"),
    ({"category": "car", "score": 0.5, "box": [0, 0, 1, 1], "T_camera_tag": [[1, 0], [0, 1]]}, r"4x4"),
])
def test_bad_records_name_the_record_and_key(record, message):
    with pytest.raises(ValueError, match=message):
        detections_from_json(json.dumps([record]))


def test_bad_files(tmp_path):
    p = tmp_path / "d.json"
    p.write_text("{not json")
    with pytest.raises(ValueError, match="d.json: not valid JSON"):
        read_detections(p)
    p.write_text('{"category": "car"}')
    with pytest.raises(ValueError, match="expected a JSON list"):
        read_detections(p)
    p.write_bytes(b"\xff\xfe[")
    with pytest.raises(OSError, match="cannot read detections"):
        read_detections(p)
    with pytest.raises(OSError, match="cannot read detections"):
        read_detections(tmp_path / "missing.json")
