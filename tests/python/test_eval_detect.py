"""``holoscene eval detect`` on a small pedestrian-rich street sequence: the metrics file, its consistency
(both modes see the same GT), and clear errors (AP itself is tested in test_detect_evaluate.py)."""
import json

import pytest

from holoscene.cli import main


@pytest.fixture(scope="module")
def street(tmp_path_factory):
    out = tmp_path_factory.mktemp("eval") / "seq"
    cfg = out.parent / "peds.yaml"
    cfg.write_text("n_pedestrians: 40\nn_parked_fill: 0.3\n")
    assert main(["sim", "street", "--config", str(cfg), "--frames", "3", "--seed", "11", "--out", str(out),
                 "--no-progress"]) == 0
    return out


def test_eval_detect_writes_consistent_metrics(street, tmp_path, capsys):
    dst = tmp_path / "m.json"
    assert main(["eval", "detect", str(street), "--json", str(dst), "--no-progress"]) == 0
    m = json.loads(dst.read_text())
    assert m["frames"] == 3
    for block in (m["classes"], m["sliding_window"]):
        c = block["pedestrian"]
        assert 0.0 <= c["ap"] <= 1.0 and 0.0 <= c["precision"] <= 1.0 and 0.0 <= c["recall"] <= 1.0
        assert c["num_gt"] == m["classes"]["pedestrian"]["num_gt"] > 0
    v = m["classes"]["vehicle"]
    assert v["num_gt"] > 0 and 0.0 <= v["ap"] <= 1.0
    assert set(m["ms_per_frame"]) == {"sgm", "ground", "hypotheses", "sliding_window"}
    assert all(v > 0 for v in m["ms_per_frame"].values())
    assert set(m["cpu_ms_per_frame"]) == {"hypotheses", "sliding_window"}
    assert all(v > 0 for v in m["cpu_ms_per_frame"].values())
    assert m["cpu_speedup"] == pytest.approx(m["cpu_ms_per_frame"]["sliding_window"]
                                             / m["cpu_ms_per_frame"]["hypotheses"], rel=0.02)
    assert m["config"]["pedestrians"]["geometry"]["enabled"] and m["config"]["obstacles"]["seed_pedestrians"]
    assert m["config"]["threshold"] == 0.0
    out = capsys.readouterr().out
    assert "stereo hypotheses + HOG" in out and "full-image HOG" in out


def test_eval_detect_bad_input(tmp_path, capsys):
    assert main(["eval", "detect", str(tmp_path), "--no-progress"]) == 2
    assert "calib" in capsys.readouterr().err
    assert main(["eval", "detect", str(tmp_path), "--iou", "2", "--no-progress"]) == 2
    assert "--iou: must be <= 1" in capsys.readouterr().err


def test_detect_command_with_stereo_hypotheses(street, tmp_path, capsys):
    """``holoscene detect --detector hog|vehicle --disparity D --focal F --baseline B`` on a street frame: the
    detections are the common type and each sits on a GT object of its class (IoU >= 0.3)."""
    from holoscene.detect import read_detections
    from holoscene.detect.evaluate import iou_matrix
    from holoscene.io.disparity import read_kitti_png, write_disparity
    from holoscene.io.kitti import read_stereo_calib

    calib = read_stereo_calib(street / "calib.txt")
    labels = json.loads((street / "labels" / "000001.json").read_text())
    disp = tmp_path / "d.pfm"
    write_disparity(disp, read_kitti_png(street / "disp_gt" / "000001.png"))
    found_any = False
    for det, classes in (("hog", {"pedestrian"}), ("vehicle", {"car", "van", "truck"})):
        out = tmp_path / f"{det}.json"
        assert main(["detect", str(street / "image_2" / "000001.png"), "--detector", det, "--disparity", str(disp),
                     "--focal", str(calib.focal), "--baseline", str(calib.baseline), "--out", str(out)]) == 0
        gt = [o["box_visible"] for o in labels["objects"] if o["class"] in classes and o["box_visible"]]
        for d in read_detections(out):
            found_any = True
            assert iou_matrix([d.box], gt).max() >= 0.3, (det, d)
    assert found_any
    capsys.readouterr()
    assert main(["detect", str(street / "image_2" / "000001.png"), "--detector", "vehicle",
                 "--out", str(tmp_path / "v.json")]) == 2
    assert "disparity" in capsys.readouterr().err
