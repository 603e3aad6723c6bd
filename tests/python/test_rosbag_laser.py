"""ROS bags into laser-map: the same scans as a bag (ROS 1, ROS 2 SQLite, MCAP) and as a CARMEN log give the
same trajectory and map; topic selection; ROS range semantics; torn bags."""
import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rosbags", reason="ROS bag support needs rosbags (pip install 'holoscene[ros]')")

from holoscene.cli import main  # noqa: E402
from holoscene.io.carmen import CarmenWriter, read_carmen  # noqa: E402
from holoscene.io.mapserver import read_map_server  # noqa: E402
from holoscene.io.rosbag import BagError, BagWriter, read_laser_bag  # noqa: E402
from holoscene.io.tum import read_tum  # noqa: E402
from holoscene.registration import se2  # noqa: E402

REAL = Path(__file__).resolve().parents[1] / "data" / "malaga_localization_demo.carmen.log"
SUFFIX = {"ros1": "log.bag", "ros2": "log_ros2", "mcap": "log_mcap"}


def _write_pair(tmp_path, fmt, mounting=(0.0, 0.0, 0.0), extra_scan_topic=False, odom=True):
    """The Malaga scans as a bag (float32 ranges, as LaserScan holds them) and as a CARMEN log of the very
    same float32 values, laser poses = odometry pose o mounting.

    Laser odometry on this log amplifies input differences of 1e-7 (7 mm from float32 beam angles), so the
    scans are given a field of view both formats hold exactly: 361 beams over 3240/1024 rad (181.3 deg; the
    step 9/1024 rad is exact in float32, CARMEN's fov PARAM in degrees round-trips). The CARMEN log holds poses
    to 6 decimals, so the equality test mounts the laser at the base origin; mountings are tested apart."""
    log = read_carmen(REAL)
    bag = tmp_path / SUFFIX[fmt]
    M = se2(*mounting)
    fov = 3240 / 1024
    w_carmen = CarmenWriter(params={"robot_front_laser_max": "80.0", "robot_frontlaser_offset": repr(mounting[0]),
                                    "robot_front_laser_fov": repr(math.degrees(fov))}, range_decimals=17)
    with BagWriter(bag, fmt) as w:
        T_bl = np.eye(4)
        T_bl[:2, :2], T_bl[:2, 3] = M[:2, :2], M[:2, 2]
        w.static_tf(log.scans[0].timestamp - 1.0, "base_link", "laser", T_bl)
        for s in log.scans:
            r32 = s.ranges.astype(np.float32)
            inc, amin = fov / 360, -fov / 2
            w.laser_scan("/scan", s.timestamp, r32, amin, inc, 0.1, 80.0)
            if extra_scan_topic:
                w.laser_scan("/scan_rear", s.timestamp, r32, amin, inc, 0.1, 80.0)
            ox, oy, ot = s.odom_pose
            T = np.eye(4)
            T[:2, :2] = se2(0, 0, ot)[:2, :2]
            T[:2, 3] = (ox, oy)
            if odom:
                w.odometry("/odom", s.timestamp, T)
            L = se2(ox, oy, ot) @ M
            lp = (L[0, 2], L[1, 2], math.atan2(L[1, 0], L[0, 0]))
            w_carmen.flaser(r32.astype(np.float64), lp, s.odom_pose, s.timestamp)
    # CARMEN FLASER angles are evenly spread over the fov; the bag's are angle_min + k * increment (float32)
    w_carmen.save(tmp_path / "same.log")
    return bag, tmp_path / "same.log"


@pytest.mark.parametrize("fmt", ["ros1", "ros2", "mcap"])
def test_laser_map_from_a_bag_equals_the_carmen_run(tmp_path, fmt):
    bag, carmen = _write_pair(tmp_path, fmt)
    outs = {}
    for name, src in (("bag", bag), ("carmen", carmen)):
        out = tmp_path / f"out_{name}"
        assert main(["--threads", "1", "laser-map", str(src), "--out", str(out), "--no-progress"]) == 0
        outs[name] = out
    tb, Tb = read_tum(outs["bag"] / "trajectory.tum")
    tc, Tc = read_tum(outs["carmen"] / "trajectory.tum")
    assert len(tb) == 37 and np.array_equal(tb, tc)
    # the one difference left: the bag holds the odometry yaw as a quaternion (1-ulp rounding), which laser
    # odometry amplifies to ~1e-5 m here
    assert np.abs(Tb - Tc).max() < 1e-4
    mb, mc = read_map_server(outs["bag"] / "map.yaml"), read_map_server(outs["carmen"] / "map.yaml")
    assert mb.image.shape == mc.image.shape
    assert (mb.image == mc.image).mean() > 0.999


