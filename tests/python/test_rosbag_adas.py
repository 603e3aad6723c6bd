"""holoscene adas BAG: a bag written from a simulated street sequence gives the folder run's detections, grids and
tracks (scene regions from the learned classifier in both); regions fall back to the classifier without labels;
topic choice and missing calibration are clear errors."""
import json
import math

import numpy as np
import pytest

pytest.importorskip("rosbags", reason="ROS bag support needs rosbags (pip install 'holoscene[ros]')")

from holoscene.cli import main  # noqa: E402
from holoscene.io.rosbag import BagError, BagWriter  # noqa: E402
from holoscene.io.rosbag.street import StreetBag, write_street_bag  # noqa: E402
from holoscene.io.street import StreetFolder  # noqa: E402
from holoscene.pipelines.adas import AdasConfig, run_adas  # noqa: E402
from holoscene.sim.street import StreetConfig, generate_street  # noqa: E402

SEED = 311  # not a development seed
FOV = 3240 / 1024  # see street()


@pytest.fixture(scope="module")
def street(tmp_path_factory):
    """A simulated street whose laser log states a field of view both formats hold exactly: a LaserScan keeps its
    angles as float32 angle_min + k * increment, CARMEN as linspace(-fov/2, fov/2); over 181.3 deg (the step
    9/1024 rad is exact in float32) the two agree to the bit, so the runs can be compared cell for cell (over
    180 deg a beam along a cell border falls on the other side in one format)."""
    d = tmp_path_factory.mktemp("street") / "seq"
    cfg = StreetConfig(frames=4, seed=SEED).updated({"camera.width": 320, "camera.height": 180})
    generate_street(d, cfg, progress=False)
    log = d / "laser.carmen.log"
    lines = [ln for ln in log.read_text().splitlines() if "laser_front_laser_resolution" not in ln]
    lines = [f"PARAM laser_front_laser_fov {math.degrees(FOV)!r} holoscene-sim 0"
             if ln.startswith("PARAM laser_front_laser_fov") else ln for ln in lines]
    log.write_text("\n".join(lines) + "\n")
    return d


def _run(src, out, **cfg):
    return run_adas(src, out, AdasConfig(region_source="learned", **cfg), progress=False)


@pytest.fixture(scope="module")
def folder_run(street, tmp_path_factory):
    out = tmp_path_factory.mktemp("adas_folder")
    return out, _run(street, out)


@pytest.mark.parametrize("fmt,compressed", [("ros2", True), ("ros1", False)])
def test_adas_from_a_bag_equals_the_folder_run(tmp_path, street, folder_run, fmt, compressed):
    bag = tmp_path / ("s.bag" if fmt == "ros1" else "s")
    write_street_bag(street, bag, fmt, compressed)
    out_f, s_f = folder_run
    out_b = tmp_path / "out"
    s_b = _run(bag, out_b)
    assert s_b["frames"] == s_f["frames"] == 4 and s_b["detections"] == s_f["detections"] > 0
    assert s_b["region_source"] == s_f["region_source"] == "learned"
    files = sorted(p.relative_to(out_f) for p in out_f.glob("*/*") if p.suffix in (".json", ".png"))
    assert len(files) == 4 * 4  # frames/ json, grid, overlay + tracks/ json
    for rel in files:
        if rel.parts[0] == "tracks":  # world-frame tracks carry the laser ICP ego pose: a bag's float32 ranges
            _assert_json_close(out_b / rel, out_f / rel)  # move it by ~1e-9 m, enough to flip a 6th decimal
        else:
            assert (out_b / rel).read_bytes() == (out_f / rel).read_bytes(), rel
    recs = [r for k in range(4) for r in json.loads((out_b / "frames" / f"{k:06d}.json").read_text())]
    assert {"regions"} <= {r.get("source") for r in recs}  # the learned classifier's regions are in
    assert s_f["metrics"]["grid"]["decided"] > 0 and s_b["metrics"] == {}  # no ground truth in a bag


def _assert_json_close(a, b, atol=5e-6):
    """Same JSON structure, same strings and integers, floats within atol."""
    def walk(x, y, at):
        assert type(x) is type(y), at
        if isinstance(x, dict):
            assert x.keys() == y.keys(), at
            for k in x:
                walk(x[k], y[k], f"{at}.{k}")
        elif isinstance(x, list):
            assert len(x) == len(y), at
            for k, (u, v) in enumerate(zip(x, y)):
                walk(u, v, f"{at}[{k}]")
        elif isinstance(x, float):
            assert abs(x - y) <= atol, (at, x, y)
        else:
            assert x == y, at
    walk(json.loads(a.read_text()), json.loads(b.read_text()), a.name)


