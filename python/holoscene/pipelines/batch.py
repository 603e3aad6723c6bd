"""Batch runs of a pipeline over many sequences on Dask (``holoscene batch adas|indoor SEQ_DIRS... --out OUT``).

Every sequence is one task (:func:`run_one`) that runs :func:`~holoscene.pipelines.adas.run_adas` (``adas``) or
:func:`~holoscene.pipelines.indoor.run_indoor` (``indoor``, row: :mod:`.batch_indoor`) into
``OUT/<sequence name>/`` (names made unique by a ``-2``, ``-3`` ... suffix when two sequences share one). The
tasks run on a ``dask.distributed`` cluster: a ``LocalCluster`` of ``workers`` single-threaded worker processes
by default, or the existing cluster behind ``scheduler`` (an address such as ``tcp://127.0.0.1:8786``; its
workers must be able to import holoscene and read/write the paths given). With ``serial=True`` the same tasks
run in this process one after the other (the reference the batch results must equal, and the overhead
baseline).

A failing sequence does not stop the others: its row has ``status`` ``failed`` and the error (exception type
and message; a worker that died is reported too). The rows of all sequences (input order) go to
``OUT/batch.csv`` and ``OUT/batch.html`` (one table; adas: status, frames, ms per frame, per-stage ms per frame,
detections, suppressed, fused-grid agreement, mean AP raw / final, error; indoor: :data:`.batch_indoor.INDOOR_COLUMNS`),
``OUT/batch.json`` (rows + wall time), and the config used to ``OUT/batch_config.yaml``. Each task's outputs
are the serial run's, byte for byte, except the timings in ``summary.json``.
"""
from __future__ import annotations

import csv
import html
import io
import json
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from .adas import STAGES, AdasConfig
from .batch_indoor import INDOOR_COLUMNS, run_indoor_one
from .indoor import IndoorConfig

__all__ = ["BatchResult", "run_batch", "run_batch_adas", "run_batch_indoor", "run_one", "warm_worker",
           "output_names", "COLUMNS", "PIPELINES"]

COLUMNS = (["sequence", "status", "frames", "ms_per_frame", "cpu_ms_per_frame"] + [f"ms_{s}" for s in STAGES]
           + ["detections", "suppressed", "grid_agreement", "mean_ap_raw", "mean_ap_final", "out", "error"])
#: pipeline -> (its config class, its table's columns)
MAX_WORKERS = 256  #: a LocalCluster larger than this is a typo, not a machine (each worker is a process)
PIPELINES = {"adas": (AdasConfig, COLUMNS), "indoor": (IndoorConfig, INDOOR_COLUMNS)}


@dataclass
class BatchResult:
    """Outcome of a batch: one metrics row per sequence, the wall time and the table files written."""
    rows: list[dict]  #: one per sequence, input order (keys: :data:`COLUMNS`)
    wall_s: float  #: wall time of all tasks (cluster start excluded)
    paths: dict[str, Path]

    @property
    def failed(self) -> list[dict]:
        """The rows of the sequences that did not finish (status other than ok)."""
        return [r for r in self.rows if r["status"] != "ok"]


def output_names(seq_dirs: list[str]) -> list[str]:
    """Output folder per sequence: its directory name, made unique by -2, -3 ... in input order."""
    seen: dict[str, int] = {}
    out = []
    for s in seq_dirs:
        base = Path(os.fspath(s)).resolve().name or "sequence"
        seen[base] = seen.get(base, 0) + 1
        out.append(base if seen[base] == 1 else f"{base}-{seen[base]}")
    return out


def _row(seq: str, out: Path, summary: dict | None, error: str | None) -> dict:
    row = {c: "" for c in COLUMNS}
    row.update(sequence=str(seq), out=str(out), status="ok" if error is None else "failed", error=error or "")
    if summary is not None:
        m = summary.get("metrics", {})
        row.update(frames=summary["frames"], ms_per_frame=summary["ms_per_frame"],
                   cpu_ms_per_frame=summary["cpu_ms_per_frame"], detections=summary["detections"],
                   suppressed=summary["suppressed"],
                   grid_agreement=m.get("grid", {}).get("agreement", ""),
                   mean_ap_raw=m.get("detection", {}).get("mean_ap_raw", ""),
                   mean_ap_final=m.get("detection", {}).get("mean_ap_final", ""))
        for s in STAGES:
            row[f"ms_{s}"] = summary["timing"][s]["ms_per_frame"]
    return row


