"""holoscene.io.tum_rgbd: writer/reader round trip, depth factor, pose conversion, format errors."""
import numpy as np
import pytest

from holoscene.io.tum_rgbd import (Intrinsics, TumRgbdWriter, decode_depth, encode_depth, matrix_to_tum,
                                   read_file_list, read_trajectory, read_tum_rgbd, tum_to_matrix)


def random_pose(rng):
    q = rng.normal(size=4)
    T = tum_to_matrix(np.concatenate([rng.uniform(-5, 5, 3), q]))
    return T


def test_pose_round_trip():
    rng = np.random.default_rng(0)
    for _ in range(50):
        T = random_pose(rng)
        np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-12)
        assert np.linalg.det(T[:3, :3]) == pytest.approx(1.0)
        np.testing.assert_allclose(tum_to_matrix(matrix_to_tum(T)), T, atol=1e-12)
    # 180-degree rotations (trace -1) survive too.
    T = np.diag([1.0, -1.0, -1.0, 1.0])
    np.testing.assert_allclose(tum_to_matrix(matrix_to_tum(T)), T, atol=1e-12)
    with pytest.raises(ValueError):
        tum_to_matrix([0, 0, 0, 0, 0, 0, 0])


def test_depth_encoding_factor_5000():
    d = np.array([[1.0, 0.0002, np.nan], [13.107, 13.2, -1.0]], np.float32)
    raw = encode_depth(d)
    assert raw.dtype == np.uint16
    assert raw.tolist() == [[5000, 1, 0], [65535, 0, 0]]
    back = decode_depth(raw)
    assert back[0, 0] == pytest.approx(1.0) and np.isnan(back[0, 2]) and np.isnan(back[1, 1])
    with pytest.raises(ValueError):
        decode_depth(raw.astype(np.int32))


def test_writer_reader_round_trip(tmp_path):
    rng = np.random.default_rng(1)
    intr = Intrinsics(width=64, height=48, fx=52.5, fy=52.5, cx=31.5, cy=23.5)
    stamps = [100.0 + 0.033 * i for i in range(5)]
    rgbs = [rng.integers(0, 256, (48, 64, 3), dtype=np.uint8) for _ in stamps]
    depths = [rng.uniform(0.5, 6.0, (48, 64)).astype(np.float32) for _ in stamps]
    depths[0][0, 0] = np.nan
    poses = [random_pose(rng) for _ in stamps]
    with TumRgbdWriter(tmp_path, intr) as w:
        for t, c, d, T in zip(stamps, rgbs, depths, poses):
            w.add_frame(t, c, d, T)
        with pytest.raises(ValueError, match="increase"):
            w.add_frame(50.0, rgbs[0], depths[0], poses[0])
        with pytest.raises(ValueError, match="rgb"):
            w.add_frame(200.0, rgbs[0][:10], depths[0], poses[0])
    seq = read_tum_rgbd(tmp_path)
    assert seq.intrinsics == intr and len(seq) == 5
    for i in range(5):
        assert np.array_equal(seq.rgb(i), rgbs[i])
        d = seq.depth(i)
        ok = np.isfinite(depths[i])
        np.testing.assert_allclose(d[ok], depths[i][ok], atol=1.01e-4)  # 1/5000 m quantisation
        assert np.isnan(d[~ok]).all()
        np.testing.assert_allclose(seq.frames[i].T_world_cam, poses[i], atol=1e-8)
    lines = (tmp_path / "rgb.txt").read_text().splitlines()
    assert lines[0].startswith("#") and lines[3] == "100.000000 rgb/100.000000.png"
    assert read_file_list(tmp_path / "depth.txt")[1] == (100.033, "depth/100.033000.png")
    stamps_r, poses_r = read_trajectory(tmp_path / "groundtruth.txt")
    np.testing.assert_allclose(stamps_r, stamps)


def test_reader_errors(tmp_path):
    with pytest.raises(OSError, match="rgb.txt"):
        read_tum_rgbd(tmp_path)
    (tmp_path / "gt.txt").write_text("1.0 2 3\n")
    with pytest.raises(ValueError, match="8 fields"):
        read_trajectory(tmp_path / "gt.txt")
    (tmp_path / "l.txt").write_text("# c\nabc rgb/x.png\n")
    with pytest.raises(ValueError, match="timestamp"):
        read_file_list(tmp_path / "l.txt")
    with pytest.raises(ValueError, match="fx"):
        Intrinsics(fx=0)
