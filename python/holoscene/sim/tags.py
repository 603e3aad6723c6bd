"""Exact pinhole images of a single printed AprilTag at a known pose: the ground truth for tests and
benchmarks of the tag detector's corners and pose (the indoor simulator draws tags through its ray caster)."""
from __future__ import annotations

import cv2
import numpy as np

from ..detect.apriltag import apriltag_bitmap, tag_quad_cells

__all__ = ["render_tag_image"]


def render_tag_image(family: str, tag_id: int, tag_size: float, T_cam_tag, K, shape=(480, 640),
                     background: int = 128, supersample: int = 16) -> np.ndarray:
    """(H, W) uint8 image of tag ``tag_id`` whose detected quad (:func:`~holoscene.detect.tag_quad_cells`) has
    side ``tag_size`` (m), at pose ``T_cam_tag`` (4x4; tag frame x right, y down, z into the tag, origin at the
    quad's centre, as libapriltag's pose), seen by a pinhole camera ``K`` (OpenCV pixel convention), area-
    sampled from a ``supersample``-times enlarged bitmap on a ``background`` grey."""
    T = np.asarray(T_cam_tag, dtype=np.float64)
    K = np.asarray(K, dtype=np.float64)
    if T.shape != (4, 4) or not np.isfinite(T).all():
        raise ValueError(f"T_cam_tag must be a finite 4x4 matrix, got shape {T.shape}")
    if K.shape != (3, 3) or not np.isfinite(K).all():
        raise ValueError(f"K must be a finite 3x3 matrix, got shape {K.shape}")
    if not tag_size > 0:
        raise ValueError(f"tag_size must be > 0, got {tag_size}")
    u = int(supersample)
    big = cv2.resize(apriltag_bitmap(family, tag_id), None, fx=u, fy=u, interpolation=cv2.INTER_NEAREST)
    first, last = tag_quad_cells(family)
    cell = tag_size / (last - first)  # metres per bitmap cell
    mid = (first + last) / 2.0
    # enlarged-bitmap pixel (centre convention) -> tag plane (x, y, 1) -> image
    A = np.array([[cell / u, 0, (0.5 / u - mid) * cell], [0, cell / u, (0.5 / u - mid) * cell], [0, 0, 1.0]])
    H = K @ np.column_stack([T[:3, 0], T[:3, 1], T[:3, 3]]) @ A
    img = np.full(tuple(shape), background, np.uint8)
    cv2.warpPerspective(big, H, (int(shape[1]), int(shape[0])), dst=img, flags=cv2.INTER_AREA,
                        borderMode=cv2.BORDER_TRANSPARENT)
    return img
