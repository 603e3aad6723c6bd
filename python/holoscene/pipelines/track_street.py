"""Tracking of a street sequence (``holoscene track SEQ_DIR --out OUT``).

Per frame: detections (the sequence's ``detections/NNNNNN.json`` if it has them, a directory given by
``detections``, or else the simulated detector run on the frame's labels, seeded per frame) -> depth
(``depth``: SGM on the stereo pair, the sequence's exact ``disp_gt``, or the ground plane only) -> lifted to the
world ground plane with the ego pose (``ego``: wheel odometry ``odometry.tum``, laser ICP on
``laser.carmen.log``, or the GT ``poses.tum``) -> :class:`~holoscene.track.MultiObjectTracker`.
Outputs in OUT: ``tracks/NNNNNN.json`` (:mod:`holoscene.track.io`), ``overlay/NNNNNN.png`` (ids and velocity
arrows), ``detections/NNNNNN.json`` (the detections used), ``datmo/NNNNNN.json`` (the moving-cell clusters of the
front laser and the track each belongs to, :mod:`holoscene.track.datmo`), ``static_map.pgm`` / ``.yaml`` / ``.png``
(the laser map without the moving objects, ROS map_server), ``support/NNNNNN.json`` (the track support of each
detection of ``detections/NNNNNN.json``, :func:`holoscene.track.track_support`, for the context model) and
``track_config.yaml`` (the config used).
"""
from __future__ import annotations

import json
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import cv2
import numpy as np

from ..config import Config, option
from ..detect.detection import Detection, read_detections, write_detections
from ..io.atomic import atomic_directory
from ..io.disparity import read_kitti_png
from ..io.tum import read_tum
from ..sim.sequence import write_json
from ..sim.detector import DetectorConfig, SimulatedDetector, gt_boxes_from_labels
from ..stereo import SGM, SGMConfig
from ..track import (FrameTracks, LiftConfig, MultiObjectTracker, TrackerConfig, lift_detections,
                     read_camera_geometry, write_tracks)
from ..track.lift import CameraGeometry
from ..track.support import track_support
from ..track.datmo import DatmoConfig, DatmoFrame, MovingCells
from ..track.overlay import draw_tracks
from ..track.project import BoxPredictor, coasting_boxes

__all__ = ["TrackStreetConfig", "StreetSequence", "TrackRun", "run_track_street", "STREET_CLASSES"]

STREET_CLASSES = ("car", "van", "truck", "pedestrian")


@dataclass
class TrackStreetConfig(Config):
    """Settings of :func:`run_track_street`."""

    tracker: TrackerConfig = field(default_factory=TrackerConfig)
    lift: LiftConfig = field(default_factory=LiftConfig)
    detector: DetectorConfig = field(default_factory=lambda: DetectorConfig(categories=list(STREET_CLASSES)))
    sgm: SGMConfig = field(default_factory=lambda: SGMConfig(max_disparity=128))
    depth: Literal["sgm", "disp_gt", "ground"] = option(
        "sgm", doc="depth of a box: SGM disparity, the sequence's exact disparity, or the ground plane only")
    ego: Literal["odometry", "icp", "gt"] = option(
        "odometry", doc="ego poses: wheel odometry, laser ICP odometry, or ground truth")
    detections: str | None = option(None, doc="directory of per-frame detection JSONs (null: SEQ/detections, "
                                              "else the simulated detector on the labels)")
    max_frames: int | None = option(None, ge=1, doc="at most this many frames (null: all)")
    overlays: bool = option(True, doc="write overlay PNGs")
    datmo: bool = option(True, doc="moving cells of the front laser's grid, associated with the tracks")
    datmo_config: DatmoConfig = field(default_factory=lambda: DatmoConfig(width_m=240.0, height_m=240.0))


