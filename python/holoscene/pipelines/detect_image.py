"""Detection on one image (``holoscene detect``): the chosen detector's :class:`~holoscene.detect.Detection`
list written as the per-frame JSON, and an overlay PNG beside it.

Detectors: ``apriltag`` (libapriltag; with ``tag_size`` and a focal length also the tag pose), ``onnx`` (a
YOLOv5/YOLOv8 ONNX model the user gives, with its class names), ``hog`` (pedestrians: over the whole image, or,
given the disparity map and the calibration, searched around the stereo hypotheses: ground -> stixels ->
pedestrian-sized obstacles) and ``vehicle`` (the stereo vehicle hypotheses verified by the bag-of-visual-words
classifier; needs the disparity) and ``regions`` (scene regions road / sidewalk / sky / building / tree,
:mod:`holoscene.detect.regions`; the disparity, if given, adds height cues). The config says which detector runs and
holds each detector's settings, so one YAML file can describe a run.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from ..config import Config, ConfigError, option
from ..detect.apriltag import AprilTagDetector, AprilTagDetectorConfig
from ..detect.hog import HOGConfig, HOGPedestrianDetector, non_maximum_suppression
from ..detect.onnx import ONNXDetector, ONNXDetectorConfig
from ..detect.pedestrians import (StereoPedestrianConfig, detect_pedestrians_stereo, pedestrian_obstacle_config,
                                  pedestrian_stixel_config)
from ..detect.stixels import ObstacleConfig, StixelConfig, obstacles, stixels
from ..detect.vehicle import VehicleClassifier
from ..stereo import estimate_ground
from ..detect.detection import Detection, write_detections
from ..io.images import read_image

__all__ = ["DetectImageConfig", "DetectImageResult", "run_detect_image", "detect_image", "DETECTORS"]

DETECTORS = ("apriltag", "onnx", "hog", "vehicle", "regions")


@dataclass
class DetectImageConfig(Config):
    """Settings of :func:`run_detect_image`."""

    detector: Literal["apriltag", "onnx", "hog", "vehicle", "regions"] = option("apriltag", doc="which detector runs")
    disparity: str | None = option(None, doc="disparity map of the image (.pfm / KITTI .png) for stereo hypotheses")
    baseline: float | None = option(None, gt=0, doc="stereo baseline in m (with disparity)")
    vehicle_model: str | None = option(None, doc="vehicle classifier model (null: the shipped default)")
    region_model: str | None = option(None, doc="scene-region classifier model (null: the shipped default)")
    model: str | None = option(None, doc="ONNX model file (detector onnx)")
    classes: str | None = option(None, doc="class names file, one per line (detector onnx)")
    focal: float | None = option(None, gt=0, doc="focal length in px (tag poses)")
    cx: float | None = option(None, doc="principal point x in px (null: image centre)")
    cy: float | None = option(None, doc="principal point y in px (null: image centre)")
    tag_size: float | None = option(None, gt=0, doc="side of the tags' detected quad in m (tag poses)")
    apriltag: AprilTagDetectorConfig = field(default_factory=AprilTagDetectorConfig)
    onnx: ONNXDetectorConfig = field(default_factory=ONNXDetectorConfig)
    hog: HOGConfig = field(default_factory=HOGConfig)
    stixels: StixelConfig = field(default_factory=pedestrian_stixel_config)
    obstacles: ObstacleConfig = field(default_factory=pedestrian_obstacle_config)
    pedestrians: StereoPedestrianConfig = field(default_factory=StereoPedestrianConfig)

    def check(self) -> None:
        if self.disparity is not None and self.detector != "regions" and (self.focal is None or self.baseline is None):
            raise ConfigError("disparity", "stereo hypotheses need focal and baseline too")
        if self.detector == "vehicle" and self.disparity is None:
            raise ConfigError("disparity", "the vehicle detector verifies stereo hypotheses: give the disparity map")
        if (self.tag_size is None) != (self.focal is None) and self.detector == "apriltag":
            raise ConfigError("tag_size", "tag poses need both tag_size and focal (or neither)")
        if self.detector == "onnx" and (self.model is None or self.classes is None):
            raise ConfigError("model", "the onnx detector needs a model file and a class names file")


@dataclass
class DetectImageResult:
    """The detections of one image and the paths of the JSON and overlay written (None: not written)."""
    detections: list[Detection]
    json_path: Path | None
    overlay_path: Path | None


def _intrinsics(cfg: DetectImageConfig, shape: tuple[int, ...]) -> np.ndarray:
    h, w = shape[:2]
    cx = cfg.cx if cfg.cx is not None else (w - 1) / 2.0
    cy = cfg.cy if cfg.cy is not None else (h - 1) / 2.0
    return np.array([[cfg.focal, 0.0, cx], [0.0, cfg.focal, cy], [0.0, 0.0, 1.0]])


def _blobs(disparity: np.ndarray, cfg: DetectImageConfig):
    """Obstacle blobs of the disparity: its ground line, stixels, blobs (the config's settings)."""
    cy = cfg.cy if cfg.cy is not None else (disparity.shape[0] - 1) / 2.0
    cx = cfg.cx if cfg.cx is not None else (disparity.shape[1] - 1) / 2.0
    ground = estimate_ground(disparity, cfg.focal, cfg.baseline, cy)
    st = stixels(disparity, ground, cfg.focal, cfg.baseline, cy, cfg.stixels, cx=cx)
    return obstacles(st, cfg.obstacles)


def detect_image(image: np.ndarray, config: DetectImageConfig | None = None,
                 disparity: np.ndarray | None = None) -> list[Detection]:
    """The configured detector on one RGB (or grey) uint8 image (``disparity``: its disparity map, for the
    stereo hypotheses of ``hog`` and ``vehicle``)."""
    cfg = (config or DetectImageConfig()).validate()
    if cfg.detector == "apriltag":
        det = AprilTagDetector(config=cfg.apriltag)
        if cfg.tag_size is not None:
            found = det.detect(image, tag_size=cfg.tag_size, K=_intrinsics(cfg, image.shape))
        else:
            found = det.detect(image)
        return [t.to_detection() for t in found]
    if cfg.detector == "onnx":
        return ONNXDetector(cfg.model, classes=cfg.classes, config=cfg.onnx).detect(image)
    if cfg.detector == "hog":
        hog = HOGPedestrianDetector(cfg.hog)
        if disparity is None:
            return hog.detect(image)
        return detect_pedestrians_stereo(hog, image, disparity, _blobs(disparity, cfg), cfg.pedestrians, cfg.stixels)
    if cfg.detector == "vehicle":
        if disparity is None:
            raise ValueError("disparity: the vehicle detector verifies stereo hypotheses, give the disparity map")
        clf = VehicleClassifier.default() if cfg.vehicle_model is None else VehicleClassifier.load(cfg.vehicle_model)
        boxes = _blobs(disparity, cfg).hypotheses("vehicle")
        dets = clf.verify(image, boxes) if len(boxes) else []
        if not dets:
            return []
        keep = non_maximum_suppression(np.array([d.box for d in dets]), np.array([d.score for d in dets]), 0.5)
        return [dets[i] for i in keep]
    if cfg.detector == "regions":
        from ..detect.regions import RegionDetector

        reg = RegionDetector.load_default() if cfg.region_model is None else RegionDetector.load(cfg.region_model)
        return reg.detect(image, disparity)
    raise ValueError(f"detector must be one of {DETECTORS}, got {cfg.detector!r}")  # unreachable: Literal


def run_detect_image(image_path: str | os.PathLike, out: str | os.PathLike | None,
                     config: DetectImageConfig | None = None, overlay: bool = True) -> DetectImageResult:
    """Detect on ``image_path``; write ``out`` (the detections JSON), ``<out stem>.png`` (overlay) and
    ``<out stem>.config.yaml`` (the config used) unless ``out`` is None."""
    cfg = (config or DetectImageConfig()).validate()
    out_path = Path(out) if out is not None else None
    if out_path is not None:
        if out_path.suffix.lower() != ".json":
            raise ValueError(f"out must be a .json file, got {str(out_path)!r}")
        if not out_path.resolve().parent.is_dir():
            raise OSError(f"out: directory {str(out_path.parent)!r} does not exist")
    image = read_image(image_path, "rgb")
    disparity = None
    if cfg.disparity is not None:
        from ..io.disparity import read_disparity

        disparity = read_disparity(cfg.disparity)
        if disparity.shape != image.shape[:2]:
            raise ValueError(f"disparity must have the image's size {image.shape[:2]}, got {disparity.shape}")
    dets = detect_image(image, cfg, disparity)
    overlay_path = None
    if out_path is not None:
        from ..io.atomic import atomic_files

        overlay_path = out_path.with_suffix(".png") if overlay else None
        targets = [out_path, out_path.with_name(out_path.stem + ".config.yaml")] + ([overlay_path] if overlay else [])
        with atomic_files(*targets) as tmp:  # the detections, their config and the overlay: all or none
            write_detections(tmp[0], dets)
            cfg.dump(tmp[1])
            if overlay:
                from ..viz import draw_detections, save_image

                save_image(tmp[2], draw_detections(image, dets))
    return DetectImageResult(dets, out_path, overlay_path)
