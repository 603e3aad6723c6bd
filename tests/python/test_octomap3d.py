"""OctoMap3D (Debian liboctomap): insertion, queries, .bt round trip, pyoctomap interop, bad input."""
import numpy as np
import pytest

from holoscene.grid import OctoMap3D, OctoMapConfig


def wall_cloud():
    y, z = np.meshgrid(np.arange(-1.0, 1.0, 0.05), np.arange(0.0, 1.0, 0.05))
    return np.c_[np.full(y.size, 3.02), y.ravel() + 0.013, z.ravel() + 0.012]


def test_insert_and_query():
    m = OctoMap3D(0.1)
    pts = wall_cloud()
    m.insert_cloud(pts, [0.0, 0.0, 0.5], max_range=10.0)
    assert m.is_occupied(pts).all()
    free = np.array([[1.0, 0.0, 0.5], [2.0, 0.3, 0.4]])
    assert m.is_free(free).all() and not m.is_occupied(free).any()
    unknown = np.array([[5.0, 0.0, 0.5], [-3.0, 0.0, 0.0]])
    assert np.isnan(m.occupancy(unknown)).all()
    p = m.occupancy(pts)
    assert np.allclose(p, 0.7, atol=1e-4)  # one hit each
    centers = m.occupied_centers()
    assert len(centers) > 0 and np.all(np.abs(centers[:, 0] - 3.05) < 1e-6)
    lo, hi = m.bounds()
    assert lo[0] <= 0.0 and hi[0] >= 3.1 and m.num_leaves > 0 and m.size >= m.num_leaves
    assert m.resolution == pytest.approx(0.1)


def test_coordinates_beyond_the_key_range_are_an_error_not_a_flood_of_warnings(capfd):
    # At 5 cm voxels OctoMap's keys reach +-1638 m; beyond it liboctomap dropped each ray with a warning line.
    m = OctoMap3D(0.05)
    with pytest.raises(ValueError, match="sensor_origin must lie within"):
        m.insert_cloud(wall_cloud(), [1e12, 0.0, 0.0])
    with pytest.raises(ValueError, match="points must lie within.*row 0"):
        m.insert_cloud(np.array([[2000.0, 0.0, 0.0]]), [0.0, 0.0, 0.0])
    # a far point the ray does not reach (cut at max_range) is fine
    m.insert_cloud(np.array([[2000.0, 0.05, 0.05], [3.0, 0.05, 0.05]]), [0.05, 0.05, 0.05], max_range=10.0)
    assert m.is_occupied([[3.0, 0.05, 0.05]])[0] and m.is_free([[5.0, 0.05, 0.05]])[0]
    assert "out of bounds" not in capfd.readouterr().err


def test_max_range_truncates_rays():
    m = OctoMap3D(0.1)
    m.insert_cloud(np.array([[8.05, 0.05, 0.05]]), [0.05, 0.05, 0.05], max_range=4.0)
    assert np.isnan(m.occupancy([[8.05, 0.05, 0.05]]))[0]
    assert m.is_free([[2.05, 0.05, 0.05]])[0]
    assert np.isnan(m.occupancy([[5.05, 0.05, 0.05]]))[0]


def test_bt_round_trip(tmp_path, capfd):
    m = OctoMap3D(0.05, OctoMapConfig(prob_hit=0.8, prob_miss=0.35))
    rng = np.random.default_rng(0)
    for k in range(3):
        m.insert_cloud(wall_cloud() + rng.normal(0, 0.01, (800, 3)), [0.0, 0.1 * k, 0.5], 10.0)
    path = tmp_path / "map.bt"
    m.write(path)
    back = OctoMap3D.load(path, m.config)  # a .bt file holds the tree, not the sensor model
    assert back.num_leaves == m.num_leaves and back.resolution == pytest.approx(0.05)
    assert back.config.prob_hit == pytest.approx(0.8)
    occ, free = m.occupied_centers(), m.free_centers()
    np.testing.assert_allclose(back.occupancy(occ), m.occupancy(occ), atol=1e-6)
    np.testing.assert_allclose(back.occupancy(free), m.occupancy(free), atol=1e-6)
    other = OctoMap3D(0.2)
    other.read(path)
    assert other.num_leaves == m.num_leaves
    assert capfd.readouterr().err == ""  # OctoMap's "Reading binary octree type OcTree" stays quiet


def test_bt_opens_in_pyoctomap(tmp_path):
    pyoctomap = pytest.importorskip("pyoctomap")
    m = OctoMap3D(0.1)
    pts = wall_cloud()
    m.insert_cloud(pts, [0.0, 0.0, 0.5], 10.0)
    path = tmp_path / "map.bt"
    m.write(path)
    tree = pyoctomap.OcTree(0.1)
    assert tree.readBinary(str(path))
    assert tree.getNumLeafNodes() == m.num_leaves
    assert tree.getResolution() == pytest.approx(0.1)
    for p, q in zip(pts[::37], m.occupancy(pts[::37])):
        node = tree.search(p)
        assert node is not None and node.getOccupancy() == pytest.approx(q, abs=1e-6)


def test_unreadable_files_raise_oserror(tmp_path):
    with pytest.raises(OSError, match="cannot open"):
        OctoMap3D.load(tmp_path / "missing.bt")
    bad = tmp_path / "bad.bt"
    bad.write_bytes(b"not an octomap\n" * 10)
    with pytest.raises(OSError, match="not a binary OctoMap"):
        OctoMap3D.load(bad)
    good = OctoMap3D(0.1)
    good.insert_cloud(wall_cloud(), [0.0, 0.0, 0.5], 10.0)
    good.write(tmp_path / "good.bt")
    data = (tmp_path / "good.bt").read_bytes()
    for cut in (60, len(data) // 2, len(data) - 3):
        (tmp_path / "cut.bt").write_bytes(data[:cut])
        with pytest.raises(OSError, match="truncated or corrupt"):
            OctoMap3D.load(tmp_path / "cut.bt")
    with pytest.raises(OSError, match="does not exist"):
        OctoMap3D(0.1).write(tmp_path / "no" / "dir.bt")


def test_bad_input():
    with pytest.raises(ValueError, match="resolution"):
        OctoMap3D(0.0)
    with pytest.raises(ValueError, match="resolution"):
        OctoMap3D(-0.1)
    m = OctoMap3D(0.1)
    with pytest.raises(ValueError, match=r"points must have shape \(N, 3\)"):
        m.insert_cloud(np.zeros((4, 2)), [0, 0, 0], 5.0)
    with pytest.raises(ValueError, match="finite"):
        m.insert_cloud(np.array([[1.0, np.nan, 0.0]]), [0, 0, 0], 5.0)
    with pytest.raises(ValueError, match="sensor_origin"):
        m.insert_cloud(np.zeros((1, 3)), [0, 0], 5.0)
    with pytest.raises(ValueError, match="prob_hit"):
        OctoMap3D(0.1, OctoMapConfig(prob_hit=0.3))
