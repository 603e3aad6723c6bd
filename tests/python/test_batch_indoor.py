"""holoscene batch indoor on dask.distributed: a LocalCluster and a scheduler + worker started as separate
processes; a broken sequence is reported while the others finish; outputs and rows equal the serial run; the
F1 columns are the scores of the written graph against the sequence's GT graph."""
from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import pytest

pytest.importorskip("distributed")

from holoscene.cli import main  # noqa: E402
from holoscene.pipelines.batch import run_batch_indoor, run_one  # noqa: E402
from holoscene.pipelines.batch_indoor import INDOOR_COLUMNS  # noqa: E402
from holoscene.pipelines.eval_scenegraph import observed_objects, restrict_graph, run_eval_scenegraph  # noqa: E402
from holoscene.pipelines.indoor import IndoorConfig  # noqa: E402
from holoscene.scenegraph.evaluate import evaluate_graph  # noqa: E402
from holoscene.scenegraph.model import SceneGraph  # noqa: E402
from holoscene.sim.indoor import generate_indoor  # noqa: E402

FRAMES = 6
CFG = IndoorConfig().updated({"scenegraph.max_frames": FRAMES})
SAME_FILES = ("graph.json", "rooms.json", "queries.json", "scene.bt", "indoor_config.yaml")
TIMING = ("ms_per_frame", "cpu_ms_per_frame", "ms_scenegraph", "ms_octomap", "out")


@pytest.fixture(scope="module")
def seqs(tmp_path_factory) -> list[Path]:
    root = tmp_path_factory.mktemp("indoor_seqs")
    out = []
    for seed, rooms in ((41, ["office"]), (42, ["office", "conference_room"])):
        d = root / f"indoor{seed}"
        generate_indoor(d, rooms, FRAMES, seed=seed, progress=False)
        out.append(d)
    broken = root / "broken"
    shutil.copytree(out[0], broken)
    (broken / "intrinsics.json").write_text('{"fx": ')  # a truncated intrinsics file
    return [out[0], broken, out[1]]


@pytest.fixture(scope="module")
def serial(seqs, tmp_path_factory):
    out = tmp_path_factory.mktemp("indoor_serial")
    return out, run_batch_indoor(seqs, out, CFG, serial=True, progress=False)


def _check_rows(rows, seqs) -> None:
    assert [r["sequence"] for r in rows] == [str(s) for s in seqs]
    assert [r["status"] for r in rows] == ["ok", "failed", "ok"]
    assert "intrinsics" in rows[1]["error"]
    for r in rows:
        assert set(r) == set(INDOOR_COLUMNS)
    for r, seq in zip(rows, seqs):
        if r["status"] != "ok":
            continue
        out = Path(r["out"])
        graph = SceneGraph.load(out / "graph.json")
        summary = json.loads((out / "summary.json").read_text())
        assert int(r["frames"]) == summary["frames"] == FRAMES
        assert (int(r["objects"]), int(r["rooms"]), int(r["relations"])) == \
            (len(graph.objects), len(graph.rooms), len(graph.relations))
        assert int(r["objects"]) > 0 and int(r["occupied_voxels"]) == summary["octomap"]["occupied_voxels"]
        gt = SceneGraph.load(seq / "gt_graph.json")
        m = evaluate_graph(graph, gt)
        assert float(r["object_f1"]) == m["object"]["f1"] and float(r["relation_f1"]) == m["relation"]["f1"]
        seen = observed_objects(seq, [p.stem for p in sorted((seq / "rgb").glob("*.png"))][:FRAMES])
        assert float(r["object_f1_observed"]) == evaluate_graph(graph, restrict_graph(gt, seen))["object"]["f1"]
        assert float(r["object_f1_observed"]) > 0


def _same_as_serial(rows, serial_rows) -> None:
    for r, s in zip(rows, serial_rows):
        assert {k: str(v) for k, v in r.items() if k not in TIMING} == \
            {k: str(v) for k, v in s.items() if k not in TIMING}
        if r["status"] != "ok":
            continue
        a, b = Path(r["out"]), Path(s["out"])
        for f in SAME_FILES:
            assert (a / f).read_bytes() == (b / f).read_bytes(), f
        sa, sb = (json.loads((d / "summary.json").read_text()) for d in (a, b))
        for d in (sa, sb):
            for k in ("timing_s", "total_s", "ms_per_frame_by_stage", "ms_per_frame", "ms_per_frame_total",
                      "ms_per_frame_tags"):
                d.pop(k)
            d["octomap"].pop("insert_s")  # the background mapper's insertion time
        assert sa == sb


def test_serial_reports_failure(serial, seqs):
    out, res = serial
    _check_rows(res.rows, seqs)
    with open(out / "batch.csv") as fh:
        _check_rows(list(csv.DictReader(fh)), seqs)
    page = (out / "batch.html").read_text()
    assert "holoscene batch indoor" in page and "indoor41" in page and "2 of 3" in page


def test_local_cluster_cli(seqs, serial, tmp_path):
    out = tmp_path / "b"
    rc = main(["batch", "indoor", *map(str, seqs), "--out", str(out), "--workers", "2", "--max-frames", str(FRAMES),
               "--no-progress"])
    assert rc == 1  # partial failure
    with open(out / "batch.csv") as fh:
        rows = list(csv.DictReader(fh))
    _check_rows(rows, seqs)
    assert IndoorConfig.load(out / "batch_config.yaml") == CFG
    _same_as_serial(rows, serial[1].rows)


def test_external_scheduler_and_worker(seqs, serial, tmp_path, dask_processes):
    res = run_batch_indoor(seqs, tmp_path / "b", CFG, scheduler=dask_processes, progress=False)
    _check_rows(res.rows, seqs)
    _same_as_serial(res.rows, serial[1].rows)


def test_all_ok_exit_zero_and_bad_arguments(seqs, tmp_path):
    assert main(["batch", "indoor", str(seqs[0]), "--out", str(tmp_path / "o"), "--serial", "--max-frames", "2",
                 "--no-progress"]) == 0
    assert main(["batch", "indoor", str(seqs[0]), "--out", str(tmp_path / "o"), "--workers", "0"]) == 2
    assert main(["batch", "indoor", str(seqs[0]), "--out", str(tmp_path / "o"), "--workers", "100000"]) == 2
    with pytest.raises(ValueError, match="seq_dirs"):
        run_batch_indoor([], tmp_path, CFG)


def test_odometry_poses_scored_like_eval_scenegraph(seqs, tmp_path):
    """With RGB-D odometry poses the graph is aligned to the GT trajectory before scoring, as in
    `holoscene eval scenegraph --no-gt-poses` (its `full` variant is this pipeline's graph)."""
    cfg = CFG.updated({"scenegraph.poses": "rgbd"})
    row = run_one(str(seqs[0]), str(tmp_path / "o"), cfg)
    assert row["status"] == "ok", row["error"]
    m = run_eval_scenegraph(seqs[0], config=cfg.scenegraph, gt_poses=False, progress=False)
    assert m["pose_source"] == "rgbd_odometry"
    assert (row["object_f1"], row["relation_f1"]) == (m["full"]["object"]["f1"], m["full"]["relation"]["f1"])
    assert row["object_f1_observed"] == m["observed"]["full"]["object"]["f1"]
