"""holoscene scenegraph end to end on simulated sequences: one frame without poses, bad input, JSON round trip,
networkx export, the ablation against the GT graph, RGB-D odometry against the GT trajectory."""
import json
import logging
import shutil
import subprocess
import sys

import cv2
import numpy as np
import pytest

from holoscene.io.tum_rgbd import matrix_to_tum, read_tum_rgbd
from holoscene.pipelines.eval_scenegraph import ate_rmse, run_eval_scenegraph
from holoscene.pipelines.scenegraph_indoor import SceneGraphConfig, run_scenegraph
from holoscene.scenegraph import SceneGraph
from holoscene.sim.indoor import generate_indoor


@pytest.fixture(scope="module")
def seq(tmp_path_factory):
    out = tmp_path_factory.mktemp("sg_seq")
    generate_indoor(out, ["office"], 40, seed=21, progress=False)
    return out


def one_frame_copy(seq, dst, index=10):
    """Frame ``index`` of ``seq`` as a sequence of its own, without groundtruth.txt."""
    s = read_tum_rgbd(seq)
    f = s.frames[index]
    (dst / "rgb").mkdir(parents=True)
    (dst / "depth").mkdir()
    (dst / "detections").mkdir()
    shutil.copy(f.rgb_path, dst / "rgb" / f.rgb_path.name)
    shutil.copy(f.depth_path, dst / "depth" / f.depth_path.name)
    shutil.copy(seq / "intrinsics.json", dst / "intrinsics.json")
    shutil.copy(seq / "detections" / f"{f.rgb_path.stem}.json", dst / "detections")
    (dst / "rgb.txt").write_text(f"{f.rgb_path.stem} rgb/{f.rgb_path.name}\n")
    (dst / "depth.txt").write_text(f"{f.rgb_path.stem} depth/{f.depth_path.name}\n")
    return f