def test_mounting_from_tf_and_no_odometry(tmp_path):
    bag, _ = _write_pair(tmp_path, "ros2", mounting=(0.5, -0.2, 0.3), odom=False)
    log = read_laser_bag(bag)
    assert log.mounting_from_tf and not log.has_odometry
    assert log.mounting == pytest.approx((0.5, -0.2, 0.3), abs=1e-6)
    assert np.allclose(log.T_base_laser(), se2(0.5, -0.2, 0.3), atol=1e-6)
    # laser-map falls back to the constant-velocity guess and still maps
    assert main(["laser-map", str(bag), "--out", str(tmp_path / "o"), "--no-progress"]) == 0


def test_mounting_through_a_chain_of_static_transforms(tmp_path):
    """base_link -> roof -> laser (and an unrelated camera branch) on /tf_static, some in one TFMessage: the
    mounting is the composed chain, the odometry's child frame names the base, laser poses are odom o mounting."""
    bag = tmp_path / "chain.bag"
    roof, head = se2(1.2, 0.1, 0.2), se2(0.4, -0.3, -0.5)

    def T4(M):
        T = np.eye(4)
        T[:2, :2], T[:2, 3] = M[:2, :2], M[:2, 2]
        return T

    T_roof = T4(roof)
    T_roof[2, 3] = 1.5  # height drops out of the SE(2) mounting
    with BagWriter(bag, "ros1") as w:
        w.static_tf(0.0, "chassis", "roof", T_roof)
        w.static_tf(0.0, "roof", "cam", T4(se2(0.1, 0.0, 0.0)))
        w.static_tf(0.0, "roof", "laser_link", T4(head))
        for k in range(3):
            w.odometry("/odom", 1.0 + k, T4(se2(k, 0.5 * k, 0.1 * k)), child_frame_id="chassis")
            w.laser_scan("/scan", 1.0 + k, np.ones(5, np.float32), -0.2, 0.1, 0.1, 30.0, frame_id="laser_link")
    log = read_laser_bag(bag)
    M = roof @ head
    assert log.base_frame == "chassis" and log.scan_frame == "laser_link" and log.mounting_from_tf
    assert log.mounting == pytest.approx((M[0, 2], M[1, 2], math.atan2(M[1, 0], M[0, 0])), abs=1e-9)
    for k, s in enumerate(log.scans):
        L = se2(k, 0.5 * k, 0.1 * k) @ M
        assert s.laser_pose == pytest.approx((L[0, 2], L[1, 2], math.atan2(L[1, 0], L[0, 0])), abs=1e-9)
    with BagWriter(tmp_path / "apart.bag", "ros1") as w:  # tf that does not reach the scan's frame: identity
        w.static_tf(0.0, "base_link", "cam", T4(se2(0.1, 0.0, 0.0)))
        w.laser_scan("/scan", 1.0, np.ones(5, np.float32), -0.2, 0.1, 0.1, 30.0, frame_id="laser")
    apart = read_laser_bag(tmp_path / "apart.bag")
    assert not apart.mounting_from_tf and apart.mounting == (0.0, 0.0, 0.0)


