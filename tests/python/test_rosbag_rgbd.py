"""RGB-D bags: the frames read from a bag written from a `holoscene sim indoor` TUM folder equal the TUM
reader's frames; holoscene convert BAG --to tum gives the folder back; topic choice and bad messages."""
import json

import numpy as np
import pytest

pytest.importorskip("rosbags", reason="ROS bag support needs rosbags (pip install 'holoscene[ros]')")

from holoscene.cli import main  # noqa: E402
from holoscene.io.rosbag import BagError, BagWriter  # noqa: E402
from holoscene.io.rosbag.rgbd import open_rgbd, read_rgbd_bag  # noqa: E402
from holoscene.io.tum_rgbd import read_tum_rgbd  # noqa: E402


@pytest.fixture(scope="module")
def tum(tmp_path_factory):
    d = tmp_path_factory.mktemp("indoor")
    assert main(["sim", "indoor", "--out", str(d / "seq"), "--frames", "5", "--seed", "7", "--no-progress"]) == 0
    return read_tum_rgbd(d / "seq")


def _write_bag(path, seq, fmt="ros2", depth_enc="32FC1", colour_enc="rgb8", extra=None, skip_pose=()):
    intr = seq.intrinsics
    with BagWriter(path, fmt) as w:
        w.camera_info("/camera/color/camera_info", seq.frames[0].timestamp, intr.K, intr.width, intr.height)
        for i, f in enumerate(seq.frames):
            rgb = seq.rgb(i)
            w.image("/camera/color/image_raw", f.timestamp, rgb if colour_enc == "rgb8" else rgb[:, :, ::-1],
                    colour_enc, "camera_color_optical_frame")
            d = seq.depth(i)
            if depth_enc == "32FC1":
                px = np.where(np.isnan(d), 0.0, d).astype(np.float32)
            else:
                px = np.where(np.isnan(d), 0, np.rint(d * 1000.0)).astype(np.uint16)
            w.image("/camera/depth/image_raw", f.depth_timestamp, px, depth_enc, "camera_color_optical_frame")
            if i not in skip_pose:
                w.pose("/camera/pose", f.timestamp, f.T_world_cam)
            if extra:
                extra(w, f, rgb)
    return path


@pytest.mark.parametrize("fmt,colour", [("ros1", "rgb8"), ("ros2", "bgr8"), ("mcap", "rgb8")])
def test_bag_frames_equal_the_tum_frames(tmp_path, tum, fmt, colour):
    bag = _write_bag(tmp_path / ("b.bag" if fmt == "ros1" else "b"), tum, fmt, colour_enc=colour)
    seq = open_rgbd(bag)
    assert len(seq) == len(tum) == 5
    assert seq.intrinsics.to_dict() == tum.intrinsics.to_dict()
    assert seq.topics.rgb == "/camera/color/image_raw" and seq.topics.depth == "/camera/depth/image_raw"
    for i, (a, b) in enumerate(zip(seq.frames, tum.frames)):
        assert a.timestamp == b.timestamp and a.depth_timestamp == b.depth_timestamp
        assert np.array_equal(seq.rgb(i), tum.rgb(i))
        assert np.array_equal(seq.depth(i), tum.depth(i), equal_nan=True)
        assert np.allclose(a.T_world_cam, b.T_world_cam, atol=1e-12)


def test_16uc1_depth_in_millimetres(tmp_path, tum):
    bag = _write_bag(tmp_path / "mm", tum, depth_enc="16UC1")
    seq = read_rgbd_bag(bag)
    d, ref = seq.depth(2), tum.depth(2)
    assert np.array_equal(np.isnan(d), np.isnan(ref))
    ok = ~np.isnan(ref)
    assert np.abs(d[ok] - ref[ok]).max() <= 0.0005 + 1e-6  # rounded to whole millimetres


def test_convert_to_tum_round_trip(tmp_path, tum):
    bag = _write_bag(tmp_path / "b.mcap.d", tum, "mcap")
    out = tmp_path / "tum_out"
    assert main(["convert", str(bag), "--to", "tum", str(out), "--no-progress"]) == 0
    back = read_tum_rgbd(out)
    assert [f.timestamp for f in back.frames] == [f.timestamp for f in tum.frames]
    assert [f.rgb_path.name for f in back.frames] == [f.rgb_path.name for f in tum.frames]  # detections keys
    for i in range(len(tum)):
        assert np.array_equal(back.rgb(i), tum.rgb(i))
        assert np.array_equal(back.depth(i), tum.depth(i), equal_nan=True)
        assert np.allclose(back.frames[i].T_world_cam, tum.frames[i].T_world_cam, atol=1e-8)
    # a frame without a pose: the folder is written without groundtruth.txt
    bag2 = _write_bag(tmp_path / "b2", tum, skip_pose=(4,))
    assert main(["convert", str(bag2), "--to", "tum", str(tmp_path / "o2"), "--no-progress"]) == 0
    assert not (tmp_path / "o2" / "groundtruth.txt").exists() and len(read_tum_rgbd(tmp_path / "o2")) == 5


