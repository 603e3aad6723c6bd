"""3D boxes and gravity from RGB-D frames (system B, level 1; C++ + PCL in ``cpp/src/cloud``).

* :func:`fit_object_boxes`: one upright world box per 2D detection box (back-projection, supporting-plane and
  outlier removal, Euclidean clustering, minimum-area footprint rectangle), with the mean colour.
* :func:`estimate_gravity`: the up direction in the camera frame from the horizontal planes in a depth image.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..config import Config, option

__all__ = ["ObjectBoxConfig", "GravityConfig", "FittedBox", "Gravity", "fit_object_boxes", "estimate_gravity",
           "gravity_pose"]


@dataclass
class ObjectBoxConfig(Config):
    """Settings of :func:`fit_object_boxes` (lengths in metres; holoscene/cloud/object_box.hpp)."""

    max_points: int = option(2000, ge=16, doc="pixels of a 2D box are strided to at most this many points")
    min_depth: float = option(0.1, gt=0)
    max_depth: float = option(10.0, gt=0)
    outlier_neighbours: int = option(12, ge=1, doc="statistical outlier removal: neighbours")
    outlier_stddev: float = option(8.0, gt=0, doc="statistical outlier removal: std-dev multiplier (loose: "
                                  "a surface seen at a grazing angle is sparse, not noise)")
    cluster_tolerance: float = option(0.05, gt=0, doc="Euclidean clustering: neighbours closer than max(this, ...")
    cluster_spacing: float = option(8.0, ge=0, doc="... this x the sampled pixel spacing (stride x depth / fx)) "
                                    "join")
    min_cluster_points: int = option(8, ge=1)
    plane_band: float = option(0.015, gt=0, doc="half thickness of a removed supporting plane")
    min_plane_fraction: float = option(0.15, gt=0, le=1, doc="share of the points that makes a z band a plane")
    floor_fraction: float = option(0.05, ge=0, le=1, doc="the frame's floor, removed from every box whose centre is "
                                   "above it: the lowest world-z band (2 x plane_band) holding this share of a sample "
                                   "of the whole depth image (0: off; around large furniture the floor is too small a "
                                   "share of its box to be found as its plane)")
    centre_fraction: float = option(0.4, gt=0, le=1, doc="central window of the 2D box (relative side)")
    one_owner: bool = option(True, doc="one pixel, one object: a box whose kept cluster lies mostly on pixels a "
                             "smaller detection's cluster took (the chair in front of a desk) is fitted without them")
    refit_bridge: int = option(4, ge=0, le=1000, doc="in that refit, neighbouring samples link across up to this "
                               "many grid cells other detections hold (their pixels split the object: the desk top "
                               "above a chair and the desk's pedestal beside it); 0: off")
    max_walls: int = option(2, ge=0, le=16, doc="room walls removed per box (0: off): a vertical plane holding a share "
                            "of the box's points that goes on outside the 2D box, with the rest in front of it")
    wall_min_fraction: float = option(0.1, ge=0, le=1, doc="share of the box's points a wall holds")
    wall_band: float = option(0.02, gt=0, doc="a point is on the wall within max(this, ...")
    wall_band_quadratic: float = option(0.006, ge=0, doc="... this x depth^2) (the depth noise)")
    wall_outside: float = option(0.5, ge=0, le=1, doc="share of a margin band's pixels (above, left or right of "
                                 "the 2D box) on the plane that makes it go on outside the box")
    wall_front: float = option(0.8, ge=0, le=1, doc="share of the other points on the camera's side of a wall")

    def native(self):
        """The C++ config struct of these values."""
        from .._core import cloud as _c

        c = _c.ObjectBoxConfig()
        for k, v in self.to_dict().items():
            setattr(c, k, v)
        return c


@dataclass
class GravityConfig(Config):
    """Settings of :func:`estimate_gravity` (holoscene/cloud/gravity.hpp)."""

    max_points: int = option(6000, ge=16)
    min_depth: float = option(0.2, gt=0)
    max_depth: float = option(3.0, gt=0, doc="far depth is coarsely quantized (its steps fake slanted planes)")
    distance_threshold: float = option(0.03, gt=0, doc="RANSAC inlier distance (m)")
    max_tilt_deg: float = option(45.0, gt=0, lt=90, doc="planes tilted more than this from the prior up are walls")
    max_planes: int = option(4, ge=1)
    min_inlier_fraction: float = option(0.05, gt=0, le=1)
    iterations: int = option(500, ge=1)
    seed: int = 0

    def native(self):
        """The C++ config struct of these values."""
        from .._core import cloud as _c

        c = _c.GravityConfig()
        for k, v in self.to_dict().items():
            setattr(c, k, v)
        return c


@dataclass
class FittedBox:
    """An upright world box fitted to one 2D detection (``valid`` False: no usable depth inside it)."""

    valid: bool
    center: np.ndarray
    size: np.ndarray
    yaw: float
    mean_rgb: np.ndarray
    points: int


@dataclass
class Gravity:
    """Up direction in the camera frame and the camera height above the lowest horizontal plane."""

    valid: bool
    up_cam: np.ndarray
    floor_height: float
    inlier_fraction: float
    planes: int


def _depth(depth) -> np.ndarray:
    d = np.asarray(depth)
    if d.ndim != 2:
        raise ValueError(f"depth must have shape (H, W), got {d.shape}")
    return np.ascontiguousarray(d, dtype=np.float32)


def fit_object_boxes(depth, rgb, K, T_world_cam, boxes, config: ObjectBoxConfig | None = None) -> list[FittedBox]:
    """One :class:`FittedBox` per row of ``boxes`` ((N, 4) [x0, y0, x1, y1] pixels). ``depth`` (H, W) metres (NaN =
    none), ``rgb`` (H, W, 3) uint8 or None, ``K`` 3x3, ``T_world_cam`` 4x4 into a z-up world. Releases the GIL."""
    from .._core import cloud as _c

    cfg = config or ObjectBoxConfig()
    b = np.ascontiguousarray(np.asarray(boxes, dtype=np.float64).reshape(-1, 4))
    rgb_arr = None if rgb is None else np.ascontiguousarray(rgb)
    r = _c.fit_object_boxes(_depth(depth), rgb_arr, np.ascontiguousarray(K, dtype=np.float64),
                            np.ascontiguousarray(T_world_cam, dtype=np.float64), b, cfg.native())
    return [FittedBox(bool(r["valid"][i]), r["center"][i], r["size"][i], float(r["yaw"][i]), r["mean_rgb"][i],
                      int(r["points"][i])) for i in range(len(b))]


def estimate_gravity(depth, K, prior_up_cam=(0.0, -1.0, 0.0), config: GravityConfig | None = None) -> Gravity:
    """Up direction (unit, camera frame) from the dominant horizontal planes of ``depth`` (PCL SAC segmentation).
    ``prior_up_cam``: the expected up, (0, -1, 0) for an upright camera. Releases the GIL."""
    from .._core import cloud as _c

    cfg = config or GravityConfig()
    prior = np.asarray(prior_up_cam, dtype=np.float64).reshape(3)
    r = _c.estimate_gravity(_depth(depth), np.ascontiguousarray(K, dtype=np.float64), prior, cfg.native())
    return Gravity(bool(r["valid"]), np.asarray(r["up_cam"], dtype=float), float(r["floor_height"]),
                   float(r["inlier_fraction"]), int(r["planes"]))


def gravity_pose(g: Gravity) -> np.ndarray:
    """T_world_cam of a z-up world with its origin on the floor below the camera and x along the camera's
    viewing direction projected onto the floor (the pose of a first frame when no poses are given)."""
    up = g.up_cam / np.linalg.norm(g.up_cam)
    fwd = np.array([0.0, 0.0, 1.0]) - up[2] * up
    if np.linalg.norm(fwd) < 1e-6:  # looking straight down or up: use the camera's x axis
        fwd = np.array([1.0, 0.0, 0.0]) - up[0] * up
    x = fwd / np.linalg.norm(fwd)
    y = np.cross(up, x)
    R_cam_world = np.stack([x, y, up], axis=1)  # columns: world axes in the camera frame
    T = np.eye(4)
    T[:3, :3] = R_cam_world.T
    T[2, 3] = g.floor_height if g.valid else 0.0
    return T
