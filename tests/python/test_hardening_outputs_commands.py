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
