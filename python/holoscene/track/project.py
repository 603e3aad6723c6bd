"""Image boxes of tracks at their predicted positions: the last detected box moved to where the prediction
projects in the current camera and scaled by the change of depth. Used for the boxes of coasting tracks and as
the image-overlap term of the assignment (:class:`BoxPredictor`)."""
from __future__ import annotations

import numpy as np

from .lift import CameraGeometry
from .tracker import Track

__all__ = ["predicted_box", "predicted_boxes", "coasting_boxes", "BoxPredictor"]


def predicted_boxes(position: np.ndarray, anchor: np.ndarray, box: np.ndarray, cam: CameraGeometry,
                    T_world_base: np.ndarray) -> np.ndarray:
    """(n, 4) boxes for tracks at ``position`` (n, 2) whose ``box`` (n, 4) was measured with ``anchor`` (n, 6):
    surface point (x, y, z), depth, centre (x, y). NaN rows: no anchor, behind the camera or outside the image."""
    position = np.asarray(position, np.float64).reshape(-1, 2)
    anchor = np.asarray(anchor, np.float64).reshape(-1, 6)
    box = np.asarray(box, np.float64).reshape(-1, 4)
    T_cw = np.linalg.inv(np.asarray(T_world_base, np.float64) @ cam.T_base_cam)
    surface = np.c_[anchor[:, 0:2] + position - anchor[:, 4:6], anchor[:, 2]]   # the surface moves with the centre
    p = surface @ T_cw[:3, :3].T + T_cw[:3, 3]
    out = np.full((len(position), 4), np.nan)
    ok = np.isfinite(p).all(1) & (p[:, 2] > 0.5) & (anchor[:, 3] > 0)
    if not ok.any():
        return out
    uv = (p[ok] / p[ok, 2:3]) @ cam.K.T
    s = anchor[ok, 3] / p[ok, 2]
    w = (box[ok, 2] - box[ok, 0]) * s
    h = (box[ok, 3] - box[ok, 1]) * s
    u, v = uv[:, 0] + 0.5, uv[:, 1] + 0.5
    W, H = cam.image_size
    b = np.stack([np.maximum(u - w / 2, 0.0), np.maximum(v - h, 0.0), np.minimum(u + w / 2, float(W)),
                  np.minimum(v, float(H))], axis=1)
    good = (b[:, 2] - b[:, 0] >= 2) & (b[:, 3] - b[:, 1] >= 2)
    b[~good] = np.nan
    out[ok] = b
    return out


def predicted_box(track: Track, cam: CameraGeometry, T_world_base: np.ndarray) -> tuple[float, ...] | None:
    """:func:`predicted_boxes` of one reported track (None where it has no box)."""
    if track.anchor is None or not np.isfinite(track.anchor).all():
        return None
    b = predicted_boxes(np.array([track.position]), np.array([track.anchor]), np.array([track.box]), cam,
                        T_world_base)[0]
    return None if not np.isfinite(b).all() else tuple(float(v) for v in b)


def coasting_boxes(tracks: list[Track], cam: CameraGeometry, T_world_base: np.ndarray) -> list[Track]:
    """``tracks`` with the ones missed in this frame given the box their prediction projects to (dropped when it
    leaves the image)."""
    out = []
    for t in tracks:
        if t.misses:
            box = predicted_box(t, cam, T_world_base)
            if box is None:
                continue
            t.box = box
        out.append(t)
    return out


class BoxPredictor:
    """``predictor(position, anchor, box)`` for :meth:`MultiObjectTracker.update` in the current camera pose."""

    def __init__(self, cam: CameraGeometry, T_world_base: np.ndarray) -> None:
        self.cam, self.T = cam, np.asarray(T_world_base, np.float64)

    def __call__(self, position: np.ndarray, anchor: np.ndarray, box: np.ndarray) -> np.ndarray:
        return predicted_boxes(position, anchor, box, self.cam, self.T)
