"""The image box of a track that coasts through a missed detection: its last detected box moved to where the
prediction projects in the current camera and scaled by the change of depth."""
from __future__ import annotations

import numpy as np

from .lift import CameraGeometry
from .tracker import Track

__all__ = ["predicted_box"]


def predicted_box(track: Track, cam: CameraGeometry, T_world_base: np.ndarray) -> tuple[float, ...] | None:
    """``track.box`` moved and scaled to the track's predicted position (None: no anchor, behind the camera,
    or outside the image)."""
    if track.anchor is None or not np.isfinite(track.anchor).all():
        return None
    ax, ay, az, depth0 = track.anchor
    T_cw = np.linalg.inv(np.asarray(T_world_base, np.float64) @ cam.T_base_cam)
    p = T_cw[:3, :3] @ np.array([track.position[0], track.position[1], az]) + T_cw[:3, 3]
    if p[2] <= 0.5 or depth0 <= 0:
        return None
    u, v = (cam.K @ (p / p[2]))[:2]
    s = depth0 / p[2]
    x0, y0, x1, y1 = track.box
    w, h = (x1 - x0) * s, (y1 - y0) * s
    u += 0.5
    v += 0.5
    box = (u - w / 2, v - h, u + w / 2, v)
    W, H = cam.image_size
    bx = (max(box[0], 0.0), max(box[1], 0.0), min(box[2], float(W)), min(box[3], float(H)))
    if bx[2] - bx[0] < 2 or bx[3] - bx[1] < 2:
        return None
    return bx
