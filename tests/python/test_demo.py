"""The stereo demo on scikit-image's Middlebury Motorcycle pair writes every file with honest metrics."""
import json
import math

import cv2
import numpy as np
import pytest

pytest.importorskip("skimage")

from holoscene.cli import main  # noqa: E402
from holoscene.data import stereo_motorcycle  # noqa: E402
from holoscene.io.disparity import read_pfm  # noqa: E402
from holoscene.pipelines import run_stereo_demo  # noqa: E402
from holoscene.pipelines.stereo_demo import disparity_metrics, fill_background, opencv_sgbm  # noqa: E402

FILES = ["disparity.png", "disparity_opencv.png", "error.png", "v_disparity.png", "labels.png", "disparity.pfm",
         "metrics.md", "metrics.json"]


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo")
    metrics = run_stereo_demo(out / "sub", repeats=1)  # creates the missing directory
    return out / "sub", metrics


def test_builtin_pair_marks_missing_ground_truth_as_nan():
    pair = stereo_motorcycle()
    assert pair.left.shape == (500, 741, 3) and pair.right.dtype == np.uint8
    assert pair.disparity.dtype == np.float32 and not np.isinf(pair.disparity).any()
    valid = np.isfinite(pair.disparity)
    assert 0.85 < valid.mean() < 0.99  # scikit-image stores the holes as inf
    assert pair.min_disparity <= np.nanmin(pair.disparity) and np.nanmax(pair.disparity) < pair.max_disparity


def test_writes_every_file(demo):
    out, _ = demo
    for name in FILES:
        assert (out / name).stat().st_size > 0, name
    for name in FILES[:5]:
        img = cv2.imread(str(out / name), cv2.IMREAD_UNCHANGED)
        assert img is not None and img.dtype == np.uint8 and img.ndim == 3, name
    assert cv2.imread(str(out / "disparity.png")).shape[:2] == (500, 741)
    assert cv2.imread(str(out / "v_disparity.png")).shape[0] == 500


def test_pfm_is_holoscene_sgm_and_metrics_are_recomputable(demo):
    from holoscene.stereo import SGM

    out, metrics = demo
    pair = stereo_motorcycle()
    disp = read_pfm(out / "disparity.pfm")
    grey = [cv2.cvtColor(im, cv2.COLOR_RGB2GRAY) for im in (pair.left, pair.right)]
    direct = SGM(max_disparity=pair.max_disparity, min_disparity=pair.min_disparity).compute(*grey)
    assert np.array_equal(np.isnan(disp), np.isnan(direct))
    assert np.array_equal(disp[np.isfinite(disp)], direct[np.isfinite(direct)])

    saved = json.loads((out / "metrics.json").read_text())
    # recompute bad-2.0 on the valid pixels independently
    gt = pair.disparity
    both = np.isfinite(gt) & np.isfinite(disp)
    bad = np.mean(np.abs(disp[both] - gt[both]) > 2.0)
    assert saved["holoscene"]["bad2_valid"] == pytest.approx(bad, abs=1e-9)
    assert saved["holoscene"]["density"] == pytest.approx(both.sum() / np.isfinite(gt).sum(), abs=1e-9)
    # the OpenCV row is OpenCV's StereoSGBM
    ref = opencv_sgbm(*grey, pair.min_disparity, pair.max_disparity, 8)
    assert saved["opencv"]["bad2_valid"] == pytest.approx(disparity_metrics(ref, gt)["bad2_valid"], abs=1e-9)
    assert saved["threads"] >= 1 and saved["holoscene"]["time_s"] > 0 and saved["opencv"]["time_s"] > 0
    # holoscene's SGM is a real matcher on this pair (measured about 3.5 % bad-2.0)
    assert saved["holoscene"]["bad2_valid"] < 0.10 and saved["holoscene"]["density"] > 0.7
    assert saved["holoscene"]["bad2_dense"] >= saved["holoscene"]["bad2_valid"] * 0.5
    assert metrics["holoscene"]["bad2_valid"] == saved["holoscene"]["bad2_valid"]


def test_floor_plane_agrees_with_the_ground_truth_fit(demo):
    out, metrics = demo
    g, gg = metrics["ground"], metrics["ground_gt"]
    assert g is not None and gg is not None and g["plane"] == "floor"
    assert abs(math.degrees(g["pitch"] - gg["pitch"])) < 0.5
    assert abs(g["height"] - gg["height"]) / gg["height"] < 0.03
    assert 0.1 < metrics["labels"]["road"] < 0.5 and metrics["labels"]["obstacle"] > 0.3
    table = (out / "metrics.md").read_text()
    assert "floor" in table and "holoscene SGM" in table and "OpenCV StereoSGBM" in table
    assert table == metrics["table"]


