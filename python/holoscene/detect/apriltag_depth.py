"""Depth-assisted AprilTag pose, for RGB-D input with a depth image registered to the colour image.

A monocular tag pose is weakest along the line of sight: at grazing views (70-78 deg) a 0.1 px error of the
foreshortened quad moves the range by centimetres, and far, small tags leave IPPE's two mirrored solutions
(the tilt ambiguity) with the same reprojection error. Depth settles both:

1. the tag's plane is fitted to the depth pixels inside the quad (least squares in inverse depth, started near
   the median depth, refitted on the points within three robust sigmas), with its normal's covariance;
2. each of IPPE's two LM-polished poses (:func:`~holoscene.detect.apriltag_refine.pose_candidates`) defines
   a plane, its face normal through the depth points' centroid; the pose whose plane fits the depth better
   is kept;
3. its tilt is fused with the fitted plane's normal, each weighted by its covariance (the image's from the
   corners' sigma through the pose Jacobian, the depth's from the fit's residuals and points). Near-frontal
   views, whose tilt the image fixes weakly (its first-order effect on the quad vanishes at 0 deg), lean on
   depth; small, far tags, whose depth normal is noisy (sigma over :data:`MAX_DEPTH_NORMAL_SIGMA_DEG`), keep
   the image's. The in-plane angle stays the image's;
4. the tag centre is put where the ray through the centre pixel meets the plane of that normal through the
   depth points, so the range comes from depth and the bearing from the image.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from .._validation import number

__all__ = ["TagPlane", "fit_tag_plane", "depth_assisted_pose", "fuse_normals", "image_normal_cov",
           "MIN_PLANE_POINTS", "CORNER_PX_SIDE", "MAX_DEPTH_NORMAL_SIGMA_DEG"]

MIN_PLANE_POINTS = 12  # fewer valid depth pixels inside the quad: no plane, the monocular pose stays
_BAND = 0.1             # start: depths within 10 % of the median (the tag spans < 0.2 m; a wall behind is far)
_MIN_CUT = 0.02         # inlier band at least 2 % of the range
_INSIDE = 0.85          # the quad shrunk about its centre: depth pixels at the tag's edge may see past it
# Corner sigma of the ECC-refined quad, px, times its side in px. Measured on the indoor dev seeds 0-2 (tag
# normal errors against GT at 1.5-7 m, sides 13-60 px): ~0.07 px for a 50 px tag, ~0.18 px for a 20 px one.
CORNER_PX_SIDE = 3.5
# Depth corrects the tilt only when its plane's normal is known to 1 deg (1 sigma, half issue 9's bound). The
# image's corner sigma above is the ray-cast simulator's; sharper images fix a small tag's tilt far better
# than it says (0.4-0.9 deg for a 14 px tag where it predicts 6-9), and there a depth normal 5-13 deg off
# would pull a good tilt away.
MAX_DEPTH_NORMAL_SIGMA_DEG = 1.0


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
    pixels. ValueError naming ``depth``, ``K`` or ``corners`` when one is malformed."""
    depth = np.asarray(depth)
    if depth.ndim != 2 or depth.dtype.kind not in "fiu":
        raise ValueError(f"depth must be an (H, W) array in metres, got {depth.shape} {depth.dtype}")
    K = np.asarray(K, np.float64)
    if K.shape != (3, 3) or not np.all(np.isfinite(K)) or K[0, 0] <= 0 or K[1, 1] <= 0:
        raise ValueError(f"K must be a finite (3, 3) camera matrix with fx, fy > 0, got {K.tolist()}")
    c = np.asarray(corners, np.float64)
    if c.shape != (4, 2) or not np.all(np.isfinite(c)) or np.abs(c).max() > 1e7:
        raise ValueError(f"corners must be 4 finite (x, y) pixels, got shape {c.shape}")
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
    Kinv = np.linalg.inv(K)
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


def _tangent(n: np.ndarray) -> np.ndarray:
    a = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
    a /= np.linalg.norm(a)
    return np.stack([a, np.cross(n, a)])  # (2, 3): an orthonormal basis of the plane normal to n


