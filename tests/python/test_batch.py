"""holoscene batch adas on dask.distributed: a LocalCluster and a scheduler + worker started as separate
processes; a broken sequence is reported while the others finish; results equal the serial run."""
from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import pytest

pytest.importorskip("distributed")

from holoscene.cli import main  # noqa: E402
from holoscene.pipelines.adas import AdasConfig  # noqa: E402
from holoscene.pipelines.batch import run_batch, run_batch_adas  # noqa: E402
from holoscene.sim.street import StreetConfig, generate_street  # noqa: E402

CFG = AdasConfig(max_frames=2)


@pytest.fixture(scope="module")
def seqs(tmp_path_factory) -> list[Path]:
    root = tmp_path_factory.mktemp("seqs")
    out = []
    for seed in (211, 212):
        d = root / f"street{seed}"
        generate_street(d, StreetConfig(frames=2, seed=seed).updated({"camera.width": 320, "camera.height": 180}),
                        progress=False)
        out.append(d)
    broken = root / "broken"
    shutil.copytree(out[0], broken)
    (broken / "laser.carmen.log").write_text("FLASER 3 1.0 2.0\n")  # a truncated, malformed log
    return [out[0], broken, out[1]]


@pytest.fixture(scope="module")
def serial(seqs, tmp_path_factory):
    out = tmp_path_factory.mktemp("serial")
    return out, run_batch_adas(seqs, out, CFG, serial=True, progress=False)


def _same_as_serial(out: Path, serial_out: Path, names=("street211", "street212")) -> None:
    for n in names:
        a, b = out / n, serial_out / n
        files = sorted(p.relative_to(b) for p in (b / "frames").iterdir())
        assert files and files == sorted(p.relative_to(a) for p in (a / "frames").iterdir())
        for f in files:
            assert (a / f).read_bytes() == (b / f).read_bytes(), f
        sa, sb = (json.loads((d / "summary.json").read_text()) for d in (a, b))
        for s in (sa, sb):
            s.pop("timing"), s.pop("ms_per_frame"), s.pop("cpu_ms_per_frame")
        assert sa == sb


def _check_rows(rows, seqs) -> None:
    assert [r["sequence"] for r in rows] == [str(s) for s in seqs]
    assert [r["status"] for r in rows] == ["ok", "failed", "ok"]
    assert "laser" in rows[1]["error"] or "FLASER" in rows[1]["error"]
    assert all(int(r["frames"]) == 2 for r in rows if r["status"] == "ok")


def test_serial_reports_failure(serial, seqs):
    out, res = serial
    _check_rows(res.rows, seqs)
    with open(out / "batch.csv") as fh:
        _check_rows(list(csv.DictReader(fh)), seqs)
    page = (out / "batch.html").read_text()
    assert "street211" in page and "failed" in page and "1 of 3" not in page and "2 of 3" in page


def test_local_cluster_cli(seqs, serial, tmp_path):
    out = tmp_path / "b"
    rc = main(["batch", "adas", *map(str, seqs), "--out", str(out), "--workers", "2", "--max-frames", "2",
               "--no-progress"])
    assert rc == 1  # partial failure
    with open(out / "batch.csv") as fh:
        _check_rows(list(csv.DictReader(fh)), seqs)
    assert (out / "batch_config.yaml").is_file() and (out / "batch.html").is_file()
    _same_as_serial(out, serial[0])


def test_all_ok_exit_zero(seqs, tmp_path):
    rc = main(["batch", "adas", str(seqs[0]), "--out", str(tmp_path), "--serial", "--max-frames", "1",
               "--no-progress"])
    assert rc == 0


def test_external_scheduler_and_worker(seqs, serial, tmp_path, dask_processes):
    """A scheduler and a worker started as separate `dask scheduler` / `dask worker` processes."""
    out = tmp_path / "b"
    res = run_batch_adas(seqs, out, CFG, scheduler=dask_processes, progress=False)
    _check_rows(res.rows, seqs)
    _same_as_serial(out, serial[0])


def test_bad_arguments(seqs, tmp_path):
    with pytest.raises(ValueError, match="workers"):
        run_batch_adas(seqs, tmp_path, CFG, workers=0)
    with pytest.raises(ValueError, match="workers"):  # would start 100000 worker processes
        run_batch_adas(seqs, tmp_path / "w", CFG, workers=100000)
    with pytest.raises(ValueError, match="seq_dirs"):
        run_batch_adas([], tmp_path, CFG)
    with pytest.raises(OSError, match="scheduler"):
        run_batch_adas(seqs[:1], tmp_path, CFG, scheduler="tcp://127.0.0.1:1")
    with pytest.raises(ValueError, match="scheduler: 'garbage'"):  # no port
        run_batch_adas(seqs[:1], tmp_path, CFG, scheduler="garbage")
    with pytest.raises(ValueError, match="pipeline"):
        run_batch("stereo", seqs, tmp_path)
    with pytest.raises(ValueError, match="IndoorConfig"):
        run_batch("indoor", seqs, tmp_path, CFG)
