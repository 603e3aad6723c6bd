"""The real detectors' side of ``holoscene eval context --detector real``: the ADAS pipeline's detectors on a
labelled street sequence (HOG pedestrians around the stereo hypotheses, the bag-of-words vehicle classifier on
the stereo vehicle hypotheses, the learned scene regions; :func:`~holoscene.pipelines.adas.run_adas` with the
context model and the tracker off), their raw scores (``score_raw`` of ``frames/NNNNNN.json``), and the ground
truth as ``holoscene eval detect`` scores them (pedestrians shorter than the HOG's smallest person, more than
half occluded or truncated are don't-care; vehicles under 20 px high too) plus the region classes' boxes.
"""
from __future__ import annotations

import dataclasses
import json
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from ..config import Config, option
from ..context.scenes import STREET_CLASS_MAP
from ..detect.detection import Detection, detections_from_json
from ..detect.evaluate import GroundTruthBox
from ..detect.hog import HOGConfig
from ..io.jsonfile import read_json

__all__ = ["RealDetectorConfig", "real_detections", "real_ground_truth", "read_frame_detections"]

OBJECTS = ("pedestrian", "vehicle")
_ADAS_KEYS = ("score_raw", "score_context", "suppressed", "track_id", "track_support", "box_context")


@dataclass
class RealDetectorConfig(Config):
    """How ``--detector real`` runs the ADAS pipeline's detectors."""

    region_source: Literal["learned", "labels"] = option(
        "learned", doc="scene regions: the learned region classifier, or the simulated detector on labels/")
    hog_threshold: float = option(0.0, doc="raw HOG score a pedestrian needs (0: as holoscene eval detect)")
    hog_low_threshold: float | None = option(
        None, doc="raw HOG score a geometry-consistent pedestrian needs (null: the pipeline's pedestrians "
                  "config, -0.5); lower = more permissive candidates for the context to re-rank")
    vehicle_threshold: float = option(0.0, ge=0, le=1, doc="vehicle classifier score a hypothesis needs")
    max_occlusion: float = option(0.5, ge=0, le=1, doc="GT pedestrians/vehicles more occluded are don't-care")
    cache: str | None = option(None, doc="keep the pipeline's output in CACHE/<sequence name> and reuse it when "
                                         "it is there (null: a temporary folder; the cache does not record the "
                                         "thresholds: one cache folder per detector setting)")


def read_frame_detections(path: str | os.PathLike) -> list[Detection]:
    """One frame's detection JSON; a record with ``score_raw`` (``holoscene adas`` output) gets that score."""
    p = Path(path)
    rows = read_json(p, "detections")
    if isinstance(rows, list):  # the pipeline's own fields (scores after each stage, flags, track) are dropped
        rows = [{**{k: v for k, v in r.items() if k not in _ADAS_KEYS}, "score": r["score_raw"]}
                if isinstance(r, dict) and "score_raw" in r else r for r in rows]
    return detections_from_json(json.dumps(rows), str(p))


def _adas_folder(seq_dir: Path, cfg: RealDetectorConfig, out: Path, max_frames: int | None) -> Path:
    from .adas import AdasConfig, run_adas

    acfg = AdasConfig(max_frames=max_frames, context=False, track=False, region_source=cfg.region_source,
                      hog_threshold=cfg.hog_threshold, vehicle_threshold=cfg.vehicle_threshold)
    if cfg.hog_low_threshold is not None:
        acfg.pedestrians = dataclasses.replace(acfg.pedestrians, low_threshold=cfg.hog_low_threshold)
    run_adas(seq_dir, out, acfg, progress=False)
    return out / "frames"


def real_detections(seq_dir: str | os.PathLike, names: list[str], cfg: RealDetectorConfig,
                    max_frames: int | None = None, detections_dir: str | os.PathLike | None = None
                    ) -> list[list[Detection]]:
    """The real detectors' raw detections (context classes) of the frames ``names`` (label file stems) of
    ``seq_dir``: read from ``detections_dir`` (``DIR/NNNNNN.json`` or a ``holoscene adas`` output folder) when
    given, else from the ADAS pipeline run on the sequence (kept in ``cfg.cache`` when set)."""
    seq = Path(seq_dir)
    if detections_dir is not None:
        d = Path(detections_dir)
        folder = d / "frames" if (d / "frames").is_dir() else d
        return _read(folder, names)
    if cfg.cache is not None:
        out = Path(cfg.cache) / seq.resolve().name
        folder = out / "frames"
        if not all((folder / f"{n}.json").is_file() for n in names):
            _adas_folder(seq, cfg, out, max_frames)
        return _read(folder, names)
    with tempfile.TemporaryDirectory(prefix="ctx_real_") as tmp:
        return _read(_adas_folder(seq, cfg, Path(tmp), max_frames), names)


def _read(folder: Path, names: list[str]) -> list[list[Detection]]:
    out = []
    for n in names:
        dets = read_frame_detections(folder / f"{n}.json")
        out.append([Detection(STREET_CLASS_MAP.get(d.category, d.category), d.score, d.box, source=d.source)
                    for d in dets])
    return out


def real_ground_truth(labels: dict, region_gt: list[GroundTruthBox], cfg: RealDetectorConfig,
                      hog: HOGConfig | None = None) -> list[GroundTruthBox]:
    """One frame's GT for the real detectors: pedestrians and vehicles as ``holoscene eval detect`` scores
    them, the other context classes from ``region_gt`` (the simulated-detector GT of the frame)."""
    from .eval_detect import street_ground_truth

    h = hog or HOGConfig()
    objects = street_ground_truth(labels, h.min_height, cfg.max_occlusion)
    return [g for g in region_gt if g.category not in OBJECTS] + objects