def test_bag_reader_matches_the_folder(tmp_path, street):
    bag = tmp_path / "m"
    write_street_bag(street, bag, "mcap", True)
    f, b = StreetFolder(street), StreetBag(bag)
    assert b.calibration == pytest.approx(f.calibration) and b.image_size == f.image_size
    assert np.allclose(b.T_base_cam, f.T_base_cam, atol=1e-12)  # the camera mounting from tf
    assert b.laser.mounting_from_tf and b.laser.mounting == pytest.approx((f.laser.laser_offset, 0.0, 0.0))
    assert len(b) == len(f) == 4
    for a, c in zip(f.frames(), b.frames()):
        assert (a.name, a.timestamp) == (c.name, c.timestamp)
        assert np.array_equal(a.left, c.left) and np.array_equal(a.right, c.right)
    assert [x.name for x in b.frames(2)] == ["000000", "000001"]


def test_regions_fall_back_to_the_classifier_without_labels(tmp_path, street):
    bag = tmp_path / "b"
    write_street_bag(street, bag, "ros2", True, max_frames=1)
    assert run_adas(bag, tmp_path / "o1", AdasConfig(max_frames=1), progress=False)["region_source"] == "learned"
    assert run_adas(street, tmp_path / "o2", AdasConfig(max_frames=1), progress=False)["region_source"] == "labels"
    with pytest.raises(ValueError, match="region_source: 'labels' needs the simulator's labels/"):
        run_adas(bag, tmp_path / "o3", AdasConfig(max_frames=1, region_source="labels"), progress=False)


def _partial_bag(path, street, scans=("/scan",), tf=True, camera_info=True):
    """One stereo frame and its scan(s), from the street folder, with parts left out."""
    f = StreetFolder(street)
    K, (W, H) = f.K, f.image_size
    s = f.laser.scans[0]
    with BagWriter(path, "ros2") as w:
        if tf:
            w.static_tf(0.0, "base_link", "camera_left", f.T_base_cam)
        if camera_info:
            P = np.hstack([K, [[-f.calibration["focal"] * f.calibration["baseline"]], [0.0], [0.0]]])
            w.camera_info("/right/camera_info", 0.0, K, W, H, P=P)
        for side, topic in (("image_2", "/left/image"), ("image_3", "/right/image")):
            w.compressed_image(topic, 0.0, (street / side / "000000.png").read_bytes(), frame_id="camera_left")
        for topic in scans:
            w.laser_scan(topic, 0.0, s.ranges.astype(np.float32), -FOV / 2, FOV / 360, 0.0, 50.0)
    return path


def test_topic_choice_and_bad_bags(tmp_path, street, capsys):
    bag = _partial_bag(tmp_path / "two_scans", street, scans=("/scan_front", "/scan_rear"))
    with pytest.raises(BagError, match=r"2 topics could be laser scans: /scan_front, /scan_rear; choose one with "
                                       r"--scan-topic TOPIC"):
        StreetBag(bag)
    assert main(["adas", str(bag), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    assert "--scan-topic" in capsys.readouterr().err
    assert main(["adas", str(bag), "--out", str(tmp_path / "o"), "--scan-topic", "/scan_rear", "--no-progress",
                 "--region-source", "learned"]) == 0
    assert json.loads((tmp_path / "o" / "summary.json").read_text())["frames"] == 1
    with pytest.raises(BagError, match="no CameraInfo topic for the right camera"):
        StreetBag(_partial_bag(tmp_path / "no_info", street, camera_info=False))
    no_tf = _partial_bag(tmp_path / "no_tf", street, tf=False)
    with pytest.raises(ValueError, match="tracking needs it"):
        run_adas(no_tf, tmp_path / "o4", AdasConfig(), progress=False)
    assert run_adas(no_tf, tmp_path / "o5", AdasConfig(track=False), progress=False)["frames"] == 1
    assert main(["adas", str(street), "--out", str(tmp_path / "o6"), "--scan-topic", "/scan"]) == 2  # folder: no topics
    assert "apply to bags only" in capsys.readouterr().err


def test_corrupt_label_file_is_an_error_naming_it(tmp_path, street):
    import shutil

    d = tmp_path / "seq"
    shutil.copytree(street, d)
    first = next(iter(StreetFolder(d).frames(1)))
    assert first.labels == json.loads((d / "labels" / "000000.json").read_text())  # good input: unchanged
    (d / "labels" / "000001.json").write_text("{truncated")
    with pytest.raises(ValueError, match=r"labels.*000001\.json.*not valid JSON"):
        list(StreetFolder(d).frames())
