"""Configuration of the indoor simulator: :class:`IndoorConfig` (dumped to ``config.json``) and the
depth sensor model :class:`DepthNoise`; the simulated detector's :class:`~holoscene.sim.detector.DetectorConfig`
is shared with the street simulator."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from ...config import Config, ConfigError, option
from ...io.tum_rgbd import Intrinsics
from ..detector import DetectorConfig
from .grammar import normalise_scene_type

__all__ = ["IndoorConfig", "DepthNoise", "DEFAULT_ROOMS"]

DEFAULT_ROOMS = ("office", "conference_room")

@dataclass
class DepthNoise(Config):
    """Kinect-like depth model: axial noise sigma = ``sigma_coeff`` z^2, disparity quantisation
    (``baseline`` x fx / z rounded to ``disparity_step`` pixels), invalid pixels beyond [min_range, max_range],
    at grazing incidence (cos < ``min_cos_incidence``), on depth edges (with probability ``edge_dropout``) and at
    random (``dropout``). ``enabled = False``: exact depth (misses invalid only)."""

    enabled: bool = True
    sigma_coeff: float = 1.425e-3
    baseline: float = 0.075
    disparity_step: float = 0.125
    min_range: float = 0.4
    max_range: float = 8.0
    min_cos_incidence: float = 0.2
    edge_threshold: float = option(0.04, doc="relative depth jump to a 4-neighbour that makes an edge")
    edge_dropout: float = 0.7
    dropout: float = 0.003

@dataclass
class IndoorConfig(Config):
    """Everything that defines a simulated indoor sequence (written to ``config.json``)."""

    rooms: list[str] = option(default_factory=lambda: list(DEFAULT_ROOMS), doc="scene types, one room each")
    frames: int = option(60, ge=1)
    seed: int = 0
    width: int = option(640, ge=16)
    height: int = option(480, ge=16)
    fx: float = option(525.0, gt=0)
    fy: float = option(525.0, gt=0)
    cx: float = 319.5
    cy: float = 239.5
    camera_height: float = 1.35
    speed: float = option(0.5, gt=0, doc="m/s along the path (sets the timestamps)")
    start_time: float = option(1_000_000.0, doc="first timestamp (s)")
    views_per_room: int = option(3, ge=1, doc="viewpoints per room (explore at the frame-budget pace: at least "
                                 "this many)")
    trajectory: Literal["furniture", "explore", "scan"] = option(
        "furniture", doc="camera path: furniture = views_per_room views of the largest furniture, any side; "
        "explore = a scanning walk facing every piece of furniture and door leaf from its front (the scene-graph "
        "benchmark's; at the frame-budget pace it walks faster between views for the same frames); scan = an "
        "inward-looking walk round each room's middle, facing every wall and what stands against it (steps up "
        "to 1.8x the furniture path's for the same frames)")
    max_step: float | None = option(None, gt=0, doc="explore: hand-held pace, at most this many metres between "
                                    "frames (e.g. 0.05; the most informative views first when the frames are "
                                    "few); unset = the frame-budget pace")
    max_turn_deg: float = option(5.0, gt=0, le=180, doc="explore with max_step: at most this many degrees of turn "
                                 "between frames")
    pixel_noise: float = option(2.0, ge=0, doc="RGB sensor noise sigma (grey levels)")
    depth_noise: DepthNoise = field(default_factory=DepthNoise)
    detector: DetectorConfig = field(default_factory=DetectorConfig)
    write_instances: bool = True

    def check(self) -> None:
        if not self.rooms:
            raise ConfigError("rooms", "must name at least one scene type, got an empty list")
        try:
            self.rooms = [normalise_scene_type(r) for r in self.rooms]
        except ValueError as exc:
            raise ConfigError("rooms", str(exc)) from None

    @property
    def intrinsics(self) -> Intrinsics:
        """The camera intrinsics."""
        return Intrinsics(self.fx, self.fy, self.cx, self.cy, self.width, self.height)
