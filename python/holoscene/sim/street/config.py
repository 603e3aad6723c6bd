"""Configuration of the street simulator: the stereo rig, the laser scanners and the sequence
(:class:`StreetConfig`, dumped to ``sim_config.json``)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..._validation import check_memory
from ...config import Config, ConfigError, option

import numpy as np

__all__ = ["StreetConfig", "StereoRig", "LaserConfig", "R_BASE_CAM"]

# Camera axes in the vehicle frame: cam x = -y, cam y = -z, cam z = +x.
R_BASE_CAM = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


@dataclass
class StereoRig(Config):
    """Rectified stereo pair. ``focal`` None = 0.58 * width (KITTI-like 81 deg horizontal field of view);
    the principal point is the image centre. The left camera sits at (x, +baseline/2, height) in the
    vehicle frame, the right one baseline metres to its right."""

    width: int = option(640, ge=16)
    height: int = option(360, ge=16)
    focal: float | None = option(None, gt=0)
    baseline: float = option(0.46, gt=0)
    x: float = 1.6
    mount_height: float = 1.3
    pitch_deg: float = 0.0

    def K(self) -> np.ndarray:
        """3x3 intrinsic matrix (both cameras)."""
        f = self.focal if self.focal is not None else 0.58 * self.width
        return np.array([[f, 0.0, (self.width - 1) / 2.0], [0.0, f, (self.height - 1) / 2.0], [0.0, 0.0, 1.0]])

    def T_base_left(self) -> np.ndarray:
        """4x4 pose of the left camera in the vehicle frame."""
        p = math.radians(self.pitch_deg)  # positive = looking down
        R_pitch = np.array([[1.0, 0, 0], [0, math.cos(p), -math.sin(p)], [0, math.sin(p), math.cos(p)]])
        T = np.eye(4)
        T[:3, :3] = R_BASE_CAM @ R_pitch
        T[:3, 3] = [self.x, self.baseline / 2, self.mount_height]
        return T

    def T_base_right(self) -> np.ndarray:
        """4x4 pose of the right camera in the vehicle frame."""
        T_left_right = np.eye(4)
        T_left_right[0, 3] = self.baseline
        return self.T_base_left() @ T_left_right


@dataclass
class LaserConfig(Config):
    """The front scanner (``laser.carmen.log``): horizontal, at (x, 0, height) in the vehicle frame, beams
    from -fov/2 (right) to +fov/2 (left). With ``corner_rig``, four more scanners of ``corner_fov_deg`` at
    the vehicle corners ``corners`` = ((x, y, yaw_deg), ...) are written as ROBOTLASER1 messages to
    ``laser_corners.carmen.log`` (same height, resolution, range, noise)."""

    fov_deg: float = option(180.0, gt=0, le=360)
    resolution_deg: float = option(0.5, gt=0)
    x: float = 3.6
    height: float = 0.5
    max_range: float = option(50.0, gt=0)
    range_noise: float = option(0.01, ge=0)
    dropout: float = option(0.01, ge=0, le=1)
    corner_rig: bool = False
    corner_fov_deg: float = 90.0
    corners: tuple[tuple[float, float, float], ...] = option(
        ((3.6, 0.9, 45.0), (3.6, -0.9, -45.0), (-0.9, 0.9, 135.0), (-0.9, -0.9, -135.0)),
        doc="corner scanners as (x, y, yaw_deg) in the vehicle frame")

    def angles(self, fov_deg: float | None = None) -> np.ndarray:
        """Beam angles (rad, right to left) over ``fov_deg`` (default: the scanner's)."""
        fov = self.fov_deg if fov_deg is None else fov_deg
        n = round(fov / self.resolution_deg) + 1
        # per beam: its angle, direction, origin and hit (a dozen float64s)
        check_memory(f"laser.resolution_deg = {self.resolution_deg}: {n} beams over {fov} deg", 128.0 * n)
        return np.radians(np.linspace(-fov / 2, fov / 2, n))


MAX_TRAVEL = 20000.0  #: m: the longest drive a street world is built for


@dataclass
class StreetConfig(Config):
    """Street sequence configuration (written to ``sim_config.json``; ``holoscene sim street`` flags write
    into it)."""

    frames: int = option(40, ge=1)
    seed: int = 0
    fps: float = option(10.0, gt=0)
    ego_speed: float = 8.0
    straight: float = 15.0
    curve_radius: float = 90.0
    camera: StereoRig = field(default_factory=StereoRig)
    laser: LaserConfig = field(default_factory=LaserConfig)
    odom_noise_trans: float = option(0.02, ge=0, doc="relative std of each step's translation")
    odom_noise_rot: float = option(0.002, ge=0, doc="rad of heading noise per metre travelled")
    image_noise: float = option(1.5, ge=0, doc="grey-level std of sensor noise")
    shadows: bool = True
    n_parked_fill: float = option(0.65, ge=0, le=1, doc="probability that a parking slot is used")
    n_pedestrians: int = option(10, ge=0)
    n_oncoming: int = option(3, ge=0)
    n_lead: int = option(1, ge=0)
    occupancy_resolution: float = option(0.2, gt=0)

    def check(self) -> None:
        if abs(self.curve_radius) < 20:
            raise ConfigError("curve_radius", f"must be >= 20 m in magnitude, got {self.curve_radius}")
        # the world is built along the whole drive: --fps 1e-300 asked for a street 1e301 m long (a hang)
        travel = abs(self.ego_speed) * (self.frames - 1) / self.fps
        if travel > MAX_TRAVEL:
            raise ConfigError("ego_speed" if abs(self.ego_speed) > 100 else "fps", f"ego_speed x (frames - 1) / fps is a drive of {travel:.6g} m, more than the "
                                     f"{MAX_TRAVEL:g} m a street world spans (fps {self.fps:g}, ego_speed "
                                     f"{self.ego_speed:g} m/s, frames {self.frames})")
