"""Configuration of the indoor simulator: :class:`IndoorConfig` (dumped to ``config.json``) and the
depth sensor model :class:`DepthNoise`; the simulated detector's :class:`~holoscene.sim.detector.DetectorConfig`
is shared with the street simulator."""
from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path

from ...io.tum_rgbd import Intrinsics
from ..detector import DetectorConfig
from .grammar import normalise_scene_type

__all__ = ["IndoorConfig", "DepthNoise", "DEFAULT_ROOMS"]

DEFAULT_ROOMS = ("office", "conference_room")

@dataclass
class DepthNoise:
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
    edge_threshold: float = 0.04     # relative depth jump to a 4-neighbour that makes an edge
    edge_dropout: float = 0.7
    dropout: float = 0.003

@dataclass
class IndoorConfig:
    """Everything that defines a simulated indoor sequence (dumpable to JSON/YAML)."""

    rooms: list[str] = field(default_factory=lambda: list(DEFAULT_ROOMS))
    frames: int = 60
    seed: int = 0
    width: int = 640
    height: int = 480
    fx: float = 525.0
    fy: float = 525.0
    cx: float = 319.5
    cy: float = 239.5
    camera_height: float = 1.35
    speed: float = 0.5               # m/s along the path (sets the timestamps)
    start_time: float = 1_000_000.0  # first timestamp (s)
    views_per_room: int = 3
    pixel_noise: float = 2.0         # RGB sensor noise sigma (grey levels)
    depth_noise: DepthNoise = field(default_factory=DepthNoise)
    detector: DetectorConfig = field(default_factory=DetectorConfig)
    write_instances: bool = True

    def __post_init__(self) -> None:
        if isinstance(self.depth_noise, dict):
            self.depth_noise = DepthNoise(**self.depth_noise)
        if isinstance(self.detector, dict):
            self.detector = DetectorConfig(**self.detector)
        if not self.rooms:
            raise ValueError("rooms must name at least one scene type, got an empty list")
        self.rooms = [normalise_scene_type(r) for r in self.rooms]
        if isinstance(self.frames, bool) or int(self.frames) != self.frames or self.frames < 1:
            raise ValueError(f"frames must be a positive int, got {self.frames!r}")
        self.frames = int(self.frames)
        if self.width < 16 or self.height < 16:
            raise ValueError(f"width and height must be >= 16, got {self.width}x{self.height}")
        if self.speed <= 0:
            raise ValueError(f"speed must be > 0, got {self.speed}")

    @property
    def intrinsics(self) -> Intrinsics:
        return Intrinsics(self.fx, self.fy, self.cx, self.cy, self.width, self.height)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "IndoorConfig":
        """Build from a (possibly partial) dict; unknown keys raise ValueError."""
        if not isinstance(d, dict):
            raise ValueError(f"indoor config must be a mapping, got {type(d).__name__}")
        known = set(cls.__dataclass_fields__)
        unknown = set(d) - known
        if unknown:
            raise ValueError(f"unknown IndoorConfig fields {sorted(unknown)}; known: {sorted(known)}")
        d = dict(d)
        for k in ("depth_noise", "detector"):
            if isinstance(d.get(k), dict):
                sub = {"depth_noise": DepthNoise, "detector": DetectorConfig}[k]
                bad = set(d[k]) - set(sub.__dataclass_fields__)
                if bad:
                    raise ValueError(f"unknown {k} fields {sorted(bad)}")
                d[k] = sub(**d[k])
        return cls(**d)

    @classmethod
    def from_file(cls, path: str | os.PathLike) -> "IndoorConfig":
        """Read a YAML or JSON file with IndoorConfig fields (e.g. a written ``config.json``)."""
        text = Path(path).read_text(encoding="utf-8")
        if str(path).endswith((".yaml", ".yml")):
            import yaml

            data = yaml.safe_load(text) or {}
        else:
            data = json.loads(text)
        return cls.from_dict(data)
