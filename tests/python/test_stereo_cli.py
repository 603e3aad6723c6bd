"""``holoscene stereo`` end to end on a rendered pair (textured flat road + far wall) written to PNG files."""
import math
import re

import cv2
import numpy as np
import pytest

from holoscene.cli import main
from holoscene.io.disparity import read_disparity

F, B, CY, PITCH_DEG, HEIGHT = 300.0, 0.2, 120.0, 5.0, 1.2
H, W, WALL = 240, 320, 2.0


def _true_disparity():
    """Per-row disparity: a flat road below the horizon, a fronto-parallel far wall above it."""
    v = np.arange(H, dtype=np.float64)
    theta = math.radians(PITCH_DEG)
    road = (B / HEIGHT) * ((v - CY) * math.cos(theta) + F * math.sin(theta))
    return np.where(road > WALL, road, WALL)


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    rng = np.random.default_rng(42)
    tex = cv2.GaussianBlur(rng.uniform(0, 255, (H, W + 64)).astype(np.float32), (0, 0), 1.2)
    tex = cv2.normalize(tex, None, 0, 255, cv2.NORM_MINMAX)
    d = _true_disparity()
    left = tex[:, :W]
    # right(x, v) = left(x + d(v), v): every row is one surface, so the warp is exact (no occlusion)
    map_x = (np.arange(W, dtype=np.float32)[None, :] + d[:, None].astype(np.float32))
    map_y = np.repeat(np.arange(H, dtype=np.float32)[:, None], W, axis=1)
    right = cv2.remap(tex, map_x, map_y, cv2.INTER_CUBIC)
    folder = tmp_path_factory.mktemp("pair")
    lp, rp = folder / "left.png", folder / "right.png"
    cv2.imwrite(str(lp), np.clip(left + 0.5, 0, 255).astype(np.uint8))
    cv2.imwrite(str(rp), np.clip(right + 0.5, 0, 255).astype(np.uint8))
    return lp, rp, np.repeat(d[:, None], W, axis=1).astype(np.float32)


def _run(argv, capsys):
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def test_stereo_writes_pfm_matching_the_api_and_the_truth(pair, tmp_path, capsys):
    from holoscene.stereo import SGM

    lp, rp, truth = pair
    out = tmp_path / "d.pfm"
    rc, stdout, err = _run(["stereo", lp, rp, "--max-disp", 48, "--out", out], capsys)
    assert rc == 0, err
    assert "wrote" in stdout
    disp = read_disparity(out)
    left = cv2.imread(str(lp), cv2.IMREAD_GRAYSCALE)
    right = cv2.imread(str(rp), cv2.IMREAD_GRAYSCALE)
    direct = SGM(max_disparity=48).compute(left, right)
    assert np.array_equal(np.isnan(disp), np.isnan(direct))
    assert np.array_equal(disp[~np.isnan(disp)], direct[~np.isnan(direct)])
    valid = np.isfinite(disp)
    valid[:, :48] = False  # no match possible left of the search range
    assert valid[:, 48:].mean() > 0.8
    assert np.median(np.abs(disp[valid] - truth[valid])) < 0.25
    assert np.mean(np.abs(disp[valid] - truth[valid]) > 2.0) < 0.05


def test_stereo_png_output_and_ground(pair, tmp_path, capsys):
    lp, rp, truth = pair
    pfm, png = tmp_path / "d.pfm", tmp_path / "d.png"
    rc, _, err = _run(["stereo", lp, rp, "--max-disp", 48, "--out", pfm], capsys)
    assert rc == 0, err
    rc, stdout, err = _run(["stereo", lp, rp, "--max-disp", 48, "--paths", 8, "--out", png, "--ground",
                            "--focal", F, "--baseline", B, "--cy", CY], capsys)
    assert rc == 0, err
    a, b = read_disparity(pfm), read_disparity(png)
    assert np.array_equal(np.isnan(a), np.isnan(b))
    assert np.max(np.abs(a[~np.isnan(a)] - b[~np.isnan(b)])) <= 1.0 / 256.0
    m = re.search(r"pitch (-?[\d.]+) deg, height ([\d.]+) m", stdout)
    assert m, stdout
    assert "ground line: d = " in stdout
    assert abs(float(m.group(1)) - PITCH_DEG) < 0.3
    assert abs(float(m.group(2)) - HEIGHT) / HEIGHT < 0.03


