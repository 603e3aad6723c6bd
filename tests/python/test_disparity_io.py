"""Disparity file formats: Middlebury PFM and KITTI 16-bit PNG, checked against files built byte by byte."""
import os

import cv2
import numpy as np
import pytest

from holoscene.io.disparity import (
    KITTI_MAX_DISPARITY,
    read_disparity,
    read_kitti_png,
    read_pfm,
    write_disparity,
    write_kitti_png,
    write_pfm,
)


def _random_disparity(seed=0, shape=(7, 11), hi=200.0, nan_fraction=0.2):
    rng = np.random.default_rng(seed)
    d = rng.uniform(0.0, hi, shape).astype(np.float32)
    d[rng.random(shape) < nan_fraction] = np.nan
    return d


def _pfm_bytes(img, little_endian, scale=1.0, magic=b"Pf"):
    h, w = img.shape[:2]
    s = -abs(scale) if little_endian else abs(scale)
    header = magic + b"\n%d %d\n%r\n" % (w, h, s)
    return header + np.ascontiguousarray(img[::-1], dtype="<f4" if little_endian else ">f4").tobytes()


def _same(a, b):
    return a.shape == b.shape and np.array_equal(np.isnan(a), np.isnan(b)) and np.array_equal(
        a[~np.isnan(a)], b[~np.isnan(b)]
    )


# ------------------------------------------------------------------------------------------------ PFM
@pytest.mark.parametrize("little_endian", [True, False])
def test_pfm_reads_hand_built_file_of_either_endianness(tmp_path, little_endian):
    img = _random_disparity(1, (5, 9))
    stored = np.where(np.isnan(img), np.inf, img)  # Middlebury stores invalid as inf
    path = tmp_path / "d.pfm"
    path.write_bytes(_pfm_bytes(stored, little_endian))
    out = read_pfm(path)
    assert out.dtype == np.float32 and out.shape == (5, 9)
    assert _same(out, img)  # rows come back top first, inf -> NaN


@pytest.mark.parametrize("little_endian", [True, False])
def test_pfm_round_trip_and_layout(tmp_path, little_endian):
    img = _random_disparity(2, (6, 4))
    img[0, 0] = -3.25  # PFM holds any float
    path = tmp_path / "d.pfm"
    write_pfm(path, img, little_endian=little_endian)
    raw = path.read_bytes()
    header = b"Pf\n4 6\n" + (b"-1.0\n" if little_endian else b"1.0\n")
    assert raw.startswith(header)
    pixels = np.frombuffer(raw[len(header):], dtype="<f4" if little_endian else ">f4").reshape(6, 4)
    # bottom row first, NaN written as inf
    assert np.array_equal(pixels[-1], np.where(np.isnan(img[0]), np.inf, img[0]).astype(np.float32))
    assert np.isposinf(pixels[::-1][np.isnan(img)]).all()
    assert _same(read_pfm(path), img)
    assert _same(read_disparity(path), img)


def test_pfm_inf_and_nan_both_read_as_nan(tmp_path):
    img = np.array([[1.0, np.inf], [np.nan, -np.inf]], np.float32)
    path = tmp_path / "d.pfm"
    path.write_bytes(_pfm_bytes(img, True))
    out = read_pfm(path)
    assert out[0, 0] == 1.0 and np.isnan(out[0, 1]) and np.isnan(out[1, 0]) and np.isnan(out[1, 1])


def test_pfm_header_tolerates_other_whitespace(tmp_path):
    img = _random_disparity(3, (3, 2), nan_fraction=0.0)
    body = np.ascontiguousarray(img[::-1], dtype="<f4").tobytes()
    path = tmp_path / "d.pfm"
    path.write_bytes(b"Pf\r\n2\n3\n-1.000000\n" + body)
    assert _same(read_pfm(path), img)


def test_pfm_torn_and_bad_files(tmp_path):
    good = _pfm_bytes(_random_disparity(4, (8, 8)), True)
    torn = tmp_path / "torn.pfm"
    torn.write_bytes(good[:-10])
    with pytest.raises(OSError, match="torn"):
        read_pfm(torn)
    extra = tmp_path / "extra.pfm"
    extra.write_bytes(good + b"\x00\x00\x00\x00")
    with pytest.raises(OSError, match="torn or corrupt"):
        read_pfm(extra)
    header_only = tmp_path / "header.pfm"
    header_only.write_bytes(b"Pf\n8")
    with pytest.raises(OSError, match="header"):
        read_pfm(header_only)
    garbage = tmp_path / "garbage.pfm"
    garbage.write_bytes(b"P6\n2 2\n255\n" + bytes(12))
    with pytest.raises(OSError, match="not a PFM"):
        read_pfm(garbage)
    zero_scale = tmp_path / "zero.pfm"
    zero_scale.write_bytes(b"Pf\n1 1\n0\n" + bytes(4))
    with pytest.raises(OSError, match="scale"):
        read_pfm(zero_scale)
    colour = tmp_path / "colour.pfm"
    colour.write_bytes(b"PF\n1 1\n-1\n" + bytes(12))
    with pytest.raises(ValueError, match="3-channel"):
        read_pfm(colour)
    with pytest.raises(FileNotFoundError, match="missing.pfm"):
        read_disparity(tmp_path / "missing.pfm")
    with pytest.raises(OSError, match="directory"):
        read_pfm(tmp_path)


