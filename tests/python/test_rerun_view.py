"""Live view (``--rerun FILE.rrd``) of both pipelines: the recording passes the Rerun CLI's ``rrd verify`` (the
viewer can load it), and read back with the Rerun SDK's own RRD reader it equals what the pipeline wrote to its
output folder (detections, tracks, grids, graph.json, poses, OctoMap), frame by frame on the ``frame`` and
``time`` timelines."""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("rerun")

from rerun.chunk import RrdReader  # noqa: E402

from holoscene.cli import main  # noqa: E402
from holoscene.detect.detection import read_detections  # noqa: E402
from holoscene.io.images import read_image  # noqa: E402
from holoscene.io.tum_rgbd import read_tum_rgbd  # noqa: E402
from holoscene.scenegraph.extraction import ExtractionConfig, suppress_duplicates  # noqa: E402
from holoscene.scenegraph.model import SceneGraph  # noqa: E402
from holoscene.sim.indoor import generate_indoor  # noqa: E402
from holoscene.sim.street import StreetConfig, generate_street  # noqa: E402
from holoscene.viz.rerun_log import RerunLog  # noqa: E402

STREET_FRAMES, INDOOR_FRAMES = 5, 8


def _entities(path) -> dict[str, list[dict]]:
    """entity path -> its logged rows (component columns, ``frame`` and ``time`` in ns), in frame order."""
    out: dict[str, list[dict]] = {}
    for chunk in RrdReader(path).stream():
        batch = chunk.to_record_batch()
        rows = batch.to_pylist()
        if "time" in batch.schema.names:
            ns = batch.column("time").cast("int64").to_pylist()
            for r, t in zip(rows, ns):
                r["time"] = t
        out.setdefault(chunk.entity_path, []).extend(rows)
    for rows in out.values():
        rows.sort(key=lambda r: r.get("frame", -1))
    return out


