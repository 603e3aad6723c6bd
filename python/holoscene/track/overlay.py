"""Overlay image of one frame's tracks: box, id and class, and the velocity arrow (where the track will be in
``horizon`` seconds, projected into the image)."""
from __future__ import annotations

import cv2
import numpy as np

from .lift import CameraGeometry
from .tracker import Track

__all__ = ["draw_tracks"]


def _colour(track_id: int) -> tuple[int, int, int]:
    h = (track_id * 47) % 180
    hsv = np.uint8([[[h, 220, 255]]])
    return tuple(int(v) for v in cv2.cvtColor(hsv, cv2.COLOR_HSV2RGB)[0, 0])


def _project(cam: CameraGeometry, T_cam_world: np.ndarray, p_world: np.ndarray) -> np.ndarray | None:
    pc = T_cam_world[:3, :3] @ p_world + T_cam_world[:3, 3]
    if pc[2] <= 0.1:
        return None
    uv = cam.K @ (pc / pc[2])
    return uv[:2]


def draw_tracks(image: np.ndarray, tracks: list[Track], cam: CameraGeometry, T_world_base: np.ndarray,
                horizon: float = 1.0) -> np.ndarray:
    """RGB copy of ``image`` with the tracks drawn on it."""
    img = np.ascontiguousarray(np.asarray(image, np.uint8).copy())
    if img.ndim == 2:
        img = cv2.cvtColor(img, cv2.COLOR_GRAY2RGB)
    T_cam_world = np.linalg.inv(np.asarray(T_world_base, np.float64) @ cam.T_base_cam)
    for t in tracks:
        col = _colour(t.id)
        x0, y0, x1, y1 = (int(round(v)) for v in t.box)
        cv2.rectangle(img, (x0, y0), (x1, y1), col, 1 if t.misses else 2)
        speed = float(np.hypot(*t.velocity))
        cv2.putText(img, f"{t.id} {t.category} {speed:.1f}m/s", (x0, max(y0 - 3, 8)), cv2.FONT_HERSHEY_SIMPLEX, 0.35,
                    col, 1, cv2.LINE_AA)
        a = _project(cam, T_cam_world, np.array([t.position[0], t.position[1], 0.0]))
        b = _project(cam, T_cam_world, np.array([t.position[0] + horizon * t.velocity[0],
                                                 t.position[1] + horizon * t.velocity[1], 0.0]))
        if a is not None and b is not None and np.isfinite(a).all() and np.isfinite(b).all():
            pa = (int(round(a[0])), int(round(a[1])))
            pb = (int(round(np.clip(b[0], -1e4, 1e4))), int(round(np.clip(b[1], -1e4, 1e4))))
            cv2.arrowedLine(img, pa, pb, col, 2, cv2.LINE_AA, tipLength=0.25)
    return img