def run_one(seq_dir: str, out_dir: str, config: AdasConfig | IndoorConfig) -> dict:
    """One task: the pipeline of ``config`` (ADAS or indoor) on ``seq_dir`` into ``out_dir``; any error becomes a
    failed row."""
    if isinstance(config, IndoorConfig):
        return run_indoor_one(seq_dir, out_dir, config)
    from .adas import run_adas

    try:
        summary = run_adas(seq_dir, out_dir, config, progress=False)
    except Exception as exc:  # noqa: BLE001  (a batch reports every failure and goes on)
        return _row(seq_dir, Path(out_dir), None, f"{type(exc).__name__}: {exc}")
    return _row(seq_dir, Path(out_dir), summary, None)


def warm_worker(threads: int | None, pipeline: str = "adas") -> int:
    """Run once on every worker before the tasks: import the pipeline (a fresh worker process pays the imports
    once, not inside the first task's time) and, on a LocalCluster of single-threaded workers, use one
    holoscene / OpenCV thread per worker so that the processes do not oversubscribe the cores."""
    import holoscene

    if pipeline == "indoor":
        from . import batch_indoor, eval_scenegraph, indoor  # noqa: F401
        from ..scenegraph import evaluate, priors, query  # noqa: F401  (what run_indoor imports)

        priors.default_priors()
    else:
        from . import adas  # noqa: F401
        from .. import context, detect, grid, registration, stereo, viz  # noqa: F401  (what run_adas imports)
        from ..detect import hog, stixels, vehicle  # noqa: F401
        from ..sim import detector  # noqa: F401

    if threads is not None:
        import cv2

        holoscene.set_num_threads(threads)
        cv2.setNumThreads(threads)
    return holoscene.get_num_threads()


def _client(scheduler: str | None, workers: int | None):
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise OSError("scheduler: the batch command needs dask.distributed: pip install 'holoscene[batch]' "
                      "(or pip install 'dask[distributed]')") from None
    import logging

    if scheduler is not None:
        try:
            return Client(scheduler, timeout="10s"), None
        except (OSError, TimeoutError) as exc:
            raise OSError(f"scheduler: cannot connect to the Dask scheduler at {scheduler!r}: {exc}") from None
        except ValueError as exc:  # a malformed address ("missing port number ...")
            raise ValueError(f"scheduler: {scheduler!r} is no Dask scheduler address: {exc}") from None
    cluster = LocalCluster(n_workers=workers or 2, threads_per_worker=1, processes=True, dashboard_address=None,
                           silence_logs=logging.ERROR)
    return Client(cluster), cluster


def _progress(n: int, enabled: bool, pipeline: str):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=n, desc=f"batch {pipeline}", unit="seq", file=sys.stderr, leave=False)


def _failed_row(columns: list[str], seq: str, out: str, error: str) -> dict:
    row = {c: "" for c in columns}
    row.update(sequence=str(seq), out=str(out), status="failed", error=error)
    return row


def _write_tables(out: Path, rows: list[dict], wall_s: float, workers: str, pipeline: str, cfg) -> dict[str, Path]:
    """The tables and the config, all four or none (each sequence's own folder is all or nothing already)."""
    from ..io.atomic import atomic_files

    columns = PIPELINES[pipeline][1]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    paths = {"csv": out / "batch.csv", "html": out / "batch.html", "json": out / "batch.json"}
    ok = sum(r["status"] == "ok" for r in rows)
    head = "".join(f"<th>{html.escape(c)}</th>" for c in columns)
    body = "".join("<tr class='{}'>".format(html.escape(r["status"]))
                   + "".join(f"<td>{html.escape(str(r[c]))}</td>" for c in columns) + "</tr>\n" for r in rows)
    page = (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>holoscene batch {pipeline}</title><style>"
            "body{font-family:sans-serif;margin:1em}table{border-collapse:collapse;font-size:13px}"
            "td,th{border:1px solid #bbb;padding:3px 6px;text-align:right}td:first-child{text-align:left}"
            "tr.failed{background:#fdd}th{background:#eee}</style></head><body>"
            f"<h1>holoscene batch {pipeline}</h1><p>{ok} of {len(rows)} sequences ok, wall time {wall_s:.1f} s, "
            f"{html.escape(workers)}.</p><table><tr>{head}</tr>\n{body}</table></body></html>\n")
    table = json.dumps({"rows": rows, "wall_s": round(wall_s, 3), "workers": workers}, indent=1) + "\n"
    with atomic_files(out / "batch_config.yaml", *paths.values()) as (cfg_tmp, csv_tmp, html_tmp, json_tmp):
        cfg.dump(cfg_tmp)
        csv_tmp.write_bytes(buf.getvalue().encode())
        html_tmp.write_bytes(page.encode())
        json_tmp.write_bytes(table.encode())
    return paths