def _viewer_loads(path) -> None:
    """The Rerun CLI's own check that the viewer can load and interpret the file (`rerun rrd verify`)."""
    p = subprocess.run([sys.executable, "-m", "rerun", "rrd", "verify", str(path)], capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == 0 and "1 file verified without error" in p.stdout + p.stderr, p.stdout + p.stderr
    assert len(RrdReader(path).blueprints()) == 1  # the pipeline's viewer layout travels with the recording


@pytest.fixture(scope="module")
def street(tmp_path_factory):
    root = tmp_path_factory.mktemp("rr_street")
    seq = root / "seq"
    generate_street(seq, StreetConfig(frames=STREET_FRAMES, seed=611).updated(
        {"camera.width": 320, "camera.height": 180}), progress=False)
    rc = main(["adas", str(seq), "--out", str(root / "out"), "--rerun", str(root / "adas.rrd"), "--no-progress"])
    assert rc == 0
    _viewer_loads(root / "adas.rrd")
    return seq, root / "out", _entities(root / "adas.rrd")


@pytest.fixture(scope="module")
def indoor(tmp_path_factory):
    root = tmp_path_factory.mktemp("rr_indoor")
    seq = root / "seq"
    generate_indoor(seq, ["office"], INDOOR_FRAMES, seed=23, progress=False)
    rc = main(["indoor", str(seq), "--out", str(root / "out"), "--rerun", str(root / "indoor.rrd"), "--no-progress"])
    assert rc == 0
    _viewer_loads(root / "indoor.rrd")
    return seq, root / "out", _entities(root / "indoor.rrd")


def test_adas_recording_matches_outputs(street):
    seq, out, ent = street
    summary = json.loads((out / "summary.json").read_text())
    names = [f["frame"] for f in summary["per_frame"]]
    assert len(names) == summary["frames"] == STREET_FRAMES
    for e in ("/camera/image", "/camera/image/detections", "/camera/disparity", "/grid/fused", "/world/vehicle",
              "/world/tracks"):
        assert [r["frame"] for r in ent[e]] == list(range(STREET_FRAMES)), e
    stamps = np.loadtxt(seq / "times.txt", ndmin=1)[:STREET_FRAMES]
    assert [r["time"] for r in ent["/camera/image"]] == [round(t * 1e9) for t in stamps]
    n_tracks = 0
    for k, name in enumerate(names):
        records = json.loads((out / "frames" / f"{name}.json").read_text())
        boxes = ent["/camera/image/detections"][k]
        assert len(boxes["Boxes2D:centers"]) == len(records) == summary["per_frame"][k]["detections"]
        for rec, c, h, lab in zip(records, boxes["Boxes2D:centers"], boxes["Boxes2D:half_sizes"],
                                  boxes["Boxes2D:labels"]):
            x0, y0, x1, y1 = rec.get("box_context", rec["box"])  # the final box, as on the overlay
            assert np.allclose(c, [(x0 + x1) / 2, (y0 + y1) / 2], atol=1e-2)
            assert np.allclose(h, [(x1 - x0) / 2, (y1 - y0) / 2], atol=1e-2)
            assert lab.startswith(f"{rec['category']} {rec['score']:.2f}")
        # the fused grid image is the PNG the pipeline wrote
        grid = read_image(out / "frames" / f"{name}_grid.png", "grey")
        assert bytes(ent["/grid/fused"][k]["Image:buffer"][0]) == grid.tobytes()
        tracks = json.loads((out / "tracks" / f"{name}.json").read_text())["tracks"]
        pts = ent["/world/tracks"][k]
        logged = dict(zip(pts["Points3D:labels"] or [], pts["Points3D:positions"] or []))
        assert sorted(logged) == sorted(f"#{t['id']} {t['category']}" for t in tracks)
        for t in tracks:
            assert np.allclose(logged[f"#{t['id']} {t['category']}"][:2], t["position"], atol=1e-3)
        n_tracks += len(tracks)
    assert n_tracks > 0 and summary["tracks"] > 0  # tracks exist on this sequence: the comparison above is real


def test_indoor_recording_matches_outputs(indoor):
    seq, out, ent = indoor
    summary = json.loads((out / "summary.json").read_text())
    n = summary["frames"]
    assert n == INDOOR_FRAMES
    for e in ("/world/camera", "/world/camera/image/depth", "/world/camera/image/detections"):
        assert [r["frame"] for r in ent[e]] == list(range(n)), e
    frames = read_tum_rgbd(seq).frames[:n]
    cams = ent["/world/camera"]
    assert [r["time"] for r in cams] == [round(f.timestamp * 1e9) for f in frames]
    dup = ExtractionConfig().duplicate_iou
    for f, cam, det in zip(frames, cams, ent["/world/camera/image/detections"]):
        assert np.allclose(cam["Transform3D:translation"][0], f.T_world_cam[:3, 3], atol=1e-5)
        assert np.allclose(np.reshape(cam["Transform3D:mat3x3"][0], (3, 3), order="F"), f.T_world_cam[:3, :3],
                           atol=1e-5)
        dets = read_detections(seq / "detections" / f"{f.rgb_path.stem}.json")
        assert len(det["Boxes2D:centers"]) == len(suppress_duplicates(dets, dup))
    pin = [r for r in ent["/world/camera/image"] if r.get("Pinhole:image_from_camera")]
    assert len(pin) == 1
    intr = read_tum_rgbd(seq).intrinsics
    assert np.allclose(np.reshape(pin[0]["Pinhole:image_from_camera"][0], (3, 3), order="F"), intr.K)

    graph = SceneGraph.load(out / "graph.json")
    assert len(graph.objects) > 0 and len(graph.relations) > 0
    boxes, = ent["/world/objects"]
    assert boxes["frame"] == n - 1  # the final graph, at the last frame
    assert len(boxes["Boxes3D:centers"]) == len(graph.objects)
    objs = list(graph.objects.values())
    assert np.allclose(boxes["Boxes3D:centers"], [o.box.center for o in objs], atol=1e-4)
    assert np.allclose(np.array(boxes["Boxes3D:half_sizes"]) * 2, [o.box.size for o in objs], atol=1e-4)
    assert boxes["Boxes3D:labels"] == [f"{o.id} {o.category}" for o in objs]
    nodes, = ent["/graph"]
    assert sorted(nodes["GraphNodes:node_ids"]) == sorted(list(graph.objects) + list(graph.rooms))
    members = sum(o.room in graph.rooms for o in objs)
    assert len(nodes["GraphEdges:edges"]) == len(graph.relations) + members
    rel, = ent["/world/graph/relations"]
    assert len(rel["LineStrips3D:strips"]) == len(graph.relations)
    octo, = ent["/world/octomap"]
    assert len(octo["Points3D:positions"]) == summary["octomap"]["occupied_voxels"] > 0


def test_missing_rerun_sdk_exits_2(street, tmp_path, monkeypatch, capsys):
    seq = street[0]
    monkeypatch.setitem(sys.modules, "rerun", None)  # import rerun now raises ImportError
    with pytest.raises(ImportError, match=r"pip install 'holoscene\[rerun\]'"):
        RerunLog(tmp_path / "x.rrd")
    rc = main(["adas", str(seq), "--out", str(tmp_path / "o"), "--rerun", str(tmp_path / "x.rrd"), "--no-progress"])
    assert rc == 2
    assert "pip install 'holoscene[rerun]'" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_bad_layout(tmp_path):
    with pytest.raises(ValueError, match="layout"):
        RerunLog(tmp_path / "x.rrd", layout="stereo")


def test_bad_rerun_path(street, tmp_path, capsys):
    seq = street[0]
    (tmp_path / "dir.rrd").mkdir()
    for bad in (tmp_path / "missing" / "x.rrd", tmp_path / "x.txt", tmp_path / "dir.rrd"):
        assert main(["adas", str(seq), "--out", str(tmp_path / "o"), "--rerun", str(bad), "--no-progress"]) == 2
        assert "--rerun" in capsys.readouterr().err
