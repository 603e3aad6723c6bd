"""An OctoMap from depth frames (pinhole camera, poses T_world_cam in the optical frame), optionally filled on a
worker thread while the caller goes on with the next frame (:meth:`OctoMap3D.insert_cloud` releases the GIL)."""
from __future__ import annotations

import numbers
import time

import numpy as np

from .._validation import number
from ..io.background import BackgroundWriter
from .octomap3d import OctoMap3D, OctoMapConfig

__all__ = ["DepthOctoMapper"]


class DepthOctoMapper:
    """Inserts every ``pixel_step``-th pixel of every ``pixel_step``-th row (starting at ``pixel_step // 2``) of
    each depth frame with depth in (0, ``max_range``] into an :class:`OctoMap3D` of ``resolution`` voxels.

    ``background=True``: :meth:`add` only samples the frame and queues it; one worker thread inserts the
    frames in order, so the map equals the one built in the caller's thread. :meth:`finish` waits for it."""

    def __init__(self, K, width: int, height: int, resolution: float, pixel_step: int, max_range: float,
                 config: OctoMapConfig | None = None, background: bool = False):
        K = np.asarray(K, dtype=np.float64)
        if K.shape != (3, 3):
            raise ValueError(f"K must have shape (3, 3), got {K.shape}")
        if not (np.isfinite(K).all() and K[0, 0] > 0 and K[1, 1] > 0):
            raise ValueError(f"K must be finite with fx, fy > 0, got fx={K[0, 0]!r}, fy={K[1, 1]!r}")
        if not (isinstance(pixel_step, numbers.Integral) and not isinstance(pixel_step, bool) and pixel_step >= 1):
            raise ValueError(f"pixel_step must be an integer >= 1, got {pixel_step!r}")
        pixel_step = int(pixel_step)
        if not number(max_range, "max_range") > 0:
            raise ValueError(f"max_range must be > 0, got {max_range!r}")
        self.map = OctoMap3D(resolution, config)
        self.shape = (int(height), int(width))
        self.max_range = float(max_range)
        s = pixel_step
        v, u = np.mgrid[s // 2: height: s, s // 2: width: s]
        self._v, self._u = v.ravel(), u.ravel()
        self._rays = np.stack([(self._u - K[0, 2]) / K[0, 0], (self._v - K[1, 2]) / K[1, 1],
                               np.ones(self._u.size)], axis=1)
        self._check_budget(resolution, pixel_step)
        self._worker = BackgroundWriter() if background else None  # inserts the frames in order
        self.insert_s = 0.0  #: time spent inserting (on the worker when in the background)
        self.frames = 0

    def _check_budget(self, resolution: float, pixel_step: int) -> None:
        """The deepest frame (every sample at max_range) bounds what any frame can add to the tree, wherever the
        camera is: checked here, before the first frame, against the memory budget."""
        try:
            self.map.check_insert_cloud(self._rays * self.max_range, np.zeros(3), self.max_range)
        except ValueError as e:
            raise ValueError(f"DepthOctoMapper (width x height = {self.shape[1]} x {self.shape[0]}, pixel_step="
                             f"{pixel_step}, max_range={self.max_range:g}, resolution={resolution:g}): one frame's "
                             f"{e}") from None

    def add(self, depth: np.ndarray, T_world_cam: np.ndarray) -> None:
        """Queue (or insert) one depth frame in metres (NaN / <= 0 = no depth) seen from ``T_world_cam``."""
        d = np.asarray(depth)
        if d.shape != self.shape:
            raise ValueError(f"depth must have shape {self.shape}, got {d.shape}")
        T = np.array(T_world_cam, dtype=np.float64)  # a copy: the caller may reuse its array
        if T.shape != (4, 4):
            raise ValueError(f"T_world_cam must have shape (4, 4), got {T.shape}")
        if not np.isfinite(T).all():  # else the worker thread fails later on "points must be finite"
            raise ValueError("T_world_cam must be finite")
        z = d[self._v, self._u].astype(np.float64)  # the samples are a copy too
        self.frames += 1
        if self._worker is None:
            self._insert(z, T)
        else:
            self._worker.submit(self._insert, z, T)

    def _insert(self, z: np.ndarray, T: np.ndarray) -> None:
        t0 = time.perf_counter()
        ok = np.isfinite(z) & (z > 0) & (z <= self.max_range)
        pts = self._rays[ok] * z[ok, None]
        self.map.insert_cloud(pts @ T[:3, :3].T + T[:3, 3], T[:3, 3], self.max_range)
        self.insert_s += time.perf_counter() - t0

    def finish(self) -> OctoMap3D:
        """Wait for the queued frames (re-raising a worker's error) and return the map."""
        if self._worker is not None:
            self._worker.close()
        return self.map
