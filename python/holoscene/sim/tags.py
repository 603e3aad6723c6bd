"""Exact pinhole images of a single printed AprilTag at a known pose: the ground truth for tests and
benchmarks of the tag detector's corners and pose (the indoor simulator draws tags through its ray caster)."""
from __future__ import annotations

import cv2
import numpy as np

from ..detect.apriltag import apriltag_bitmap, tag_quad_cells

__all__ = ["render_tag_image"]


def render_tag_image(family: str, tag_id: int, tag_size: float, T_cam_tag, K, shape=(480, 640),
                     background: int = 128, supersample: int = 16, area_samples: int = 4) -> np.ndarray:
    """(H, W) uint8 image of tag ``tag_id`` whose detected quad (:func:`~holoscene.detect.tag_quad_cells`) has
    side ``tag_size`` (m), at pose ``T_cam_tag`` (4x4; tag frame x right, y down, z into the tag, origin at the
    quad's centre, as libapriltag's pose), seen by a pinhole camera ``K`` (OpenCV pixel convention), on a
    ``background`` grey. Each pixel is the mean over its area (``area_samples`` x ``area_samples`` sub-pixels,
    each bilinear in a ``supersample``-times enlarged bitmap), as a camera integrates light: a point-sampled
    warp would give aliased, stair-stepped edges that carry no sub-pixel position."""
    T = np.asarray(T_cam_tag, dtype=np.float64)
    K = np.asarray(K, dtype=np.float64)
    if T.shape != (4, 4) or not np.isfinite(T).all():
        raise ValueError(f"T_cam_tag must be a finite 4x4 matrix, got shape {T.shape}")
    if K.shape != (3, 3) or not np.isfinite(K).all():
        raise ValueError(f"K must be a finite 3x3 matrix, got shape {K.shape}")
    if not tag_size > 0:
        raise ValueError(f"tag_size must be > 0, got {tag_size}")
    if int(area_samples) < 1:
        raise ValueError(f"area_samples must be >= 1, got {area_samples}")
    u, a = int(supersample), int(area_samples)
    big = cv2.resize(apriltag_bitmap(family, tag_id), None, fx=u, fy=u, interpolation=cv2.INTER_NEAREST)
    first, last = tag_quad_cells(family)
    cell = tag_size / (last - first)  # metres per bitmap cell
    mid = (first + last) / 2.0
    # enlarged-bitmap pixel (centre convention) -> tag plane (x, y, 1) -> image
    A = np.array([[cell / u, 0, (0.5 / u - mid) * cell], [0, cell / u, (0.5 / u - mid) * cell], [0, 0, 1.0]])
    H = K @ np.column_stack([T[:3, 0], T[:3, 1], T[:3, 3]]) @ A
    # image pixel -> sub-pixel grid a times finer (centre convention on both)
    S = np.array([[a, 0, (a - 1) / 2.0], [0, a, (a - 1) / 2.0], [0, 0, 1.0]])
    h, w = int(shape[0]), int(shape[1])
    fine = np.full((h * a, w * a), background, np.uint8)
    cv2.warpPerspective(big, S @ H, (w * a, h * a), dst=fine, flags=cv2.INTER_LINEAR,
                        borderMode=cv2.BORDER_TRANSPARENT)
    return fine if a == 1 else cv2.resize(fine, (w, h), interpolation=cv2.INTER_AREA)