def run_batch(pipeline: str, seq_dirs, out_dir: str | os.PathLike, config=None, *, scheduler: str | None = None,
              workers: int | None = None, serial: bool = False, progress: bool = True) -> BatchResult:
    """Run ``pipeline`` (``adas`` or ``indoor``) on every sequence of ``seq_dirs`` (see the module docstring)."""
    if pipeline not in PIPELINES:
        raise ValueError(f"pipeline: expected one of {list(PIPELINES)}, got {pipeline!r}")
    config_cls, columns = PIPELINES[pipeline]
    seqs = [os.fspath(s) for s in seq_dirs]
    if not seqs:
        raise ValueError("seq_dirs: give at least one sequence directory")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or not 1 <= workers <= MAX_WORKERS):
        raise ValueError(f"workers must be an integer in [1, {MAX_WORKERS}], got {workers!r}")
    if serial and scheduler is not None:
        raise ValueError("scheduler: a serial run uses no scheduler")
    if config is not None and not isinstance(config, config_cls):
        raise ValueError(f"config must be an {config_cls.__name__}, got {type(config).__name__}")
    cfg = (config or config_cls()).validate()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    outs = [str(out / n) for n in output_names(seqs)]
    bar = _progress(len(seqs), progress, pipeline)
    rows: list[dict | None] = [None] * len(seqs)
    if serial:
        where = "serial (this process)"
        t0 = time.perf_counter()
        for i, (s, o) in enumerate(zip(seqs, outs)):
            rows[i] = run_one(s, o, cfg)
            if bar is not None:
                bar.update(1)
        wall = time.perf_counter() - t0
    else:
        client, cluster = _client(scheduler, workers)
        try:
            client.run(warm_worker, None if scheduler else 1, pipeline)
            n_workers = len(client.scheduler_info().get("workers", {}))
            where = f"Dask {'scheduler ' + scheduler if scheduler else 'LocalCluster'}, {n_workers} worker(s)"
            from distributed import as_completed

            t0 = time.perf_counter()
            futures = {client.submit(run_one, s, o, cfg, key=f"{pipeline}-{i}-{Path(o).name}", pure=False): i
                       for i, (s, o) in enumerate(zip(seqs, outs))}
            for fut in as_completed(list(futures)):
                i = futures[fut]
                try:
                    rows[i] = fut.result()
                except Exception as exc:  # noqa: BLE001  (a worker died or the task could not run)
                    rows[i] = _failed_row(columns, seqs[i], outs[i], f"{type(exc).__name__}: {exc}")
                if bar is not None:
                    bar.update(1)
            wall = time.perf_counter() - t0
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    if bar is not None:
        bar.close()
    done = [r for r in rows if r is not None]
    paths = _write_tables(out, done, wall, where, pipeline, cfg)
    return BatchResult(done, wall, paths)


def run_batch_adas(seq_dirs, out_dir: str | os.PathLike, config: AdasConfig | None = None, **kwargs) -> BatchResult:
    """:func:`run_batch` of the ADAS pipeline (keyword arguments: ``scheduler``, ``workers``, ``serial``,
    ``progress``)."""
    return run_batch("adas", seq_dirs, out_dir, config, **kwargs)


def run_batch_indoor(seq_dirs, out_dir: str | os.PathLike, config: IndoorConfig | None = None,
                     **kwargs) -> BatchResult:
    """:func:`run_batch` of the indoor pipeline (same keyword arguments as :func:`run_batch_adas`)."""
    return run_batch("indoor", seq_dirs, out_dir, config, **kwargs)
