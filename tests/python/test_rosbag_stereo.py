"""Stereo from a bag equals stereo from the image files; focal and baseline from the right CameraInfo equal
calib.txt's; topic choice."""
import numpy as np
import pytest

pytest.importorskip("rosbags", reason="ROS bag support needs rosbags (pip install 'holoscene[ros]')")

from holoscene.cli import main  # noqa: E402
from holoscene.io.disparity import read_disparity  # noqa: E402
from holoscene.io.images import read_image  # noqa: E402
from holoscene.io.kitti import read_stereo_calib  # noqa: E402
from holoscene.io.rosbag import BagError, BagWriter  # noqa: E402
from holoscene.io.rosbag.reader import Bag  # noqa: E402
from holoscene.io.rosbag.stereo import read_stereo_bag, select_stereo_topics  # noqa: E402


@pytest.fixture(scope="module")
def street(tmp_path_factory):
    d = tmp_path_factory.mktemp("street") / "seq"
    assert main(["sim", "street", "--out", str(d), "--frames", "3", "--width", "320", "--height", "160",
                 "--no-shadows", "--seed", "5", "--no-progress"]) == 0
    return d


def _bag(path, seq, fmt, compressed, names=("/stereo/left/image_rect", "/stereo/right/image_rect")):
    calib = read_stereo_calib(seq / "calib.txt")
    stamps = [float(x) for x in (seq / "times.txt").read_text().split()]
    K = calib.K
    P_right = np.hstack([K, [[-calib.focal * calib.baseline], [0], [0]]])
    with BagWriter(path, fmt) as w:
        w.camera_info("/stereo/left/camera_info", stamps[0], K, 320, 160)
        w.camera_info("/stereo/right/camera_info", stamps[0], K, 320, 160, P=P_right)
        for i, t in enumerate(stamps):
            for side, topic in zip(("image_2", "image_3"), names):
                f = seq / side / f"{i:06d}.png"
                if compressed:
                    w.compressed_image(topic, t, f.read_bytes(), "png")
                else:
                    w.image(topic, t, read_image(f, "grey"), "mono8")
    return path, stamps, calib


@pytest.mark.parametrize("fmt,compressed", [("ros1", False), ("ros2", True), ("mcap", False)])
def test_stereo_from_a_bag_equals_stereo_from_files(tmp_path, street, fmt, compressed):
    bag, stamps, calib = _bag(tmp_path / ("s.bag" if fmt == "ros1" else "s"), street, fmt, compressed)
    info = {}
    pairs = list(read_stereo_bag(bag, info=info))
    assert [p.timestamp for p in pairs] == stamps
    c = info["calibration"]
    assert (c.focal, c.baseline, c.cx, c.cy) == pytest.approx((calib.focal, calib.baseline, calib.cx, calib.cy))
    assert main(["stereo", str(bag), "--out", str(tmp_path / "disp"), "--no-progress"]) == 0
    for i, t in enumerate(stamps):
        out = tmp_path / f"f{i}.pfm"
        assert main(["stereo", str(street / "image_2" / f"{i:06d}.png"), str(street / "image_3" / f"{i:06d}.png"),
                     "--out", str(out)]) == 0
        a, b = read_disparity(tmp_path / "disp" / f"{t:.6f}.pfm"), read_disparity(out)
        assert np.array_equal(a, b, equal_nan=True)


def test_topic_choice(tmp_path, street):
    bag, _, _ = _bag(tmp_path / "n", street, "ros2", False, names=("/cam_a/image", "/cam_b/image"))
    with Bag(bag) as b:
        with pytest.raises(BagError, match=r"2 topics could be the left images: /cam_a/image, /cam_b/image; "
                                           r"choose one with --left-topic"):
            select_stereo_topics(b)
        t = select_stereo_topics(b, left_topic="/cam_a/image")
        assert (t.left, t.right, t.camera_info) == ("/cam_a/image", "/cam_b/image", "/stereo/right/camera_info")
    assert main(["stereo", str(bag), "--out", str(tmp_path / "d"), "--left-topic", "/cam_a/image",
                 "--no-progress"]) == 0
    assert len(list((tmp_path / "d").glob("*.pfm"))) == 3
    assert main(["stereo", str(bag), "--out", str(tmp_path / "d2"), "--no-progress"]) == 2
