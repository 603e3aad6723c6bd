"""Indoor pipeline (issue 12) on a tiny simulated sequence: graph against GT, OctoMap against GT boxes, queries,
all-or-nothing output and clear errors."""
from __future__ import annotations

import json

import numpy as np
import pytest

from holoscene.cli import main
from holoscene.grid.octomap3d import OctoMap3D
from holoscene.pipelines.eval_scenegraph import observed_objects, restrict_graph
from holoscene.pipelines.indoor import IndoorConfig, example_queries, run_indoor
from holoscene.scenegraph.evaluate import evaluate_graph
from holoscene.scenegraph.model import SceneGraph
from holoscene.sim.indoor import generate_indoor

FRAMES = 16


@pytest.fixture(scope="module")
def seq(tmp_path_factory):
    out = tmp_path_factory.mktemp("indoor") / "seq"
    generate_indoor(out, ["office"], FRAMES, seed=17, progress=False)
    return out


@pytest.fixture(scope="module")
def run(seq, tmp_path_factory):
    out = tmp_path_factory.mktemp("indoor_out") / "out"
    assert main(["indoor", str(seq), "--out", str(out), "--no-progress"]) == 0
    return out


def test_outputs_and_graph_against_gt(seq, run):
    names = {p.name for p in run.iterdir()}
    assert {"graph.json", "scene.bt", "rooms.json", "queries.json", "summary.json", "indoor_config.yaml"} <= names
    graph = SceneGraph.load(run / "graph.json")
    gt = SceneGraph.load(seq / "gt_graph.json")
    summary = json.loads((run / "summary.json").read_text())
    assert summary["frames"] == FRAMES
    assert set(summary["timing_s"]) >= {"scenegraph", "octomap", "rooms", "queries"}
    seen = observed_objects(seq, [p.stem for p in sorted((seq / "rgb").glob("*.png"))])
    m = evaluate_graph(graph, restrict_graph(gt, seen))["object"]
    assert m["precision"] >= 0.6 and m["recall"] >= 0.5, m
    rooms = json.loads((run / "rooms.json").read_text())
    assert sum(r["objects"] for r in rooms) == len(graph.objects)
    assert {r["scene_type"] for r in rooms if r["id"]} == {r.scene_type for r in graph.rooms.values()}
    for r in rooms:
        assert sum(r["categories"].values()) == r["objects"]


def test_octomap_occupied_at_gt_objects(seq, run):
    octo = OctoMap3D.load(run / "scene.bt")
    occ = octo.occupied_centers()
    summary = json.loads((run / "summary.json").read_text())
    assert len(occ) == summary["octomap"]["occupied_voxels"] > 0
    gt = SceneGraph.load(seq / "gt_graph.json")
    seen = observed_objects(seq, [p.stem for p in sorted((seq / "rgb").glob("*.png"))])
    pad = 2 * octo.resolution
    hits = []
    for oid in seen:
        b = gt.objects[oid].box
        c, h = np.asarray(b.center), np.asarray(b.size) / 2 + pad
        # boxes are upright (yaw about z): compare in the box frame
        d = occ - c
        cy, sy = np.cos(-b.yaw), np.sin(-b.yaw)
        local = np.stack([cy * d[:, 0] - sy * d[:, 1], sy * d[:, 0] + cy * d[:, 1], d[:, 2]], axis=1)
        hits.append(bool(np.any(np.all(np.abs(local) <= h, axis=1))))
    assert np.mean(hits) >= 0.8, hits
    # the octomap is no solid blob: the space between the camera positions and the objects is mostly free
    cams = np.loadtxt(seq / "groundtruth.txt", usecols=(1, 2, 3))
    assert octo.is_free(cams).mean() >= 0.8


def test_queries_answered(seq, run):
    answers = json.loads((run / "queries.json").read_text())
    graph = SceneGraph.load(run / "graph.json")
    assert [a["query"] for a in answers] == example_queries(graph)
    assert len(answers) >= 2 and all(a["found"] for a in answers), answers


def test_given_queries_and_unknown_word(seq, tmp_path):
    res = run_indoor(seq, None, IndoorConfig().updated({"scenegraph.max_frames": 4}),
                     queries=["the desk in the office", "the flux capacitor"], progress=False)
    assert res.out_dir is None and res.summary["frames"] == 4
    desk, unknown = res.queries
    gt_desks = [o for o in res.graph.objects.values() if o.category == "desk"]
    assert desk["found"] == bool(gt_desks)
    assert not unknown["found"] and "flux" in unknown["error"]