class StreetSequence:
    """A ``holoscene sim street`` directory: frame names, timestamps, camera, ego poses, labels, detections."""

    def __init__(self, seq_dir: str | os.PathLike, cfg: TrackStreetConfig) -> None:
        self.dir = seq = Path(seq_dir)
        if not seq.is_dir():
            raise OSError(f"SEQ_DIR {str(seq)!r} is not a directory")
        names = sorted(p.stem for p in (seq / "image_2").glob("*.png"))
        if not names:
            raise OSError(f"{str(seq)!r} has no image_2/*.png (not a street sequence)")
        self.names = names[:cfg.max_frames] if cfg.max_frames else names
        self.camera: CameraGeometry = read_camera_geometry(seq)
        times = seq / "times.txt"
        if not times.is_file():
            raise OSError(f"{str(seq)!r} has no times.txt")
        stamps = np.array([float(v) for v in times.read_text().split()])
        if len(stamps) < len(self.names):
            raise ValueError(f"{times}: {len(stamps)} timestamps for {len(self.names)} frames")
        self.timestamps = stamps[:len(self.names)]
        self.cfg = cfg
        self.poses = self._ego_poses(cfg.ego)
        det_dir = Path(cfg.detections) if cfg.detections else seq / "detections"
        self.detection_dir = det_dir if det_dir.is_dir() else None
        if cfg.detections and self.detection_dir is None:
            raise OSError(f"detections: {cfg.detections!r} is not a directory")
        self._detector = SimulatedDetector(cfg.detector)
        self._sgm = SGM.from_config(cfg.sgm) if cfg.depth == "sgm" else None

    def _ego_poses(self, ego: str) -> np.ndarray:
        n = len(self.names)
        if ego in ("odometry", "gt"):
            _, T = read_tum(self.dir / ("odometry.tum" if ego == "odometry" else "poses.tum"))
            if len(T) < n:
                raise ValueError(f"{ego} poses: {len(T)} poses for {n} frames")
            return T[:n]
        return self._icp_poses(n)

    def _icp_poses(self, n: int) -> np.ndarray:
        from ..io.carmen import read_carmen
        from ..registration import LaserOdometry, LaserOdometryConfig

        log = read_carmen(self.dir / "laser.carmen.log")
        if len(log.scans) < n:
            raise ValueError(f"laser.carmen.log: {len(log.scans)} scans for {n} frames")
        T_bl = np.eye(3)
        T_bl[0, 2] = log.laser_offset
        odo = LaserOdometry(LaserOdometryConfig(max_range=log.max_range))
        out = np.zeros((n, 4, 4))
        for k, s in enumerate(log.scans[:n]):
            st = odo.update(s.ranges, s.angles, odom=s.laser_pose, timestamp=s.timestamp)
            T2 = st.T_world_laser @ np.linalg.inv(T_bl)
            T = np.eye(4)
            T[:2, :2], T[:2, 3] = T2[:2, :2], T2[:2, 2]
            out[k] = T
        return out

    def laser(self):
        """The front laser log (read once) and the 3x3 pose of the laser on the vehicle."""
        if getattr(self, "_laser", None) is None:
            from ..io.carmen import read_carmen

            log = read_carmen(self.dir / "laser.carmen.log")
            if len(log.scans) < len(self.names):
                raise ValueError(f"laser.carmen.log: {len(log.scans)} scans for {len(self.names)} frames")
            T_bl = np.eye(3)
            T_bl[0, 2] = log.laser_offset
            self._laser = (log, T_bl)
        return self._laser

    def T_world_laser(self, k: int) -> np.ndarray:
        """3x3 pose of the laser at frame ``k``."""
        _, T_bl = self.laser()
        T = self.poses[k]
        T2 = np.eye(3)
        T2[:2, :2], T2[:2, 2] = T[:2, :2], T[:2, 3]
        return T2 @ T_bl

    def labels(self, k: int) -> dict:
        """The label file of frame ``k`` ({} when there is none)."""
        p = self.dir / "labels" / f"{self.names[k]}.json"
        return json.loads(p.read_text(encoding="utf-8")) if p.is_file() else {}

    def detections(self, k: int) -> list[Detection]:
        """Detections of frame ``k``: from the detection folder, else the simulated detector on the labels."""
        if self.detection_dir is not None:
            p = self.detection_dir / f"{self.names[k]}.json"
            return read_detections(p) if p.is_file() else []
        gt = gt_boxes_from_labels(self.labels(k), categories=STREET_CLASSES)
        return self._detector.detect(gt, self.camera.image_size, int(self.names[k])).detections

    def left(self, k: int) -> np.ndarray:
        """Left image of frame ``k`` (H, W, 3) uint8 RGB."""
        img = cv2.imread(str(self.dir / "image_2" / f"{self.names[k]}.png"), cv2.IMREAD_COLOR)
        if img is None:
            raise OSError(f"cannot read image_2/{self.names[k]}.png in {str(self.dir)!r}")
        return np.ascontiguousarray(img[:, :, ::-1])

    def disparity(self, k: int) -> np.ndarray | None:
        """Disparity of frame ``k`` by the configured depth source (None: ground plane only)."""
        if self.cfg.depth == "ground":
            return None
        if self.cfg.depth == "disp_gt":
            return read_kitti_png(self.dir / "disp_gt" / f"{self.names[k]}.png")
        right = cv2.imread(str(self.dir / "image_3" / f"{self.names[k]}.png"), cv2.IMREAD_GRAYSCALE)
        left = cv2.imread(str(self.dir / "image_2" / f"{self.names[k]}.png"), cv2.IMREAD_GRAYSCALE)
        if left is None or right is None:
            raise OSError(f"cannot read the stereo pair of frame {self.names[k]} in {str(self.dir)!r}")
        return self._sgm.compute(left, right)