def test_topic_choice(tmp_path, tum):
    def second_colour(w, f, rgb):
        w.image("/camera/ir/image_raw", f.timestamp, rgb[:, :, 0], "mono8")

    bag = _write_bag(tmp_path / "two", tum, extra=second_colour)
    with pytest.raises(BagError, match=r"2 topics could be the colour images: /camera/color/image_raw, "
                                       r"/camera/ir/image_raw; choose one with --rgb-topic"):
        read_rgbd_bag(bag)
    seq = read_rgbd_bag(bag, rgb_topic="/camera/color/image_raw")
    assert len(seq) == 5 and seq.topics.camera_info == "/camera/color/camera_info"
    assert main(["convert", str(bag), "--to", "tum", str(tmp_path / "o"), "--no-progress"]) == 2


def test_bad_messages_name_the_topic(tmp_path, tum):
    def bad_depth(w, f, rgb):
        w.image("/camera/aligned_depth/image_raw", f.timestamp, np.zeros((10, 10), np.uint16), "16UC1")

    bag = _write_bag(tmp_path / "bad", tum, extra=bad_depth)
    with pytest.raises(BagError, match="/camera/aligned_depth/image_raw: depth at .* is 10x10"):
        read_rgbd_bag(bag, depth_topic="/camera/aligned_depth/image_raw")
    weird = tmp_path / "weird"
    with BagWriter(weird, "ros2") as w:
        w.camera_info("/ci", 1.0, np.eye(3) * [[500], [500], [1]], 4, 4)
        w.image("/rgb", 1.0, np.zeros((4, 4, 2), np.uint8), "yuv422")
        w.image("/depth", 1.0, np.zeros((4, 4), np.float32), "32FC1")
    with pytest.raises(BagError, match=r"topic /rgb: image encoding 'yuv422' is not supported"):
        read_rgbd_bag(weird, rgb_topic="/rgb")
    short = tmp_path / "short"
    with BagWriter(short, "ros2") as w:
        w.camera_info("/ci", 1.0, np.eye(3) * [[500], [500], [1]], 4, 4)
        T = w.T["sensor_msgs/msg/Image"]
        w.write("/rgb", T(header=w.header(1.0, "c"), height=4, width=4, encoding="rgb8", is_bigendian=0, step=12,
                          data=np.zeros(20, np.uint8)), 1.0)
        w.image("/depth", 1.0, np.zeros((4, 4), np.float32), "32FC1")
    with pytest.raises(BagError, match=r"topic /rgb: rgb8 image of 4x4 with step 12 needs 48 bytes .* got 20"):
        read_rgbd_bag(short)


def test_rgbd_pipeline_on_the_converted_bag_equals_the_tum_run(tmp_path, tum):
    """An RGB-D pipeline (AprilTag detection, `holoscene tags`) run on the bag gives the detections it gives on
    the original TUM folder, frame for frame; so does `convert BAG --to tum` of it."""
    bag = _write_bag(tmp_path / "b", tum, "ros2")
    conv = tmp_path / "conv"
    assert main(["convert", str(bag), "--to", "tum", str(conv), "--no-progress"]) == 0
    assert main(["tags", str(tum.directory), "--out", str(tmp_path / "t_tum")]) == 0
    assert main(["tags", str(bag), "--out", str(tmp_path / "t_bag")]) == 0  # converted to b.tum on the way
    a = sorted((tmp_path / "t_tum" / "tags").glob("[0-9]*.json"))
    b = sorted((tmp_path / "t_bag" / "tags").glob("[0-9]*.json"))
    assert [p.name for p in a] == [p.name for p in b] and len(a) == len(tum)
    assert main(["tags", str(conv), "--out", str(tmp_path / "t_conv")]) == 0
    c = sorted((tmp_path / "t_conv" / "tags").glob("[0-9]*.json"))
    assert [p.read_text() for p in c] == [p.read_text() for p in b]
    def dets(p):  # object_id comes from the simulator's gt/apriltags.json, which a bag does not carry
        return [{k: v for k, v in d.items() if k != "object_id"} for d in json.loads(p.read_text())]

    assert [dets(p) for p in a] == [dets(p) for p in b]
    assert sum(len(dets(p)) for p in a) > 0  # tags were found: the comparison is not empty


def test_tum_folder_hook(tmp_path, tum):
    from holoscene.io.rosbag.rgbd import tum_folder

    assert tum_folder(tum.directory) == tum.directory  # a folder is used as it is
    bag = _write_bag(tmp_path / "b", tum, "ros2")
    folder = tum_folder(bag)
    assert folder == tmp_path / "b.tum" and len(read_tum_rgbd(folder)) == len(tum)
    stamp = (folder / "intrinsics.json").stat().st_mtime_ns
    assert tum_folder(bag) == folder and (folder / "intrinsics.json").stat().st_mtime_ns == stamp  # reused