# ------------------------------------------------------------------------------------------ KITTI PNG
def test_kitti_png_quantisation_and_layout(tmp_path):
    img = _random_disparity(5, (9, 13), hi=KITTI_MAX_DISPARITY)
    img[0, 0] = 0.0  # valid, must stay valid
    img[0, 1] = KITTI_MAX_DISPARITY
    path = tmp_path / "d.png"
    write_kitti_png(path, img)
    raw = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    assert raw.dtype == np.uint16 and raw.shape == img.shape
    valid = ~np.isnan(img)
    assert (raw[~valid] == 0).all() and (raw[valid] > 0).all()
    assert raw[0, 1] == 65535
    out = read_disparity(path)
    assert out.dtype == np.float32
    assert np.array_equal(np.isnan(out), ~valid)
    assert np.max(np.abs(out[valid] - img[valid])) <= 1.0 / 256.0
    # independent decoding: value / 256
    assert np.allclose(out[valid], raw[valid].astype(np.float64) / 256.0)


def test_kitti_png_reads_hand_built_file(tmp_path):
    raw = np.array([[0, 256, 513], [65535, 1, 0]], np.uint16)
    path = tmp_path / "k.png"
    assert cv2.imwrite(str(path), raw)
    out = read_kitti_png(path)
    assert np.isnan(out[0, 0]) and np.isnan(out[1, 2])
    assert out[0, 1] == 1.0 and out[0, 2] == pytest.approx(513 / 256) and out[1, 0] == pytest.approx(65535 / 256)


def test_kitti_png_rejects_unstorable_disparities(tmp_path):
    path = tmp_path / "d.png"
    write_kitti_png(path, np.full((2, 2), 5.0, np.float32))
    before = path.read_bytes()
    with pytest.raises(ValueError, match="negative"):
        write_kitti_png(path, np.array([[1.0, -0.5]], np.float32))
    with pytest.raises(ValueError, match="at most"):
        write_disparity(path, np.array([[1.0, 256.0]], np.float32))
    assert path.read_bytes() == before  # the failed writes did not touch the file
    assert sorted(os.listdir(tmp_path)) == ["d.png"]  # and left no temporary file


def test_kitti_png_bad_files(tmp_path):
    eight_bit = tmp_path / "u8.png"
    cv2.imwrite(str(eight_bit), np.zeros((4, 4), np.uint8))
    with pytest.raises(ValueError, match="uint16"):
        read_kitti_png(eight_bit)
    colour16 = tmp_path / "c16.png"
    cv2.imwrite(str(colour16), np.zeros((4, 4, 3), np.uint16))
    with pytest.raises(ValueError, match="single-channel"):
        read_kitti_png(colour16)
    good = tmp_path / "good.png"
    write_kitti_png(good, _random_disparity(6, (64, 64), hi=100.0))
    torn = tmp_path / "torn.png"
    torn.write_bytes(good.read_bytes()[: len(good.read_bytes()) // 2])
    with pytest.raises(OSError, match="torn"):
        read_disparity(torn)
    not_png = tmp_path / "text.png"
    not_png.write_text("hello")
    with pytest.raises(OSError, match="not a PNG"):
        read_disparity(not_png)


# --------------------------------------------------------------------------------------------- common
def test_extension_dispatch_and_unknown_extension(tmp_path):
    img = _random_disparity(7, (3, 3), hi=50.0)
    upper = tmp_path / "D.PFM"
    write_disparity(upper, img)
    assert upper.read_bytes().startswith(b"Pf\n")
    with pytest.raises(ValueError, match=r"\.tiff.*d\.tiff"):
        write_disparity(tmp_path / "d.tiff", img)
    with pytest.raises(ValueError, match="d.exr"):
        read_disparity(tmp_path / "d.exr")
    assert sorted(os.listdir(tmp_path)) == ["D.PFM"]


@pytest.mark.parametrize("bad, match", [
    (np.zeros((2, 2, 2), np.float32), r"shape \(H, W\)"),
    (np.zeros((0, 3), np.float32), "empty"),
    (np.array([["a"]]), "real-valued"),
    (np.zeros((2, 2), bool), "real-valued"),
])
@pytest.mark.parametrize("ext", [".pfm", ".png"])
def test_bad_arrays(tmp_path, bad, match, ext):
    with pytest.raises(ValueError, match=match):
        write_disparity(tmp_path / f"d{ext}", bad)


def test_missing_directory_is_oserror(tmp_path):
    with pytest.raises(OSError, match="does not exist"):
        write_disparity(tmp_path / "no" / "d.pfm", np.ones((2, 2), np.float32))