@dataclass
class TrackRun:
    """What :func:`run_track_street` returns: per frame the detections and the tracker output, the ego poses,
    and the tracker's own time per frame (ms, wall and CPU; lifting and depth excluded)."""

    sequence: StreetSequence
    detections: list[list[Detection]]
    frames: list[FrameTracks]
    ms_tracker: list[float]
    invalid_depth: int
    datmo: list[DatmoFrame] = field(default_factory=list)
    moving_cells: MovingCells | None = None
    cpu_ms_tracker: list[float] = field(default_factory=list)   # ms_tracker as CPU time of this process


def run_track_street(seq_dir: str | os.PathLike, out_dir: str | os.PathLike | None = None,
                     config: TrackStreetConfig | None = None, progress: bool = False) -> TrackRun:
    """Track a street sequence (module docstring); writes the outputs when ``out_dir`` is given, all or
    nothing: into a temporary folder beside ``out_dir``, moved into it at the end (folders of the same name are
    replaced, other files kept)."""
    cfg = (config or TrackStreetConfig()).validate()
    seq = StreetSequence(seq_dir, cfg)
    if out_dir is None:
        return _track(seq, None, cfg, progress)
    with atomic_directory(out_dir) as tmp:
        return _track(seq, tmp, cfg, progress)


def _track(seq: StreetSequence, out: Path | None, cfg: TrackStreetConfig, progress: bool) -> TrackRun:
    if out is not None:
        for sub in ("tracks", "detections") + (("overlay",) if cfg.overlays else ()) + (("datmo",) if cfg.datmo else ()):
            (out / sub).mkdir(parents=True, exist_ok=True)
        cfg.dump(out / "track_config.yaml")
    tracker = MultiObjectTracker(cfg.tracker)
    frame_id = {"gt": "world", "odometry": "odometry", "icp": "icp"}[cfg.ego]
    it = range(len(seq.names))
    if progress:
        from tqdm import tqdm

        it = tqdm(it, desc="track", unit="frame", file=sys.stderr)
    all_dets, frames, ms, cpu, datmo = [], [], [], [], []
    invalid = 0
    cells = None
    if cfg.datmo:
        x0, y0 = seq.poses[0][0, 3], seq.poses[0][1, 3]
        dc = cfg.datmo_config.updated({"origin": (float(x0 - cfg.datmo_config.width_m / 2),
                                                  float(y0 - cfg.datmo_config.height_m / 2))})
        cells = MovingCells(dc)
        log, _ = seq.laser()
        max_range = log.max_range or float(np.nanmax(np.where(np.isfinite(log.scans[0].ranges),
                                                             log.scans[0].ranges, np.nan)))
    for k in it:
        dets = seq.detections(k)
        lifted = lift_detections(dets, seq.camera, seq.poses[k], seq.disparity(k) if dets else None, cfg.lift)
        invalid += int((~lifted.valid).sum())
        t0, c0 = time.perf_counter(), time.process_time()
        ft = tracker.update(lifted, float(seq.timestamps[k]), BoxPredictor(seq.camera, seq.poses[k]))
        ms.append(1000.0 * (time.perf_counter() - t0))
        cpu.append(1000.0 * (time.process_time() - c0))
        ft.tracks = coasting_boxes(ft.tracks, seq.camera, seq.poses[k])
        all_dets.append(dets)
        frames.append(ft)
        if cells is not None:
            sc = log.scans[k]
            datmo.append(cells.update(sc.ranges, sc.angles, seq.T_world_laser(k), max_range, tracks=ft.tracks))
        if out is not None:
            name = seq.names[k]
            write_tracks(out / "tracks" / f"{name}.json", k, ft.timestamp, ft.tracks, frame_id)
            write_detections(out / "detections" / f"{name}.json", dets)
            if cells is not None:
                write_json(out / "datmo" / f"{name}.json",
                           {"frame": k, "timestamp": round(float(seq.timestamps[k]), 6),
                            "dynamic_cells": int(datmo[-1].dynamic.sum()),
                            "clusters": [c.to_dict() for c in datmo[-1].clusters]})
            if cfg.overlays:
                img = draw_tracks(seq.left(k), ft.tracks, seq.camera, seq.poses[k])
                ok, buf = cv2.imencode(".png", img[:, :, ::-1])
                if not ok:
                    raise OSError(f"could not encode the overlay of frame {name}")
                from ..io.atomic import atomic_write_bytes

                atomic_write_bytes(out / "overlay" / f"{name}.png", buf.tobytes())
    if out is not None:
        (out / "support").mkdir(exist_ok=True)
        for name, sup in zip(seq.names, track_support(frames, cfg.tracker.birth_hits)):
            write_json(out / "support" / f"{name}.json", [round(float(v), 4) for v in sup])
    if out is not None and cells is not None:
        from ..io.mapserver import write_map_server

        g = cells.static
        write_map_server(out, g.trinary(), g.resolution, (g.origin[0], g.origin[1], 0.0), name="static_map")
    return TrackRun(seq, all_dets, frames, ms, invalid, datmo, cells, cpu)