def image_normal_cov(T: np.ndarray, homography: np.ndarray, tag_size: float, K: np.ndarray) -> np.ndarray:
    """3x3 covariance of the face normal of pose ``T`` from the image: its four corners, each with the sigma
    :data:`CORNER_PX_SIDE` / side (px) of the refined quad (a homography fitted to the whole template gets
    more precise as the tag grows), propagated through the pose's Jacobian (rotation marginalised over the
    translation)."""
    from .apriltag_refine import _IDEAL, _project  # the ideal corners and their mapping, one definition
    px = _project(np.asarray(homography, np.float64), _IDEAL)
    side = float(np.mean(np.linalg.norm(px - np.roll(px, 1, axis=0), axis=1)))
    obj = np.c_[_IDEAL * tag_size / 2.0, np.zeros(4)]
    K = np.asarray(K, np.float64)

    def proj(p):  # corners under a local perturbation (rotation p[:3] in the camera frame, shift p[3:])
        R = cv2.Rodrigues(p[:3])[0] @ T[:3, :3]
        return cv2.projectPoints(obj, cv2.Rodrigues(R)[0], T[:3, 3] + p[3:], K, None)[0].ravel()

    J = np.zeros((8, 6))
    for i in range(6):
        e = np.zeros(6)
        e[i] = 1e-6 * (1.0 if i < 3 else tag_size)
        J[:, i] = (proj(e) - proj(-e)) / (2 * e[i])
    cov_rot = (CORNER_PX_SIDE / max(side, 1.0)) ** 2 * np.linalg.pinv(J.T @ J)[:3, :3]
    n = T[:3, 2]
    nx = np.array([[0.0, -n[2], n[1]], [n[2], 0.0, -n[0]], [-n[1], n[0], 0.0]])  # dn = dtheta x n = -[n]x dtheta
    return nx @ cov_rot @ nx.T


def fuse_normals(n_img: np.ndarray, cov_img: np.ndarray, n_depth: np.ndarray, cov_depth: np.ndarray) -> np.ndarray:
    """The unit normal that minimises both normals' Mahalanobis distances (linearised in the plane normal to
    ``n_img``): the image dominates where depth is noisy (far, small tags), depth where the image's tilt is
    weak (near-frontal views)."""
    n_depth = n_depth if n_depth @ n_img > 0 else -n_depth
    E = _tangent(n_img)
    Wi = np.linalg.pinv(E @ cov_img @ E.T)
    Wd = np.linalg.pinv(E @ cov_depth @ E.T)
    x = np.linalg.lstsq(Wi + Wd, Wd @ (E @ (n_depth - n_img)), rcond=None)[0]
    n = n_img + E.T @ x
    return n / np.linalg.norm(n)


def _rotate_onto(R: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """R turned by the smallest rotation taking unit vector a onto b (so the in-plane angle stays)."""
    axis = np.cross(a, b)
    s = np.linalg.norm(axis)
    if s < 1e-12:
        return R
    return cv2.Rodrigues(axis / s * np.arctan2(s, a @ b))[0] @ R


def depth_assisted_pose(candidates: list[tuple[np.ndarray, float]], plane: TagPlane, homography: np.ndarray,
                        K: np.ndarray, tag_size: float | None = None) -> tuple[np.ndarray, int]:
    """(T_cam_tag, index into ``candidates`` of the pose kept) from the monocular candidates (T_cam_tag, error)
    and the depth ``plane`` (steps 2-4 of the module docstring); ``homography`` maps ideal tag coordinates to
    pixels (its image of (0, 0) is the tag centre). Without ``tag_size`` the candidate's rotation is kept
    (no step 3)."""
    if not candidates:
        raise ValueError("candidates must hold at least one pose")
    if tag_size is not None and not number(tag_size, "tag_size") > 0:
        raise ValueError(f"tag_size must be > 0 (m), got {tag_size}")
    # Each candidate's face normal, through the depth points' centroid, is a plane: the one the depth fits
    # better wins. (Not the fitted plane's own normal: at 5-7 m a 13 px tag's depth, noisy by 5-7 cm and
    # quantised in 15 cm steps, leaves it tens of degrees off, while its centroid stays within ~1 cm.)
    P = plane.inliers
    rss = []
    for T, _ in candidates:
        r = P @ T[:3, 2]
        rss.append(float(np.sum((r - r.mean()) ** 2)))
    k = int(np.argmin(rss))
    T = candidates[k][0].copy()
    sigma_depth = np.degrees(np.sqrt(np.trace(plane.normal_cov)))
    if tag_size is not None and 0 < sigma_depth <= MAX_DEPTH_NORMAL_SIGMA_DEG:
        n = fuse_normals(T[:3, 2], image_normal_cov(T, homography, tag_size, K), plane.normal, plane.normal_cov)
        T[:3, :3] = _rotate_onto(T[:3, :3], T[:3, 2], n)
    n = T[:3, 2]
    d = float(np.mean(P @ n))
    c = np.asarray(homography, np.float64) @ np.array([0.0, 0.0, 1.0])
    ray = np.linalg.inv(np.asarray(K, np.float64)) @ (c / c[2])
    denom = n @ ray
    if denom > 1e-6 and d > 0:  # the centre's ray meets the plane in front of the camera
        T[:3, 3] = ray * (d / denom)
    return T, k