def test_topic_auto_selection(tmp_path):
    bag, _ = _write_pair(tmp_path, "ros1", extra_scan_topic=True)
    with pytest.raises(BagError, match=r"2 topics could be laser scans: /scan, /scan_rear; choose one with "
                                       r"--scan-topic"):
        read_laser_bag(bag)
    log = read_laser_bag(bag, scan_topic="/scan_rear")
    assert log.scan_topic == "/scan_rear" and log.odom_topic == "/odom" and len(log.scans) == 37
    with pytest.raises(BagError, match="--scan-topic /odom: has type nav_msgs/msg/Odometry"):
        read_laser_bag(bag, scan_topic="/odom")
    with pytest.raises(BagError, match="--odom-topic /nope: no such topic"):
        read_laser_bag(bag, scan_topic="/scan", odom_topic="/nope")
    assert main(["laser-map", str(bag), "--out", str(tmp_path / "o"), "--no-progress"]) == 2


def test_ros_range_semantics(tmp_path):
    bag = tmp_path / "r.bag"
    ranges = np.array([1.0, np.inf, np.nan, -np.inf, 0.05, 31.0, 29.0], np.float32)
    with BagWriter(bag, "ros1") as w:
        for k in range(3):
            w.laser_scan("/scan", 10.0 + k, ranges, -0.3, 0.1, 0.1, 30.0)
    log = read_laser_bag(bag)
    s = log.scans[0]
    # NaN, -inf and < range_min are invalid (left out); +inf and > range_max are no-returns (+inf)
    assert s.ranges.tolist() == [1.0, math.inf, math.inf, 29.0]
    assert s.angles == pytest.approx([-0.3, -0.2, 0.2, 0.3])
    assert log.invalid_beams == 9 and log.max_range == 30.0 and not log.has_odometry


def test_bad_bags(tmp_path):
    bag, _ = _write_pair(tmp_path, "ros1")
    torn = tmp_path / "torn.bag"
    torn.write_bytes(bag.read_bytes()[: bag.stat().st_size // 2])
    with pytest.raises(BagError, match="torn.bag"):
        read_laser_bag(torn)
    empty = tmp_path / "cam.bag"
    with BagWriter(empty, "ros1") as w:
        w.image("/cam", 1.0, np.zeros((4, 4), np.uint8), "mono8")
    with pytest.raises(BagError, match=r"no sensor_msgs/msg/LaserScan topic for laser scans \(topics: /cam "
                                       r"\[sensor_msgs/msg/Image\]\)"):
        read_laser_bag(empty)
    (tmp_path / "junk.mcap").write_bytes(b"not an mcap file at all")
    r = main(["laser-map", str(tmp_path / "junk.mcap"), "--out", str(tmp_path / "o"), "--no-progress"])
    assert r == 2


def test_bag_paths(tmp_path, capsys):
    """A ROS 2 folder, its .db3 file and a bare .mcap file all open; other paths are not bags."""
    from holoscene.io.rosbag import is_bag

    folder, _ = _write_pair(tmp_path, "ros2")
    db3 = next(folder.glob("*.db3"))
    (tmp_path / "m").mkdir()
    mcap_dir, _ = _write_pair(tmp_path / "m", "mcap")
    mcap = next(mcap_dir.glob("*.mcap"))
    bare = tmp_path / "bare.mcap"
    bare.write_bytes(mcap.read_bytes())
    for p in (folder, db3, bare):
        assert is_bag(p)
        log = read_laser_bag(p, progress=True)  # progress goes to stderr
        assert len(log.scans) == 37
    assert "reading scans" in capsys.readouterr().err
    assert not is_bag(REAL) and not is_bag(tmp_path)


def test_a_corrupt_message_names_its_topic(tmp_path):
    bag = tmp_path / "c.bag"
    with BagWriter(bag, "ros1") as w:
        w.laser_scan("/scan", 1.0, np.ones(10, np.float32), -0.5, 0.1, 0.1, 30.0)
        w.laser_scan("/scan", 2.0, np.ones(10, np.float32), -0.5, 0.1, 0.1, 30.0)
        w._w.write(w._conn("/scan", "sensor_msgs/msg/LaserScan"), 3_000_000_000, b"\x01\x02\x03")  # torn payload
    with pytest.raises(BagError, match=r"topic /scan: message #3 \(sensor_msgs/msg/LaserScan\) cannot be decoded"):
        read_laser_bag(bag)


def test_package_exports():
    import holoscene.io.rosbag as rosbag

    for name in rosbag.__all__:  # every lazily exported name resolves
        assert getattr(rosbag, name) is not None
