"""The ADAS pipeline (holoscene adas) on a tiny simulated street sequence, against the simulator's GT."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from holoscene.detect.detection import Detection
from holoscene.grid import OccupancyGrid
from holoscene.pipelines.adas import AdasConfig, DEFAULT_CONTEXT_MODEL, STAGES, _contact_free, run_adas
from holoscene.sim.street import StreetConfig, generate_street
from holoscene.stereo.ground import GroundEstimate

SEED = 107  # not a development seed


@pytest.fixture(scope="module")
def seq(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("street")
    cfg = StreetConfig(frames=4, seed=SEED).updated({"camera.width": 320, "camera.height": 180})
    generate_street(d, cfg, progress=False)
    return d


@pytest.fixture(scope="module")
def run(seq, tmp_path_factory):
    out = tmp_path_factory.mktemp("adas")
    return out, run_adas(seq, out, progress=False)


def test_outputs_and_timing(run):
    out, s = run
    assert s["frames"] == 4
    assert (out / "adas_config.yaml").is_file() and (out / "summary.json").is_file()
    assert json.loads((out / "summary.json").read_text())["frames"] == 4
    for k in range(4):
        for suffix in (".json", "_grid.png", "_overlay.png"):
            assert (out / "frames" / f"{k:06d}{suffix}").is_file()
    assert set(s["timing"]) == set(STAGES)
    assert sum(v["share"] for v in s["timing"].values()) == pytest.approx(1.0, abs=1e-2)
    recs = [r for k in range(4) for r in json.loads((out / "frames" / f"{k:06d}.json").read_text())]
    assert len(recs) == s["detections"] > 0
    assert {"pedestrian", "vehicle"} & {r["category"] for r in recs}
    for r in recs:
        assert r["score"] == pytest.approx(r["score_context"] * (AdasConfig().suppression if r["suppressed"] else 1.0))
    assert any(r["score_context"] != r["score_raw"] for r in recs)  # the context model did re-weight


def test_metrics_above_floors(run):
    m = run[1]["metrics"]
    assert m["grid"]["decided"] > 1000
    assert m["grid"]["agreement"] > 0.85
    assert m["grid"]["free_accuracy"] > 0.95
    d = m["detection"]
    assert d["mean_ap_raw"] > 0.3
    assert d["mean_ap_final"] >= d["mean_ap_raw"] - 0.02  # re-weighting + feedback do not hurt


def test_deterministic(seq, run, tmp_path):
    out, _ = run
    run_adas(seq, tmp_path, AdasConfig(max_frames=2), progress=False)
    for k in range(2):
        assert (tmp_path / "frames" / f"{k:06d}.json").read_bytes() == (out / "frames" / f"{k:06d}.json").read_bytes()


def test_free_space_feedback_geometry():
    """A detection whose contact point (on the ground line) lies in free cells is flagged; occupied or
    unobserved cells, or a contact outside the grid, are not."""
    cal = {"focal": 200.0, "baseline": 0.5, "cx": 160.0, "cy": 90.0, "x_cam": 1.6}
    ground = GroundEstimate(slope=0.5, intercept=-45.0, horizon_row=90.0, inlier_fraction=1.0, votes=1)
    grid = OccupancyGrid(0.2, 50.0, 40.0, (-10.0, -20.0))
    # contact row 169.5 -> d = 39.75 -> z = 2.516 m -> x = 4.116 m, y = 0 (u = cx)
    det = Detection("pedestrian", 0.9, (150.0, 100.0, 170.0, 170.0))
    ix, iy = int((4.116 + 10.0) / 0.2), int((0.0 + 20.0) / 0.2)
    free = np.zeros(grid.shape, bool)
    assert not _contact_free(det, ground, cal, grid, free, 1)
    free[iy - 1:iy + 2, ix - 1:ix + 2] = True
    assert _contact_free(det, ground, cal, grid, free, 1)
    free[iy, ix + 1] = False  # one occupied neighbour within the radius
    assert not _contact_free(det, ground, cal, grid, free, 1)
    assert _contact_free(det, ground, cal, grid, free, 0)
    assert not _contact_free(det, None, cal, grid, free, 0)


def test_feedback_suppresses_in_run(seq, tmp_path):
    """With a permissive free threshold some object detections stand in 'free' cells and lose score."""
    s = run_adas(seq, tmp_path, AdasConfig(max_frames=2, free_threshold=0.49, free_radius=0, context=False),
                 progress=False)
    recs = [r for k in range(2) for r in json.loads((tmp_path / "frames" / f"{k:06d}.json").read_text())]
    sup = [r for r in recs if r["suppressed"]]
    assert s["suppressed"] == len(sup)
    assert all(r["category"] in ("pedestrian", "vehicle") for r in sup)
    assert all(r["score"] == pytest.approx(0.2 * r["score_raw"]) for r in sup)
    assert all(r["score"] == r["score_raw"] for r in recs if not r["suppressed"])  # context off


def test_shipped_context_model_is_tracked():
    assert DEFAULT_CONTEXT_MODEL.is_file()
    root = Path(__file__).resolve().parents[2]
    out = subprocess.run(["git", "ls-files", "--error-unmatch", str(DEFAULT_CONTEXT_MODEL.relative_to(root))],
                         cwd=root, capture_output=True)
    assert out.returncode == 0, "the default context model must be committed (it ships in the wheel)"


@pytest.mark.parametrize("missing", ["calib.txt", "laser.carmen.log", "image_3"])
def test_cli_missing_files(seq, tmp_path, missing):
    import shutil

    bad = tmp_path / "seq"
    shutil.copytree(seq, bad)
    p = bad / missing
    shutil.rmtree(p) if p.is_dir() else p.unlink()
    r = subprocess.run([sys.executable, "-m", "holoscene", "adas", str(bad), "--out", str(tmp_path / "o"),
                        "--no-progress"], capture_output=True, text=True)
    assert r.returncode == 2
    assert "seq_dir" in r.stderr and missing in r.stderr