def test_one_frame_without_groundtruth(seq, tmp_path):
    one = tmp_path / "one"
    f = one_frame_copy(seq, one)
    out = tmp_path / "g.json"
    r = subprocess.run([sys.executable, "-m", "holoscene", "scenegraph", str(one), "--out", str(out), "--no-progress"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "ms per frame" in r.stdout
    g = SceneGraph.load(out)
    assert (tmp_path / "g.config.yaml").is_file()
    assert g.attributes["poses"] == "rgbd_odometry" and len(g.objects) >= 2
    # Gravity from the depth: world z is up with the floor at 0, so every object's height is the one the same
    # frame gives with its ground-truth pose (the GT world has its floor at z = 0 too).
    with_gt = tmp_path / "with_gt"
    shutil.copytree(one, with_gt)
    (with_gt / "groundtruth.txt").write_text(
        f"{f.rgb_path.stem} " + " ".join(f"{v:.9f}" for v in matrix_to_tum(f.T_world_cam)) + "\n")
    ref = run_scenegraph(with_gt, SceneGraphConfig(), progress=False).graphs["full"]
    assert ref.attributes["poses"] == "groundtruth"
    tops = sorted((o.category, round(o.box.top, 2)) for o in g.objects.values())
    ref_tops = sorted((o.category, round(o.box.top, 2)) for o in ref.objects.values())
    assert [c for c, _ in tops] == [c for c, _ in ref_tops]
    np.testing.assert_allclose([t for _, t in tops], [t for _, t in ref_tops], atol=0.05)
    # Support relations point from an object to one that is lower (z up).
    for r in g.relations:
        if r.type == "support":
            assert g.objects[r.source].box.center[2] > g.objects[r.target].box.center[2]


def test_bad_input_is_skipped_and_counted(seq, tmp_path, caplog):
    bad = tmp_path / "bad"
    shutil.copytree(seq, bad)
    s = read_tum_rgbd(bad)
    # A frame whose RGB image is missing, one whose depth is half size, detections of no frame, a box on nothing.
    s.frames[3].rgb_path.unlink()
    d = cv2.imread(str(s.frames[5].depth_path), cv2.IMREAD_UNCHANGED)
    cv2.imwrite(str(s.frames[5].depth_path), d[::2, ::2])
    (bad / "detections" / "123.000000.json").write_text("[]")
    det7 = bad / "detections" / f"{s.frames[7].rgb_path.stem}.json"
    dets = json.loads(det7.read_text())
    raw = cv2.imread(str(s.frames[7].depth_path), cv2.IMREAD_UNCHANGED)
    raw[0:40, 0:40] = 0
    cv2.imwrite(str(s.frames[7].depth_path), raw)
    dets.append({"category": "cup", "score": 0.9, "box": [0, 0, 40, 40]})
    det7.write_text(json.dumps(dets))
    with caplog.at_level(logging.WARNING, logger="holoscene.scenegraph"):
        res = run_scenegraph(bad, SceneGraphConfig(max_frames=10), progress=False)
    assert res.frames == 8
    assert res.skipped["unreadable_frame"] == 1 and res.skipped["size_mismatch"] == 1
    assert res.skipped["detections_of_no_frame"] == 1 and res.skipped["box_without_depth"] >= 1
    assert any("no usable depth" in m for m in caplog.messages)


def test_json_round_trip_and_networkx(seq, tmp_path):
    res = run_scenegraph(seq, SceneGraphConfig(max_frames=20), progress=False)
    g = res.graphs["full"]
    assert g.rooms and g.objects and g.relations
    g.save(tmp_path / "g.json")
    back = SceneGraph.load(tmp_path / "g.json")
    assert back == g
    nx = pytest.importorskip("networkx")
    G = g.to_networkx()
    assert isinstance(G, nx.MultiDiGraph)
    assert G.number_of_nodes() == len(g.rooms) + len(g.objects)
    assert G.number_of_edges() == len(g.relations)
    some = next(iter(g.objects.values()))
    assert G.nodes[some.id]["category"] == some.category and G.nodes[some.id]["room"] == some.room


def test_ablation_against_gt_graph(seq, tmp_path):
    m = run_eval_scenegraph(seq, tmp_path / "m.json", progress=False)
    on_disk = json.loads((tmp_path / "m.json").read_text())
    assert set(on_disk) >= {"base", "base_map", "full", "ms_per_frame", "rooms"}
    assert m["rooms"]["gt"] == 1 and all(m["rooms"][v] >= 1 for v in ("base", "base_map", "full"))
    for v in ("base", "base_map", "full"):
        assert set(m[v]["object"]) >= {"precision", "recall", "f1"} and set(m[v]["relation"]) >= {"f1"}
    # The simulated detector's false positives and duplicates survive extraction alone; KGF + MAP remove them.
    assert m["full"]["object"]["precision"] > m["base"]["object"]["precision"] + 0.3
    assert m["full"]["object"]["f1"] > m["base"]["object"]["f1"]
    assert m["full"]["relation"]["f1"] > m["base"]["relation"]["f1"]


def test_rgbd_odometry_against_the_gt_trajectory(seq):
    from holoscene.rgbd import RgbdOdometry, odometry_available

    if not odometry_available():
        pytest.skip("built without OpenCV's rgbd module")
    s = read_tum_rgbd(seq)
    odo = RgbdOdometry(s.intrinsics.K)
    T0 = s.frames[0].T_world_cam
    est = np.array([(T0 @ odo.track(s.rgb(i), s.depth(i)))[:3, 3] for i in range(20)])
    gt = np.array([s.frames[i].T_world_cam[:3, 3] for i in range(20)])
    path = float(np.linalg.norm(np.diff(gt, axis=0), axis=1).sum())
    assert path > 0.3
    assert ate_rmse(est, gt) < 0.05 * path
    # A constant-position guess is far worse: the odometry really tracks.
    assert ate_rmse(np.repeat(est[:1], 20, axis=0), gt) > 3 * ate_rmse(est, gt)