def test_fill_background_matches_a_naive_row_scan():
    rng = np.random.default_rng(0)
    d = rng.uniform(0, 50, (6, 15)).astype(np.float32)
    d[rng.random(d.shape) < 0.4] = np.nan
    d[2] = np.nan  # empty row stays empty
    got = fill_background(d)
    for v in range(d.shape[0]):
        idx = np.flatnonzero(np.isfinite(d[v]))
        for u in range(d.shape[1]):
            if np.isfinite(d[v, u]):
                assert got[v, u] == d[v, u]
            elif idx.size == 0:
                assert np.isnan(got[v, u])
            else:
                left, right = idx[idx < u], idx[idx > u]
                cands = ([d[v, left[-1]]] if left.size else []) + ([d[v, right[0]]] if right.size else [])
                assert got[v, u] == min(cands)


def test_cli_demo_stereo_part_prints_the_table_and_the_report(tmp_path, capsys):
    rc = main(["--threads", "1", "demo", "--out", str(tmp_path / "cli"), "--parts", "stereo", "--repeats", "1"])
    out, err = capsys.readouterr()
    assert rc == 0, err
    assert "| holoscene SGM (8 paths) |" in out and "bad-2.0 dense" in out and "1 thread(s)" in out
    assert "floor plane" in out and "pitch" in out
    assert out.strip().splitlines()[-1] == f"report: {tmp_path / 'cli' / 'report.html'}"
    assert "[demo 1/2] stereo" in err and "[demo 2/2] report" in err
    saved = json.loads((tmp_path / "cli" / "stereo" / "metrics.json").read_text())
    assert saved["threads"] == 1
    html = (tmp_path / "cli" / "report.html").read_text()
    assert 'id="stereo"' in html and 'id="street"' not in html and 'id="indoor"' not in html


def test_cli_demo_without_scikit_image(monkeypatch, tmp_path, capsys):
    import holoscene.data

    def missing():
        raise ImportError("holoscene.data.stereo_motorcycle needs scikit-image (...): pip install scikit-image")

    monkeypatch.setattr(holoscene.data, "_skimage_data", missing)
    rc = main(["demo", "--out", str(tmp_path / "x"), "--parts", "stereo", "--repeats", "1"])
    assert rc == 2 and "scikit-image" in capsys.readouterr().err


def test_demo_rejects_a_file_as_out_dir(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(OSError, match="not a directory"):
        run_stereo_demo(f)


def test_viz_images():
    from holoscene.viz import colorize_disparity, error_map, label_overlay, v_disparity_image
    from holoscene.viz.colormap import ERROR_BINS

    d = np.array([[np.nan, 0.0, 10.0]], np.float32)
    rgb = colorize_disparity(d, 0, 10)
    assert rgb.shape == (1, 3, 3) and rgb.dtype == np.uint8 and (rgb[0, 0] == 0).all()
    assert rgb[0, 1, 2] > rgb[0, 1, 0] and rgb[0, 2, 0] > rgb[0, 2, 2]  # far blue, near red
    gt = np.array([[5.0, 0.2, np.nan]], np.float32)
    em = error_map(d, gt)
    assert tuple(em[0, 0]) == (255, 255, 255)  # ground truth but no estimate
    assert tuple(em[0, 1]) == ERROR_BINS[0][2] and (em[0, 2] == 0).all()
    with pytest.raises(ValueError, match="same shape"):
        error_map(d, gt[:, :2])
    hist = np.zeros((50, 20), np.int64)
    img = v_disparity_image(hist, line=(0.2, 2.0), column_scale=3)
    assert img.shape == (50, 60, 3)
    red = (img[:, :, 0] > 100) & (img[:, :, 1] < 100)
    for v in (0, 25, 49):  # the line passes through column (d + 0.5) * scale at row v
        cols = np.flatnonzero(red[v])
        assert cols.size and abs(cols.mean() - (0.2 * v + 2.0 + 0.5) * 3) <= 1.5
    assert v_disparity_image(hist, line=(0.2, 500.0)).sum() == 0  # line outside the image: nothing drawn
    labels = np.array([[0, 1, 2]], np.uint8)
    over = label_overlay(np.full((1, 3, 3), 100, np.uint8), labels)
    assert (over[0, 0] == 100).all() and over[0, 1, 1] > 100 and over[0, 2, 0] > 100
