"""Depth-assisted AprilTag pose, for RGB-D input with a depth image registered to the colour image.

A monocular tag pose is weakest along the line of sight: at grazing views (70-78 deg) a 0.1 px error of the
foreshortened quad moves the range by centimetres, and far, small tags leave IPPE's two mirrored solutions
(the tilt ambiguity) with the same reprojection error. Depth settles both:

1. the tag's plane is fitted to the depth pixels inside the quad (least squares, started on the pixels near
   the median depth, refitted on the points within three robust sigmas);
2. each of IPPE's two LM-polished poses (:func:`~holoscene.detect.apriltag_refine.pose_candidates`) defines
   a plane, its face normal through the depth points' centroid; the pose whose plane fits the depth better
   is kept;
3. its rotation stays (the image fixes it well); the tag centre is put where the ray through the centre pixel
   meets that plane, so the range comes from depth and the bearing from the image.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

__all__ = ["TagPlane", "fit_tag_plane", "depth_assisted_pose", "MIN_PLANE_POINTS"]

MIN_PLANE_POINTS = 12  # fewer valid depth pixels inside the quad: no plane, the monocular pose stays
_BAND = 0.1             # start: depths within 10 % of the median (the tag spans < 0.2 m; a wall behind is far)
_MIN_CUT = 0.02         # inlier band at least 2 % of the range
_INSIDE = 0.85          # the quad shrunk about its centre: depth pixels at the tag's edge may see past it


@dataclass
class TagPlane:
    """Plane n . X = d in the camera frame (unit ``normal`` pointing away from the camera, so d > 0), fitted
    to ``points`` valid depth pixels, with their RMS distance ``rms_m`` to it."""

    normal: np.ndarray
    d: float
    points: int
    rms_m: float
    normal_cov: np.ndarray = field(repr=False, default_factory=lambda: np.zeros((3, 3)))  # of ``normal``
    inliers: np.ndarray = field(repr=False, default_factory=lambda: np.zeros((0, 3)))  # (points, 3) camera frame


def _plane(P: np.ndarray) -> tuple[np.ndarray, float, np.ndarray]:
    """Plane n . X = d through camera-frame points P, and the 3x3 covariance of n.

    Fitted in inverse depth: on a plane, 1/z = (n . (x, y, 1)) / d is linear in the normalised image coordinates
    (x, y), so ordinary least squares of w = 1/z on (x, y, 1) is the fit whose errors lie where a depth
    sensor's do: along the ray, and homoscedastic in disparity (a Kinect's sigma_z ~ z^2 is a constant sigma of
    1/z, and it quantises disparity). An orthogonal (SVD) fit treats the axial noise as isotropic and tilts the
    normal: on simulated Kinect depth its normal erred 2-7x its own predicted sigma at oblique or far views."""
    xy1 = np.c_[P[:, :2] / P[:, 2:3], np.ones(len(P))]
    w = 1.0 / P[:, 2]
    m, *_ = np.linalg.lstsq(xy1, w, rcond=None)
    dof = max(len(P) - 3, 1)
    cov_m = (np.sum((xy1 @ m - w) ** 2) / dof) * np.linalg.inv(xy1.T @ xy1)
    norm = float(np.linalg.norm(m))
    n = m / norm
    if n @ P.mean(axis=0) < 0:
        n, norm = -n, -norm
    J = (np.eye(3) - np.outer(n, n)) / norm  # d(m / |m|) / dm
    return n, 1.0 / abs(norm), J @ cov_m @ J.T


def fit_tag_plane(depth: np.ndarray, K: np.ndarray, corners: np.ndarray) -> TagPlane | None:
    """Plane of the depth pixels (``depth`` (H, W) metres, NaN or <= 0 = none) inside the quad ``corners``
    (4, 2) pixels, shrunk to 85 % about its centre; None with fewer than :data:`MIN_PLANE_POINTS` valid
    pixels."""
    c = np.asarray(corners, np.float64)
    quad = c.mean(axis=0) + _INSIDE * (c - c.mean(axis=0))
    h, w = depth.shape
    lo = np.clip(np.floor(quad.min(axis=0)).astype(int), 0, [w - 1, h - 1])
    hi = np.clip(np.ceil(quad.max(axis=0)).astype(int) + 1, 1, [w, h])
    if np.any(hi <= lo):
        return None
    mask = np.zeros((hi[1] - lo[1], hi[0] - lo[0]), np.uint8)
    # fillConvexPoly with 4 fractional bits: the polygon at sub-pixel precision
    cv2.fillConvexPoly(mask, np.round((quad - lo) * 16).astype(np.int32), 1, cv2.LINE_8, 4)
    v, u = np.nonzero(mask)
    z = depth[v + lo[1], u + lo[0]].astype(np.float64)
    ok = np.isfinite(z) & (z > 0)
    if ok.sum() < MIN_PLANE_POINTS:
        return None
    u, v, z = u[ok] + lo[0], v[ok] + lo[1], z[ok]
    Kinv = np.linalg.inv(np.asarray(K, np.float64))
    P = (np.c_[u, v, np.ones(len(u))] @ Kinv.T) * z[:, None]
    # Start from the pixels whose depth is near the median (pixels that see past the tag, far off, would drag a
    # least-squares start), then refit on the points within three robust sigmas of the plane. Both bands have a
    # floor relative to the range: far off, depth sensors quantise coarsely (a Kinect's steps are ~15 cm at
    # 6 m), and a robust sigma taken from pixels that share one step would cut the plane to a single step.
    zm = float(np.median(z))
    dz = np.abs(z - zm)
    keep = dz <= max(3 * 1.4826 * np.median(dz), _BAND * zm)
    for _ in range(3):
        if keep.sum() < MIN_PLANE_POINTS:
            return None
        n, d, _ = _plane(P[keep])
        r = np.abs(P @ n - d)
        new = r <= max(3 * 1.4826 * np.median(r[keep]), _MIN_CUT * zm)
        if new.sum() < MIN_PLANE_POINTS or np.array_equal(new, keep):
            break
        keep = new
    n, d, cov = _plane(P[keep])
    return TagPlane(n, d, int(keep.sum()), float(np.sqrt(np.mean((P[keep] @ n - d) ** 2))), cov, P[keep])


def depth_assisted_pose(candidates: list[tuple[np.ndarray, float]], plane: TagPlane, homography: np.ndarray,
                        K: np.ndarray) -> tuple[np.ndarray, int]:
    """(T_cam_tag, index into ``candidates`` of the pose kept) from the monocular candidates (T_cam_tag, error)
    and the depth ``plane`` (steps 2-3 of the module docstring); ``homography`` maps ideal tag coordinates to
    pixels (its image of (0, 0) is the tag centre)."""
    if not candidates:
        raise ValueError("candidates must hold at least one pose")
    # Each candidate's face normal, through the depth points' centroid, is a plane: the one the depth fits
    # better wins. (Not the fitted plane's own normal: at 5-7 m a 13 px tag's depth, noisy by 5-7 cm and
    # quantised in 15 cm steps, leaves it tens of degrees off, while its centroid stays within ~1 cm.)
    P = plane.inliers
    rss, offsets = [], []
    for T, _ in candidates:
        n = T[:3, 2]
        r = P @ n
        offsets.append(float(r.mean()))
        rss.append(float(np.sum((r - r.mean()) ** 2)))
    k = int(np.argmin(rss))
    T = candidates[k][0].copy()
    n, d = T[:3, 2], offsets[k]
    c = np.asarray(homography, np.float64) @ np.array([0.0, 0.0, 1.0])
    ray = np.linalg.inv(np.asarray(K, np.float64)) @ (c / c[2])
    denom = n @ ray
    if denom > 1e-6 and d > 0:  # the centre's ray meets the plane in front of the camera
        T[:3, 3] = ray * (d / denom)
    return T, k