def test_stereo_ground_without_calibration_prints_the_line_only(pair, tmp_path, capsys):
    lp, rp, _ = pair
    rc, stdout, err = _run(["stereo", lp, rp, "--max-disp", 48, "--out", tmp_path / "d.pfm", "--ground"], capsys)
    assert rc == 0, err
    m = re.search(r"d = ([\d.]+) \* v", stdout)
    assert m and float(m.group(1)) == pytest.approx(B / HEIGHT * math.cos(math.radians(PITCH_DEG)), rel=0.03)
    assert "pitch" not in stdout


def test_stereo_fill_and_min_disp(pair, tmp_path, capsys):
    lp, rp, truth = pair
    out = tmp_path / "filled.pfm"
    rc, _, err = _run(["stereo", lp, rp, "--min-disp", 1, "--max-disp", 40, "--fill", "--out", out], capsys)
    assert rc == 0, err
    disp = read_disparity(out)
    sparse_rc, _, _ = _run(["stereo", lp, rp, "--min-disp", 1, "--max-disp", 40, "--out", tmp_path / "s.pfm"],
                           capsys)
    assert sparse_rc == 0
    assert np.isfinite(disp).mean() > np.isfinite(read_disparity(tmp_path / "s.pfm")).mean()
    ok = np.isfinite(disp)
    assert np.nanmin(disp) >= 1.0 - 1e-3 and np.nanmax(disp) <= 40.0
    assert np.median(np.abs(disp[ok] - truth[ok])) < 0.5


@pytest.mark.parametrize("which", ["left", "right"])
def test_missing_or_unreadable_image(pair, tmp_path, capsys, which):
    lp, rp, _ = pair
    missing = tmp_path / f"no_{which}.png"
    args = [missing, rp] if which == "left" else [lp, missing]
    rc, _, err = _run(["stereo", *args, "--max-disp", 48, "--out", tmp_path / "d.pfm"], capsys)
    assert rc == 2 and str(missing) in err
    junk = tmp_path / "junk.png"
    junk.write_text("not an image")
    args = [junk, rp] if which == "left" else [lp, junk]
    rc, _, err = _run(["stereo", *args, "--max-disp", 48, "--out", tmp_path / "d.pfm"], capsys)
    assert rc == 2 and "junk.png" in err and "error" in err
    assert not (tmp_path / "d.pfm").exists()


def test_bad_arguments(pair, tmp_path, capsys):
    lp, rp, _ = pair
    rc, _, err = _run(["stereo", lp, rp, "--max-disp", 48, "--out", tmp_path / "d.tif"], capsys)
    assert rc == 2 and "d.tif" in err
    rc, _, err = _run(["stereo", lp, rp, "--max-disp", 48, "--out", tmp_path / "d.pfm", "--ground",
                       "--focal", 300], capsys)
    assert rc == 2 and "--baseline" in err
    small = tmp_path / "small.png"
    cv2.imwrite(str(small), np.zeros((10, 10), np.uint8))
    rc, _, err = _run(["stereo", lp, small, "--max-disp", 48, "--out", tmp_path / "d.pfm"], capsys)
    assert rc == 2 and "same size" in err
    rc, _, err = _run(["stereo", lp, rp, "--max-disp", 48, "--out", tmp_path / "nodir" / "d.pfm"], capsys)
    assert rc == 2 and "does not exist" in err
    rc, _, err = _run(["stereo", lp, rp, "--max-disp", 0, "--out", tmp_path / "d.pfm"], capsys)
    assert rc == 2 and "--max-disp: must be positive" in err
