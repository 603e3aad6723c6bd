"""``holoscene track`` and ``holoscene eval track`` on a small simulated street: the files, their round trip,
tracking quality with a perfect detector, and clear errors for bad sequences."""
import json
import shutil

import numpy as np
import pytest

from holoscene.cli import main
from holoscene.track import read_tracks


@pytest.fixture(scope="module")
def street(tmp_path_factory):
    out = tmp_path_factory.mktemp("track") / "seq"
    assert main(["sim", "street", "--frames", "12", "--seed", "5", "--width", "320", "--height", "180",
                 "--no-shadows", "--out", str(out), "--no-progress"]) == 0
    return out


def test_track_writes_tracks_overlays_and_config(street, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["track", str(street), "--out", str(out), "--depth", "disp_gt", "--no-progress"]) == 0
    assert "confirmed tracks" in capsys.readouterr().out
    files = sorted((out / "tracks").glob("*.json"))
    assert len(files) == 12 and len(list((out / "overlay").glob("*.png"))) == 12
    assert len(list((out / "datmo").glob("*.json"))) == 12 and (out / "static_map.yaml").is_file()
    stamps = [float(v) for v in (street / "times.txt").read_text().split()]
    for k, f in enumerate(files):
        frame, ts, tracks = read_tracks(f)
        assert frame == k and ts == pytest.approx(stamps[k])
        for t in tracks:
            assert t.age >= 0 and t.hits >= 2 and len(t.covariance) == 4   # birth_score 1.2: two hits at least
    for f in sorted((out / "detections").glob("*.json")):
        sup = json.loads((out / "support" / f.name).read_text())
        assert len(sup) == len(json.loads(f.read_text())) and all(0.0 <= v <= 1.0 for v in sup)
    from holoscene.pipelines.track_street import TrackStreetConfig

    assert TrackStreetConfig.load(out / "track_config.yaml").depth == "disp_gt"


def test_eval_track_with_a_perfect_detector_tracks_almost_everything(street, tmp_path):
    cfg = tmp_path / "perfect.yaml"
    # a perfect detector never misses a visible object: no coasting is reported (a coasting track is behind an
    # occluder, where the visible-box GT has nothing)
    cfg.write_text("track:\n  depth: disp_gt\n  ego: gt\n  tracker:\n    report_misses: 0\n  detector:\n    miss_base: 0.0\n    miss_occlusion: 0.0\n"
                   "    miss_small: 0.0\n    miss_truncation: 0.0\n    jitter: 0.0\n    duplicate_rate: 0.0\n"
                   "    confusion_rate: 0.0\n    fp_fraction: 0.0\n")
    dst = tmp_path / "m.json"
    assert main(["eval", "track", str(street), "--config", str(cfg), "--json", str(dst), "--no-progress"]) == 0
    m = json.loads(dst.read_text())
    h, n = m["holoscene"], m["norfair"]
    assert set(h) >= {"mota", "motp", "idf1", "hota", "id_switches"} and set(n) == set(h)
    assert h["num_objects"] > 20
    # what is lost is the birth delay of each object: M - 1 = 2 frames of 12
    assert h["mota"] > 0.7 and h["idf1"] > 0.8 and h["id_switches"] == 0
    assert h["motp"] > 0.95                                       # boxes are the (exact) detections
    assert m["config"]["track"]["ego"] == "gt"
    v = m["velocity_error"]                                       # the moving / static split adds up
    assert v["moving"]["count"] + v["static"]["count"] == v["count"]


def test_empty_detections_and_time_going_backwards(street, tmp_path, capsys):
    dets = tmp_path / "dets"
    dets.mkdir()
    for k in range(12):
        (dets / f"{k:06d}.json").write_text("[]")
    out = tmp_path / "o1"
    assert main(["track", str(street), "--out", str(out), "--detections", str(dets), "--depth", "ground",
                 "--no-overlays", "--no-progress"]) == 0
    assert all(read_tracks(f)[2] == [] for f in (out / "tracks").glob("*.json"))
    bad = tmp_path / "bad"
    shutil.copytree(street, bad)
    t = np.array([float(v) for v in (bad / "times.txt").read_text().split()])
    t[6] = t[2]
    (bad / "times.txt").write_text("".join(f"{v:.6f}\n" for v in t))
    capsys.readouterr()
    assert main(["track", str(bad), "--out", str(tmp_path / "o2"), "--depth", "ground", "--no-overlays",
                 "--no-progress"]) == 2
    assert "backwards" in capsys.readouterr().err
    assert main(["track", str(tmp_path / "nothing"), "--out", str(tmp_path / "o3"), "--no-progress"]) == 2
    assert "SEQ_DIR" in capsys.readouterr().err