def test_scenegraph_from_a_bag_equals_the_tum_run(tmp_path, tum):
    """`holoscene scenegraph BAG` (32FC1 depth, poses from the pose topic, detections keyed by the colour stamp)
    builds the same global graph as the run on the TUM folder the bag was written from."""
    bag = _write_bag(tmp_path / "b", tum, "ros2")
    det = str(tum.directory / "detections")
    a, b = tmp_path / "tum.json", tmp_path / "bag.json"
    assert main(["scenegraph", str(tum.directory), "--out", str(a), "--no-progress"]) == 0
    # the TUM folder's tag registry (doors from AprilTags) is not in the bag: give it to the bag run
    cfg = tmp_path / "tags.yaml"
    cfg.write_text(f"tags:\n  tag_map: {tum.directory / 'tag_map.json'}\n")
    assert main(["scenegraph", str(bag), "--detections", det, "--out", str(b), "--no-progress",
                 "--config", str(cfg)]) == 0
    ga, gb = json.loads(a.read_text()), json.loads(b.read_text())
    assert len(ga["objects"]) > 0  # the comparison is not empty
    for key in ("objects", "relations", "rooms"):
        assert ga[key] == gb[key], key


def _compressed_depth(d, enc, quant=100.0, depth_max=10.0):
    """image_transport's compressedDepth encoder (PNG): header (int32 format 0 = INV_DEPTH, float32 A, B) + PNG
    of millimetres (16UC1) or of the quantised inverse depth A / d + B (32FC1; 0 = none or beyond depth_max)."""
    import struct

    import cv2

    a, b = quant * (quant + 1.0), 0.0
    if enc == "16UC1":
        q = np.where(np.isnan(d), 0, np.rint(d * 1000.0)).astype(np.uint16)
    else:
        b = 1.0 - a / depth_max
        ok = np.isfinite(d) & (d < depth_max)
        q = np.where(ok, np.float32(a) / np.where(ok, d, 1).astype(np.float32) + np.float32(b), 0).astype(np.uint16)
    return struct.pack("<iff", 0, a, b) + cv2.imencode(".png", q)[1].tobytes(), np.float32(a), np.float32(b), q


@pytest.mark.parametrize("enc", ["16UC1", "32FC1"])
def test_compressed_depth(tmp_path, tum, enc):
    """Colour as PNG CompressedImage and depth as compressedDepth: the format tells them apart; 16UC1 gives the
    raw 16UC1 bag's depth exactly, 32FC1 image_transport's decoding A / (q - B) (float32), within a quantum."""
    import cv2

    intr = tum.intrinsics
    qs = []
    with BagWriter(tmp_path / "c", "ros2") as w:
        w.camera_info("/cam/color/camera_info", tum.frames[0].timestamp, intr.K, intr.width, intr.height)
        for i, f in enumerate(tum.frames):
            w.compressed_image("/cam/color/image_raw/compressed", f.timestamp,
                               cv2.imencode(".png", tum.rgb(i)[:, :, ::-1])[1].tobytes(), "png")
            data, a, b, q = _compressed_depth(tum.depth(i), enc)
            qs.append(q)
            w.compressed_image("/cam/depth/image_raw/compressedDepth", f.depth_timestamp, data,
                               f"{enc}; compressedDepth png")
    seq = read_rgbd_bag(tmp_path / "c")
    assert seq.topics.depth == "/cam/depth/image_raw/compressedDepth" and len(seq) == 5
    if enc == "16UC1":
        raw = read_rgbd_bag(_write_bag(tmp_path / "raw", tum, depth_enc="16UC1"))
    for i in range(5):
        assert np.array_equal(seq.rgb(i), tum.rgb(i))
        d = seq.depth(i)
        if enc == "16UC1":
            assert np.array_equal(d, raw.depth(i), equal_nan=True)
            continue
        with np.errstate(divide="ignore"):
            expect = np.where(qs[i] > 0, a / (qs[i].astype(np.float32) - b), np.nan).astype(np.float32)
        assert np.array_equal(d, expect, equal_nan=True)
        t, ok = tum.depth(i), qs[i] > 0
        assert np.array_equal(ok, np.isfinite(t) & (t < 10.0))
        assert np.all(np.abs(d[ok] - t[ok]) <= t[ok] ** 2 / float(a) * 1.01)  # one step of A / d
    with BagWriter(tmp_path / "bad", "ros2") as w:
        w.camera_info("/cam/color/camera_info", 1.0, intr.K, intr.width, intr.height)
        w.compressed_image("/cam/color/image_raw/compressed", 1.0, cv2.imencode(".png", tum.rgb(0))[1].tobytes())
        w.compressed_image("/cam/depth/compressedDepth", 1.0, b"\0" * 12 + b"not a png", "16UC1; compressedDepth png")
    with pytest.raises(BagError, match=r"topic /cam/depth/compressedDepth: compressedDepth .* is not a 12-byte header "
                                       r"and a 16-bit grey PNG"):
        read_rgbd_bag(tmp_path / "bad")
