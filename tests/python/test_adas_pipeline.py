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
    """With a permissive free threshold some object detections stand in 'free' cells and lose score (the
    contact rule: the footprint rule finds none on this short street)."""
    s = run_adas(seq, tmp_path, AdasConfig(max_frames=2, free_threshold=0.49, free_radius=0, context=False,
                                           feedback="contact"), progress=False)
    recs = [r for k in range(2) for r in json.loads((tmp_path / "frames" / f"{k:06d}.json").read_text())]
    sup = [r for r in recs if r["suppressed"]]
    assert s["suppressed"] == len(sup)
    assert all(r["category"] in ("pedestrian", "vehicle") for r in sup)
    assert all(r["score"] == pytest.approx(0.2 * r["score_raw"]) for r in sup)
    assert all(r["score"] == r["score_raw"] for r in recs if not r["suppressed"])  # context off


def test_shipped_context_model_is_tracked():
    """The model the package loads is the committed file (it ships in the wheel, also when installed)."""
    assert DEFAULT_CONTEXT_MODEL.is_file()
    root = Path(__file__).resolve().parents[2]
    rel = Path("python/holoscene/context/models") / DEFAULT_CONTEXT_MODEL.name
    out = subprocess.run(["git", "ls-files", "--error-unmatch", str(rel)], cwd=root, capture_output=True)
    assert out.returncode == 0, "the default context model must be committed (it ships in the wheel)"
    assert (root / rel).read_bytes() == DEFAULT_CONTEXT_MODEL.read_bytes()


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


# ---- tracking inside the pipeline ----------------------------------------------------------------------
def _iou(a, b) -> float:
    w = min(a[2], b[2]) - max(a[0], b[0])
    h = min(a[3], b[3]) - max(a[1], b[1])
    inter = max(w, 0.0) * max(h, 0.0)
    return inter / ((a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter)


_GT_CLASS = {"car": "vehicle", "van": "vehicle", "truck": "vehicle", "pedestrian": "pedestrian"}


def test_track_ids_stable_for_gt_objects(seq, run):
    """Detections matched (IoU >= 0.5) to the same simulator object carry one track id; the tracker confirms
    after birth_hits frames, so the 4-frame sequence must show an id on >= 2 consecutive frames."""
    out, s = run
    ids_of_gt: dict = {}
    for k in range(4):
        recs = json.loads((out / "frames" / f"{k:06d}.json").read_text())
        lab = json.loads((seq / "labels" / f"{k:06d}.json").read_text())
        gts = [(o["id"], _GT_CLASS[o["class"]], o.get("box_visible") or o["box"]) for o in lab["objects"]
               if o["class"] in _GT_CLASS]
        frame_ids = []
        for r in recs:
            assert "track_id" in r
            if r["category"] not in ("pedestrian", "vehicle"):
                assert r["track_id"] is None  # regions are not tracked
                continue
            if r["track_id"] is None:
                continue
            frame_ids.append(r["track_id"])
            best = max(gts, key=lambda g: _iou(r["box"], g[2]) if g[1] == r["category"] else -1.0, default=None)
            if best is not None and best[1] == r["category"] and _iou(r["box"], best[2]) >= 0.5:
                ids_of_gt.setdefault(best[0], []).append((k, r["track_id"]))
        assert len(frame_ids) == len(set(frame_ids))  # one detection per track and frame
    assert ids_of_gt, "no tracked detection matched a GT object"
    assert s["tracks"] >= 1
    for gid, seen in ids_of_gt.items():
        assert len({tid for _, tid in seen}) == 1, f"GT object {gid} changed track id: {seen}"
    frames = max((sorted(k for k, _ in seen) for seen in ids_of_gt.values()), key=len)
    assert len(frames) >= 2 and all(b == a + 1 for a, b in zip(frames, frames[1:]))


def test_tracks_json_matches_frame_records(run):
    from holoscene.track import read_tracks

    out, s = run
    assert s["timing"]["track"]["ms_per_frame"] > 0 and s["timing"]["lift"]["ms_per_frame"] > 0
    for k in range(4):
        raw = json.loads((out / "tracks" / f"{k:06d}.json").read_text())
        assert raw["format"] == "holoscene.tracks" and raw["version"] == 1 and raw["frame"] == k
        assert raw["frame_id"] == "icp"
        frame, _, tracks = read_tracks(out / "tracks" / f"{k:06d}.json")
        assert frame == k
        recs = json.loads((out / "frames" / f"{k:06d}.json").read_text())
        by_det = {t.detection: t for t in tracks if t.detection >= 0}
        for j, r in enumerate(recs):
            if r["track_id"] is not None:
                t = by_det[j]  # the track the detection updated is reported with its index
                assert t.id == r["track_id"] and t.category == r["category"]
                assert t.box == pytest.approx(r["box"], abs=0.01)
                assert np.isfinite(t.position).all() and np.isfinite(t.velocity).all()
                assert t.hits >= 2 and t.misses == 0   # confirmed: birth_score 1.2 needs two hits at least
        for t in tracks:
            assert t.detection < 0 or recs[t.detection]["track_id"] == t.id


def test_track_support_fusion_and_switch_off(seq, tmp_path):
    from holoscene.track.support import fuse_support

    on = run_adas(seq, tmp_path / "on", AdasConfig(max_frames=3, track_support=True), progress=False)
    recs = [r for k in range(3) for r in json.loads((tmp_path / "on" / "frames" / f"{k:06d}.json").read_text())]
    assert on["detections"] == len(recs)
    for r in recs:
        base = r["score_context"] * (AdasConfig().suppression if r["suppressed"] else 1.0)
        assert r["score"] == pytest.approx(fuse_support(base, r["track_support"]), abs=1e-4)  # support rounded
        assert 0.0 <= r["track_support"] <= 1.0
    assert any(r["track_support"] != 0.5 for r in recs)  # tracked detections get evidence either way
    off = run_adas(seq, tmp_path / "off", AdasConfig(max_frames=1, track=False), progress=False)
    assert off["tracks"] is None and not (tmp_path / "off" / "tracks").exists()
    assert all("track_id" not in r for r in json.loads((tmp_path / "off" / "frames" / "000000.json").read_text()))
