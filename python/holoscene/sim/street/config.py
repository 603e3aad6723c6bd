"""Configuration of the street simulator: the stereo rig, the laser scanners and the sequence
(:class:`StreetConfig`, dumped to ``sim_config.json``)."""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["StreetConfig", "StereoRig", "LaserConfig", "R_BASE_CAM"]

# Camera axes in the vehicle frame: cam x = -y, cam y = -z, cam z = +x.
R_BASE_CAM = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


@dataclass
class StereoRig:
    """Rectified stereo pair. ``focal`` None = 0.58 * width (KITTI-like 81 deg horizontal field of view);
    the principal point is the image centre. The left camera sits at (x, +baseline/2, height) in the
    vehicle frame, the right one baseline metres to its right."""

    width: int = 640
    height: int = 360
    focal: float | None = None
    baseline: float = 0.46
    x: float = 1.6
    mount_height: float = 1.3
    pitch_deg: float = 0.0

    def K(self) -> np.ndarray:
        f = self.focal if self.focal is not None else 0.58 * self.width
        return np.array([[f, 0.0, (self.width - 1) / 2.0], [0.0, f, (self.height - 1) / 2.0], [0.0, 0.0, 1.0]])

    def T_base_left(self) -> np.ndarray:
        p = math.radians(self.pitch_deg)  # positive = looking down
        R_pitch = np.array([[1.0, 0, 0], [0, math.cos(p), -math.sin(p)], [0, math.sin(p), math.cos(p)]])
        T = np.eye(4)
        T[:3, :3] = R_BASE_CAM @ R_pitch
        T[:3, 3] = [self.x, self.baseline / 2, self.mount_height]
        return T

    def T_base_right(self) -> np.ndarray:
        T_left_right = np.eye(4)
        T_left_right[0, 3] = self.baseline
        return self.T_base_left() @ T_left_right


@dataclass
class LaserConfig:
    """The front scanner (``laser.carmen.log``): horizontal, at (x, 0, height) in the vehicle frame, beams
    from -fov/2 (right) to +fov/2 (left). With ``corner_rig``, four more scanners of ``corner_fov_deg`` at
    the vehicle corners ``corners`` = ((x, y, yaw_deg), ...) are written as ROBOTLASER1 messages to
    ``laser_corners.carmen.log`` (same height, resolution, range, noise)."""

    fov_deg: float = 180.0
    resolution_deg: float = 0.5
    x: float = 3.6
    height: float = 0.5
    max_range: float = 50.0
    range_noise: float = 0.01
    dropout: float = 0.01
    corner_rig: bool = False
    corner_fov_deg: float = 90.0
    corners: tuple = ((3.6, 0.9, 45.0), (3.6, -0.9, -45.0), (-0.9, 0.9, 135.0), (-0.9, -0.9, -135.0))

    def __post_init__(self) -> None:
        corners = tuple(tuple(float(v) for v in c) for c in self.corners)
        if any(len(c) != 3 for c in corners):
            raise ValueError(f"laser corners must be (x, y, yaw_deg) triples, got {self.corners!r}")
        self.corners = corners

    def angles(self, fov_deg: float | None = None) -> np.ndarray:
        fov = self.fov_deg if fov_deg is None else fov_deg
        n = int(round(fov / self.resolution_deg)) + 1
        return np.radians(np.linspace(-fov / 2, fov / 2, n))


@dataclass
class StreetConfig:
    """Street sequence configuration (CLI flags mirror ``frames``, ``seed``, ``width``, ``height``)."""

    frames: int = 40
    seed: int = 0
    fps: float = 10.0
    ego_speed: float = 8.0
    straight: float = 15.0
    curve_radius: float = 90.0
    camera: StereoRig = field(default_factory=StereoRig)
    laser: LaserConfig = field(default_factory=LaserConfig)
    odom_noise_trans: float = 0.02   # relative std of each step's translation
    odom_noise_rot: float = 0.002    # rad of heading noise per metre travelled
    image_noise: float = 1.5         # grey-level std of sensor noise
    shadows: bool = True
    n_parked_fill: float = 0.65      # probability that a parking slot is used
    n_pedestrians: int = 10
    n_oncoming: int = 3
    n_lead: int = 1
    occupancy_resolution: float = 0.2

    def to_dict(self) -> dict:
        """Plain dict (JSON/YAML-dumpable) of every field, nested configs included."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> "StreetConfig":
        """Inverse of :meth:`to_dict`; unknown keys raise ValueError."""
        if not isinstance(data, dict):
            raise ValueError(f"config must be a mapping of StreetConfig fields, got {type(data).__name__}")
        data = dict(data)
        try:
            camera = StereoRig(**(data.pop("camera", None) or {}))
            laser = LaserConfig(**(data.pop("laser", None) or {}))
            return cls(camera=camera, laser=laser, **data)
        except TypeError as exc:
            raise ValueError(f"config: {exc}") from None

    def validate(self) -> None:
        if self.frames < 1:
            raise ValueError(f"frames must be >= 1, got {self.frames}")
        if self.camera.width < 16 or self.camera.height < 16:
            raise ValueError(f"camera width and height must be >= 16, got {self.camera.width}x{self.camera.height}")
        if self.camera.baseline <= 0:
            raise ValueError(f"camera baseline must be > 0, got {self.camera.baseline}")
        if self.fps <= 0:
            raise ValueError(f"fps must be > 0, got {self.fps}")
        if abs(self.curve_radius) < 20:
            raise ValueError(f"curve_radius must be >= 20 m in magnitude, got {self.curve_radius}")

