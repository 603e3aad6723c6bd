"""Temporal-context ablation of ``holoscene eval context``: the test detections' scores fused with their track
support (:mod:`holoscene.track.support`).

The test sequence's vehicle and pedestrian detections (the same ones the context model rescores) are lifted to
the world ground plane (``depth``: SGM, the exact disparity or the ground plane; ``ego``: wheel odometry or GT
poses) and tracked (:class:`~holoscene.track.MultiObjectTracker`); every detection gets its support
(``offline`` False: causal, only the frames so far, as the ADAS pipeline uses it; True: the track's fate over
the whole sequence); detections of other classes get the neutral 0.5. The ablation rows are the raw scores,
the context model's, the raw scores fused with the support (track alone) and the context model's fused with it
(context + track), each ``odds' = odds(score) * odds(support) ** weight`` (:func:`~holoscene.track.fuse_support`):
a detection that continues a confirmed track keeps or gains weight, a one-frame flicker loses it.
"""
from __future__ import annotations

import copy
import os
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from ..config import Config, option
from ..detect.detection import Detection
from ..track import LiftConfig, MultiObjectTracker, TrackerConfig, lift_detections, track_support
from ..track.config import DEFAULT_ACCEL_NOISE, DEFAULT_CENTRE_OFFSET, DEFAULT_INIT_SPEED
from ..track.project import BoxPredictor
from ..track.support import fuse_support

__all__ = ["ContextTrackConfig", "context_track_support", "with_support", "TRACKED_CONTEXT_CLASSES"]

#: Context classes the tracker follows ("vehicle" gathers car, van, truck and bus: it moves like a car).
TRACKED_CONTEXT_CLASSES = ("vehicle", "pedestrian")


def _as_vehicle(table: dict[str, float]) -> dict[str, float]:
    return {**table, "vehicle": table["car"]}


@dataclass
class ContextTrackConfig(Config):
    """Settings of the temporal-context rows of ``holoscene eval context``."""

    enabled: bool = option(True, doc="add the rows track and context + track (needs a street sequence with "
                                     "calib.txt, times.txt and the ego poses)")
    depth: Literal["sgm", "disp_gt", "ground"] = option("sgm", doc="depth of a box when lifting it")
    ego: Literal["odometry", "gt"] = option("odometry", doc="ego poses: wheel odometry or ground truth")
    offline: bool = option(False, doc="support from the track's fate over the whole sequence (a smoother) "
                                      "instead of the frames so far (causal)")
    weight: float = option(1.0, gt=0, doc="exponent of the support's odds in the fused score")
    tracker: TrackerConfig = field(default_factory=lambda: TrackerConfig(
        categories=list(TRACKED_CONTEXT_CLASSES), accel_noise=_as_vehicle(DEFAULT_ACCEL_NOISE),
        init_speed=_as_vehicle(DEFAULT_INIT_SPEED)))
    lift: LiftConfig = field(default_factory=lambda: LiftConfig(centre_offset=_as_vehicle(DEFAULT_CENTRE_OFFSET)))


def context_track_support(seq_dir: str | os.PathLike, frames: list[list[Detection]],
                          cfg: ContextTrackConfig) -> list[np.ndarray]:
    """Per frame of the street sequence ``seq_dir``, the track support of each of ``frames[k]`` (module
    docstring); 0.5 for the classes not tracked."""
    from .track_street import StreetSequence, TrackStreetConfig

    seq = StreetSequence(seq_dir, TrackStreetConfig(depth=cfg.depth, ego=cfg.ego, tracker=cfg.tracker,
                                                    lift=cfg.lift, overlays=False, datmo=False,
                                                    max_frames=len(frames)))
    if len(seq.names) < len(frames):
        raise ValueError(f"{seq_dir}: {len(seq.names)} images for {len(frames)} labelled frames")
    tracker = MultiObjectTracker(cfg.tracker)
    keep = set(cfg.tracker.categories)
    picked, runs = [], []
    for k, dets in enumerate(frames):
        idx = [j for j, d in enumerate(dets) if d.category in keep]
        sub = [dets[j] for j in idx]
        lifted = lift_detections(sub, seq.camera, seq.poses[k], seq.disparity(k) if sub else None, cfg.lift)
        runs.append(tracker.update(lifted, float(seq.timestamps[k]), BoxPredictor(seq.camera, seq.poses[k])))
        picked.append(idx)
    out = []
    for dets, idx, sup in zip(frames, picked, track_support(runs, cfg.tracker.birth_hits, offline=cfg.offline)):
        s = np.full(len(dets), 0.5)
        s[idx] = sup
        out.append(s)
    return out


def with_support(frames: list[list[Detection]], support: list[np.ndarray], weight: float = 1.0) -> list[list[Detection]]:
    """Copies of the detections with their scores fused with their support (kept as they are at the neutral
    0.5, bit for bit; detections beyond the support, the context model's split hypotheses, kept as they are)."""
    out = []
    for dets, sup in zip(frames, support):
        row = []
        for d, s in zip(dets, sup.tolist()):
            if s != 0.5:
                d = copy.copy(d)
                d.score = fuse_support(d.score, s, weight)
            row.append(d)
        out.append(row + list(dets[len(row):]))
    return out