def test_bad_input(seq, tmp_path, capsys):
    assert main(["indoor", str(tmp_path / "missing"), "--out", str(tmp_path / "o")]) == 2
    assert "missing" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
    with pytest.raises(OSError, match="detections"):
        run_indoor(seq, tmp_path / "o2", detections_dir=tmp_path / "nodets", progress=False)
    assert not (tmp_path / "o2").exists()
    with pytest.raises(ValueError, match="--query"):
        run_indoor(seq, tmp_path / "o3", queries=[""], progress=False)
    with pytest.raises(ValueError, match="pixel_step"):
        IndoorConfig().updated({"pixel_step": 0}).validate()


def test_tags_name_the_right_objects(seq, tmp_path):
    """--tags: the real detector's tag ids end on the graph objects that carry those tags in the GT."""
    from holoscene.scenegraph.evaluate import match_objects

    out = tmp_path / "tags"
    assert main(["indoor", str(seq), "--out", str(out), "--tags", "--no-progress"]) == 0
    graph = SceneGraph.load(out / "graph.json")
    gt = SceneGraph.load(seq / "gt_graph.json")
    tag_object = {t["tag_id"]: t["object_id"] for t in json.loads((seq / "gt" / "apriltags.json").read_text())}
    m = match_objects(graph, gt)
    tagged = [(o.id, t) for o in graph.objects.values() for t in o.attributes.get("apriltags", [])]
    assert json.loads((out / "summary.json").read_text())["apriltag_detections"] > 0
    assert tagged
    right = [m.get(oid) == tag_object[t] for oid, t in tagged]
    assert np.mean(right) >= 0.75, (tagged, m)


def test_tags_alone_without_detections(seq, tmp_path):
    """A sequence without detections (e.g. a converted bag) runs on AprilTags alone; without --tags it errors."""
    import shutil

    bare = tmp_path / "bare"
    shutil.copytree(seq, bare, ignore=shutil.ignore_patterns("detections"))
    with pytest.raises(OSError, match="--tags"):
        run_indoor(bare, tmp_path / "none", progress=False)
    cfg = IndoorConfig().updated({"tags": True, "scenegraph.max_frames": 8})
    res = run_indoor(bare, tmp_path / "out", cfg, progress=False)
    assert res.summary["apriltag_detections"] > 0
    assert res.graph.objects and all(o.attributes.get("apriltags") for o in res.graph.objects.values())


def test_bag_input_equals_the_tum_run(seq, run, tmp_path):
    """`holoscene indoor BAG --detections DIR` (ROS 2 bag written from the TUM folder) gives the same graph."""
    pytest.importorskip("rosbags", reason="ROS bag support needs rosbags (pip install 'holoscene[ros]')")
    from holoscene.io.rosbag import BagWriter
    from holoscene.io.tum_rgbd import read_tum_rgbd

    tum = read_tum_rgbd(seq)
    intr = tum.intrinsics
    bag = tmp_path / "b"
    with BagWriter(bag, "ros2") as w:
        w.camera_info("/camera/color/camera_info", tum.frames[0].timestamp, intr.K, intr.width, intr.height)
        for i, f in enumerate(tum.frames):
            w.image("/camera/color/image_raw", f.timestamp, tum.rgb(i), "rgb8", "camera_color_optical_frame")
            d = tum.depth(i)
            w.image("/camera/depth/image_raw", f.depth_timestamp, np.where(np.isnan(d), 0.0, d).astype(np.float32),
                    "32FC1", "camera_color_optical_frame")
            w.pose("/camera/pose", f.timestamp, f.T_world_cam)
    out = tmp_path / "out"
    assert main(["indoor", str(bag), "--detections", str(seq / "detections"), "--out", str(out),
                 "--no-progress"]) == 0
    a, b = (json.loads((d / "graph.json").read_text()) for d in (run, out))
    assert len(a["objects"]) > 0
    for key in ("objects", "relations", "rooms"):
        assert a[key] == b[key], key
    assert json.loads((out / "queries.json").read_text()) == json.loads((run / "queries.json").read_text())
