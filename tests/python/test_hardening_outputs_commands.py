"""Issue 13: commands that write several files leave all of them or none. A failure injected half-way (a full
disk on the last file) leaves the previous result intact and no temporary behind."""
import errno
from pathlib import Path

import pytest

from holoscene.cli import main
from holoscene.io.atomic import atomic_files


def _full_disk(*a, **k):
    raise OSError(errno.ENOSPC, "No space left on device")


def _listing(d: Path) -> dict:
    return {p.relative_to(d).as_posix(): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


def test_atomic_files_all_or_nothing(tmp_path):
    a, b = tmp_path / "r.json", tmp_path / "r.config.yaml"
    a.write_text("old result")
    with pytest.raises(OSError, match="No space"):
        with atomic_files(a, b) as (ta, tb):
            assert ta.name == a.name and tb.name == b.name and ta.parent != tmp_path
            ta.write_text("new result")
            _full_disk()
    assert a.read_text() == "old result" and not b.exists()
    assert sorted(p.name for p in tmp_path.parent.iterdir() if p.name.startswith(f".{tmp_path.name}.")) == []
    with atomic_files(a, b) as (ta, tb):
        ta.write_text("new result")
        tb.write_text("k: 1\n")
    assert a.read_text() == "new result" and b.read_text() == "k: 1\n"
    with pytest.raises(ValueError, match="share one directory"):
        with atomic_files(a, tmp_path / "sub" / "x"):
            pass


@pytest.fixture(scope="module")
def indoor(tmp_path_factory):
    from holoscene.sim.indoor import IndoorConfig, generate_indoor

    out = tmp_path_factory.mktemp("indoor") / "seq"
    generate_indoor(out, ["office"], 4, seed=3, progress=False, config=IndoorConfig(width=320, height=240,
                                                                                       fx=262.0, fy=262.0))
    return out


def test_sim_indoor_failure_half_way_leaves_no_files(tmp_path, monkeypatch):
    from holoscene.sim.indoor import IndoorConfig, generate_indoor
    from holoscene.sim.indoor.writer import IndoorSequenceWriter

    calls = []

    def fail_second(self, name, res):
        calls.append(name)
        if len(calls) == 2:
            _full_disk()

    monkeypatch.setattr(IndoorSequenceWriter, "write_detections", fail_second)
    out = tmp_path / "seq"
    with pytest.raises(OSError, match="No space"):
        generate_indoor(out, ["office"], 3, seed=3, progress=False, config=IndoorConfig(width=64, height=48))
    assert len(calls) == 2 and not out.exists() and list(tmp_path.iterdir()) == []


def test_scenegraph_failure_on_the_config_keeps_the_previous_graph(indoor, tmp_path, monkeypatch, capsys):
    from holoscene.pipelines.scenegraph_indoor import SceneGraphConfig

    out = tmp_path / "graph.json"
    assert main(["scenegraph", str(indoor), "--out", str(out), "--no-progress"]) == 0
    before = _listing(tmp_path)
    assert set(before) == {"graph.json", "graph.config.yaml"}
    (tmp_path / "graph.json").write_text('{"old": true}')
    before = _listing(tmp_path)
    monkeypatch.setattr(SceneGraphConfig, "dump", _full_disk)  # the graph is written, then the disk is full
    assert main(["scenegraph", str(indoor), "--out", str(out), "--no-progress"]) == 2
    assert "No space" in capsys.readouterr().err
    assert _listing(tmp_path) == before  # the old graph, not the new one beside the old config
    assert [p.name for p in tmp_path.parent.iterdir() if p.name.startswith(f".{tmp_path.name}.")] == []


def test_learn_context_failure_on_the_config_leaves_no_model(indoor, tmp_path, monkeypatch, capsys):
    from holoscene.context import ContextConfig

    out = tmp_path / "model.json"
    monkeypatch.setattr(ContextConfig, "dump", _full_disk)
    assert main(["learn-context", str(indoor), "--out", str(out)]) == 2
    assert "No space" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_detect_failure_on_the_overlay_leaves_no_detections(tmp_path, monkeypatch, capsys):
    import cv2
    import numpy as np

    from holoscene import viz

    img = tmp_path / "in" / "street.png"
    img.parent.mkdir()
    cv2.imwrite(str(img), np.full((96, 128, 3), 120, np.uint8))
    out = tmp_path / "out" / "det.json"
    out.parent.mkdir()
    monkeypatch.setattr(viz, "save_image", _full_disk)  # detections and config written, then the disk is full
    assert main(["detect", str(img), "--detector", "hog", "--out", str(out)]) == 2
    assert "No space" in capsys.readouterr().err and list(out.parent.iterdir()) == []


def test_tags_failure_on_the_config_keeps_the_previous_tags(indoor, tmp_path, monkeypatch, capsys):
    from holoscene.detect.apriltag import AprilTagDetectorConfig

    out = tmp_path / "run"
    assert main(["tags", str(indoor), "--out", str(out)]) == 0
    assert "recall n/a (0/0 visible tags)" in capsys.readouterr().out  # no tag in view: was a TypeError
    before = _listing(out)
    assert "tags/summary.json" in before and "tags/detector_config.yaml" in before and len(before) == 4 + 2
    (out / "tags" / "summary.json").write_text('{"old": true}')
    before = _listing(out)
    monkeypatch.setattr(AprilTagDetectorConfig, "dump", _full_disk)  # every frame and the summary written, then full
    assert main(["tags", str(indoor), "--out", str(out)]) == 2
    assert "No space" in capsys.readouterr().err and _listing(out) == before


def test_track_failure_half_way_leaves_no_output(tmp_path, monkeypatch, capsys):
    from holoscene.pipelines import track_street

    seq = tmp_path / "seq"
    assert main(["sim", "street", "--frames", "4", "--seed", "5", "--width", "160", "--height", "96",
                 "--no-shadows", "--out", str(seq), "--no-progress"]) == 0
    calls = []
    write = track_street.write_tracks

    def fail_third(*a, **k):
        calls.append(a[0])
        if len(calls) == 3:
            _full_disk()
        return write(*a, **k)

    monkeypatch.setattr(track_street, "write_tracks", fail_third)
    out = tmp_path / "out"
    assert main(["track", str(seq), "--out", str(out), "--no-progress"]) == 2
    assert "No space" in capsys.readouterr().err and len(calls) == 3
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["seq"]


def _fail_on(monkeypatch, module, attr: str, name: str) -> list:
    """Make ``module.attr`` (a writer taking the path first) raise a full disk on the file called ``name``."""
    real, calls = getattr(module, attr), []

    def write(path, *a, **k):
        if Path(path).name == name:
            calls.append(path)
            _full_disk()
        return real(path, *a, **k)

    monkeypatch.setattr(module, attr, write)
    return calls


def _no_temporaries(*dirs: Path) -> bool:
    return all(not p.name.endswith(".tmp") for d in dirs for p in d.rglob("*"))


@pytest.fixture(scope="module")
def street(tmp_path_factory):
    seq = tmp_path_factory.mktemp("street") / "seq"
    assert main(["sim", "street", "--frames", "3", "--seed", "5", "--width", "320", "--height", "180",
                 "--no-shadows", "--out", str(seq), "--no-progress"]) == 0
    return seq


def test_adas_failure_on_the_summary_keeps_the_previous_output(street, tmp_path, monkeypatch, capsys):
    from holoscene.io import atomic

    out = tmp_path / "adas"
    assert main(["adas", str(street), "--out", str(out), "--no-progress", "--max-disparity", "64"]) == 0
    (out / "frames" / "000000.json").write_text("[]")
    before = _listing(out)
    assert "summary.json" in before and "adas_config.yaml" in before and "tracks/000002.json" in before
    calls = _fail_on(monkeypatch, atomic, "atomic_write_bytes", "summary.json")  # every frame written, then full
    assert main(["adas", str(street), "--out", str(out), "--no-progress", "--max-disparity", "64"]) == 2
    assert "No space" in capsys.readouterr().err and len(calls) == 1
    assert _listing(out) == before and _no_temporaries(tmp_path) and sorted(p.name for p in tmp_path.iterdir()) == ["adas"]


def test_demo_failure_on_the_report_keeps_the_previous_demo(tmp_path, monkeypatch, capsys):
    from holoscene.io import atomic

    out = tmp_path / "demo"
    argv = ["demo", "--out", str(out), "--parts", "street", "--street-frames", "3", "--street-width", "320",
            "--street-height", "180", "--no-progress", "--quiet"]
    assert main(argv) == 0
    (out / "metrics.json").write_text('{"old": true}')
    before = _listing(out)
    assert {"report.html", "demo_config.yaml", "street/adas/summary.json", "street/sequence/calib.txt"} <= set(before)
    calls = _fail_on(monkeypatch, atomic, "atomic_write_bytes", "report.html")  # everything else written
    assert main(argv) == 2
    assert "No space" in capsys.readouterr().err and len(calls) == 1
    assert _listing(out) == before and _no_temporaries(tmp_path) and sorted(p.name for p in tmp_path.iterdir()) == ["demo"]
    monkeypatch.undo()
    assert main(argv[:2] + [str(tmp_path / "new")] + argv[3:]) == 0  # a fresh folder: the summary names it
    assert f'"sequence": "{tmp_path / "new" / "street" / "sequence"}"' in (
        tmp_path / "new" / "street" / "adas" / "summary.json").read_text()


def test_batch_each_sequence_and_the_tables_all_or_nothing(street, tmp_path, monkeypatch, capsys):
    from holoscene.io import atomic

    out = tmp_path / "batch"
    argv = ["batch", "adas", str(street), str(street), "--out", str(out), "--serial", "--no-progress",
            "--max-frames", "2"]
    real, n = atomic.atomic_write_bytes, []

    def fail_second_summary(path, *a, **k):  # the second sequence dies on its last file
        if Path(path).name == "summary.json":
            n.append(path)
            if len(n) == 2:
                _full_disk()
        return real(path, *a, **k)

    monkeypatch.setattr(atomic, "atomic_write_bytes", fail_second_summary)
    assert main(argv) == 1
    assert "FAILED" in capsys.readouterr().out
    assert sorted(p.name for p in out.iterdir()) == ["batch.csv", "batch.html", "batch.json", "batch_config.yaml",
                                                      "seq"]  # no seq-2, not even half of it
    monkeypatch.undo()
    (out / "batch.csv").write_text("old")
    before = _listing(out)
    _fail_on(monkeypatch, Path, "write_bytes", "batch.json")  # the sequences and three tables done, then full
    assert main(argv) == 2
    assert "No space" in capsys.readouterr().err
    after = _listing(out)
    assert {k: v for k, v in after.items() if not k.startswith("seq")} == {
        k: v for k, v in before.items() if not k.startswith("seq")}  # the old tables, none of the new
    assert _no_temporaries(tmp_path)


def test_convert_bag_failure_at_the_end_leaves_no_folder(indoor, tmp_path, monkeypatch, capsys):
    pytest.importorskip("rosbags", reason="ROS bag support needs rosbags (pip install 'holoscene[ros]')")
    import numpy as np

    from holoscene.io import tum_rgbd
    from holoscene.io.rosbag import BagWriter

    seq = tum_rgbd.read_tum_rgbd(indoor)  # a bag of the indoor fixture's frames
    bag = tmp_path / "b"
    with BagWriter(bag, "ros2") as w:
        w.camera_info("/camera/color/camera_info", seq.frames[0].timestamp, seq.intrinsics.K, seq.intrinsics.width,
                      seq.intrinsics.height)
        for i, f in enumerate(seq.frames):
            w.image("/camera/color/image_raw", f.timestamp, seq.rgb(i), "rgb8", "camera_color_optical_frame")
            d = seq.depth(i)
            w.image("/camera/depth/image_raw", f.depth_timestamp, np.nan_to_num(d).astype(np.float32), "32FC1",
                    "camera_color_optical_frame")
    calls = _fail_on(monkeypatch, tum_rgbd, "atomic_write", "intrinsics.json")  # every image and list written
    assert main(["convert", str(bag), "--to", "tum", str(tmp_path / "tum"), "--no-progress"]) == 2
    assert "No space" in capsys.readouterr().err and len(calls) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b"] and _no_temporaries(tmp_path)
    monkeypatch.undo()
    assert main(["convert", str(bag), "--to", "tum", str(tmp_path / "tum"), "--no-progress"]) == 0
    assert len(tum_rgbd.read_tum_rgbd(tmp_path / "tum")) == len(seq)


@pytest.mark.parametrize("model", ["vehicle-classifier", "region-classifier"])
def test_train_failure_on_the_config_keeps_the_previous_model(model, street, tmp_path, monkeypatch, capsys):
    from holoscene.detect.regions_train import RegionTrainConfig
    from holoscene.detect.vehicle import VehicleTrainConfig

    if model == "vehicle-classifier":
        out, argv, cfg_cls = tmp_path / "m.yml", [str(street)], VehicleTrainConfig
    else:
        out, argv, cfg_cls = tmp_path / "m.npz", ["--seeds", "11", "--frames", "1", "--epochs", "1"], RegionTrainConfig
    argv = ["train", model, *argv, "--out", str(out)]
    assert main(argv) == 0
    before = _listing(tmp_path)
    assert set(before) == {out.name, "m.config.yaml"}
    out.write_bytes(b"old model")
    before = _listing(tmp_path)
    monkeypatch.setattr(cfg_cls, "dump", _full_disk)  # the model is written, then the disk is full
    assert main(argv) == 2
    assert "No space" in capsys.readouterr().err
    assert _listing(tmp_path) == before  # the old model with its config, not the new model beside the old config
    assert _no_temporaries(tmp_path) and sorted(p.name for p in tmp_path.iterdir()) == sorted(before)
    assert [p.name for p in tmp_path.parent.iterdir() if p.name.startswith(f".{tmp_path.name}.")] == []


def test_learn_priors_failure_on_the_scenes_keeps_the_previous_priors(tmp_path, monkeypatch, capsys):
    from holoscene.pipelines import learn_priors

    out = tmp_path / "p.json"
    argv = ["learn-priors", "--sim-seeds", "5:6", "--sim-rooms", "2", "--out", str(out), "--write-scenes",
            str(tmp_path / "scenes.json")]
    assert main(argv) == 0
    assert set(_listing(tmp_path)) == {"p.json", "p_config.yaml", "scenes.json"}
    out.write_text('{"old": true}')
    before = _listing(tmp_path)
    monkeypatch.setattr(learn_priors, "write_scenes", _full_disk)  # priors and config written, then the scenes fail
    assert main(argv[:2] + ["7:8"] + argv[3:]) == 2
    assert "No space" in capsys.readouterr().err
    assert _listing(tmp_path) == before and _no_temporaries(tmp_path)
    assert [p.name for p in tmp_path.parent.iterdir() if p.name.startswith(f".{tmp_path.name}.")] == []


def test_indoor_failure_on_the_config_keeps_the_previous_output(indoor, tmp_path, monkeypatch, capsys):
    from holoscene.pipelines.indoor import IndoorConfig

    out = tmp_path / "run"
    assert main(["indoor", str(indoor), "--out", str(out), "--no-progress"]) == 0
    before = _listing(out)
    assert {"graph.json", "scene.bt", "rooms.json", "queries.json", "summary.json", "indoor_config.yaml"} <= set(before)
    (out / "summary.json").write_text('{"old": true}')
    before = _listing(out)
    monkeypatch.setattr(IndoorConfig, "dump", _full_disk)  # graph, OctoMap, rooms, queries, summary, then full
    assert main(["indoor", str(indoor), "--out", str(out), "--no-progress"]) == 2
    assert "No space" in capsys.readouterr().err
    assert _listing(out) == before and _no_temporaries(tmp_path) and sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_indoor_octomap_over_budget_fails_before_any_work(indoor, tmp_path, monkeypatch, capsys):
    from holoscene.pipelines import indoor as pipeline

    def no_work(*a, **k):
        raise AssertionError("a stage ran before the OctoMap budget was checked")

    monkeypatch.setattr(pipeline, "run_scenegraph", no_work)
    monkeypatch.setattr(pipeline, "_tag_detections", no_work)  # the first stage with --tags
    out = tmp_path / "run"
    assert main(["indoor", str(indoor), "--out", str(out), "--no-progress", "--tags", "--resolution", "0.001",
                 "--pixel-step", "1"]) == 2
    err = capsys.readouterr().err
    assert "pixel_step=1" in err and "resolution=0.001" in err and "would need" in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []
