"""Ray casting over analytic primitives (box, cylinder, sphere, infinite plane, quad).

The C++ caster (``holoscene._core.sim``) uses a BVH over the finite primitives, runs in parallel over image
rows with the GIL released, and returns exact per-pixel geometry that the simulators shade and turn into
ground truth (depth, disparity, instance ids, laser ranges).

Conventions
-----------
* Poses are rigid 4x4 matrices ``T_world_prim`` (the primitive's local frame in the world).
* Camera frame as OpenCV: x right, y down, z forward; the centre of pixel (u, v) is at integer (u, v), so
  the ray of pixel (u, v) is ``K^-1 (u, v, 1)``: a hit point projects back exactly onto its pixel.
* Box: centred on its frame, full extents ``size`` along local x, y, z.
* Cylinder: axis = local +z, **base at local z = 0**, top at z = height, closed by caps.
* Sphere: local frame world-aligned at the centre.
* Plane: infinite; local frame (u, v, n) from the normal (n = +z gives u = world x, v = world y), local
  coordinates measured from ``point``.
* Quad: two-sided rectangle, local x in [-w/2, w/2], y in [-h/2, h/2], z = 0, normal = local +z
  (AprilTags, posters, lane markings, windows).
* Normals always face the ray origin.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import _core
from .._validation import check_memory

__all__ = ["Scene", "Hits", "PRIM_BOX", "PRIM_CYLINDER", "PRIM_SPHERE", "PRIM_PLANE", "PRIM_QUAD"]

PRIM_BOX, PRIM_CYLINDER, PRIM_SPHERE, PRIM_PLANE, PRIM_QUAD = 0, 1, 2, 3, 4
# Hits per pixel: depth, distance, prim_id, material, object_id (4 bytes each), point and local (24), normal (12)
HIT_BYTES = 5 * 4 + 2 * 24 + 12


def _matrix(a, shape: tuple[int, ...], name: str) -> np.ndarray:
    arr = np.asarray(a, dtype=np.float64)
    if arr.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got NaN/inf entries")
    return np.ascontiguousarray(arr)


def _scalar(v, name: str) -> float:
    try:
        f = float(v)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {type(v).__name__}") from None
    if not np.isfinite(f) or f <= 0:
        raise ValueError(f"{name} must be finite and > 0, got {f}")
    return f


def _int(v, name: str) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
        raise ValueError(f"{name} must be an int, got {type(v).__name__}")
    return int(v)


@dataclass
class Hits:
    """Per-pixel result of :meth:`Scene.cast_camera` (H x W, vectors H x W x 3).

    ``depth`` (float32) is z in the camera frame, ``distance`` (float32) the Euclidean range, both +inf on
    miss; ``prim_id``, ``material`` and ``object_id`` are int32 with -1 on miss; ``point`` (float64, world)
    and ``local`` (float64, primitive frame) are NaN on miss; ``normal`` (float32, world, unit, facing the
    camera) is 0 on miss."""

    depth: np.ndarray
    distance: np.ndarray
    prim_id: np.ndarray
    material: np.ndarray
    object_id: np.ndarray
    point: np.ndarray
    normal: np.ndarray
    local: np.ndarray

    @property
    def valid(self) -> np.ndarray:
        """Boolean H x W mask of pixels that hit something."""
        return self.prim_id >= 0

    @property
    def shape(self) -> tuple[int, int]:
        """(H, W) of the rendered image."""
        return self.depth.shape  # type: ignore[return-value]


class Scene:
    """A scene of analytic primitives to ray cast.

    Every ``add_*`` returns the primitive id (consecutive from 0, the value found in ``Hits.prim_id``).
    ``material`` is a free user integer returned with every hit (used for shading); ``object_id`` groups
    primitives into objects (``Hits.object_id``, -1 = background)."""

    def __init__(self) -> None:
        self._scene = _core.sim.Scene()
        self._object_ids: list[int] = []
        self._lut: np.ndarray | None = None

    # ---- building -------------------------------------------------------------------------------------
    def _added(self, prim: int, object_id) -> int:
        self._object_ids.append(int(object_id))
        self._lut = None
        return prim

    def add_box(self, T_world_box, size, material: int, object_id: int = -1) -> int:
        """Box centred on ``T_world_box`` with full extents ``size`` (3,) in its local frame."""
        size = _matrix(size, (3,), "size")
        if np.any(size <= 0):
            raise ValueError(f"size must be > 0 on every axis, got {size.tolist()}")
        prim = self._scene.add_box(_matrix(T_world_box, (4, 4), "T_world_box"), size, _int(material, "material"))
        return self._added(prim, _int(object_id, "object_id"))

    def add_cylinder(self, T_world_prim, radius: float, height: float, material: int, object_id: int = -1) -> int:
        """Closed cylinder, axis local +z, base at local z = 0, top at z = ``height``."""
        prim = self._scene.add_cylinder(_matrix(T_world_prim, (4, 4), "T_world_prim"), _scalar(radius, "radius"),
                                        _scalar(height, "height"), _int(material, "material"))
        return self._added(prim, _int(object_id, "object_id"))

    def add_sphere(self, center, radius: float, material: int, object_id: int = -1) -> int:
        """Sphere of ``radius`` at ``center`` (3,)."""
        prim = self._scene.add_sphere(_matrix(center, (3,), "center"), _scalar(radius, "radius"),
                                      _int(material, "material"))
        return self._added(prim, _int(object_id, "object_id"))

    def add_plane(self, point, normal, material: int, object_id: int = -1) -> int:
        """Infinite plane through ``point`` with ``normal`` (both (3,), normal non-zero)."""
        normal = _matrix(normal, (3,), "normal")
        if np.linalg.norm(normal) < 1e-12:
            raise ValueError("normal must be non-zero, got (0, 0, 0)")
        prim = self._scene.add_plane(_matrix(point, (3,), "point"), normal, _int(material, "material"))
        return self._added(prim, _int(object_id, "object_id"))

    def add_quad(self, T_world_quad, width: float, height: float, material: int, object_id: int = -1) -> int:
        """Two-sided rectangle in the local z = 0 plane, x in [-w/2, w/2], y in [-h/2, h/2]."""
        prim = self._scene.add_quad(_matrix(T_world_quad, (4, 4), "T_world_quad"), _scalar(width, "width"),
                                    _scalar(height, "height"), _int(material, "material"))
        return self._added(prim, _int(object_id, "object_id"))

    # ---- queries --------------------------------------------------------------------------------------
    def __len__(self) -> int:
        return self._scene.size()

    @property
    def object_ids(self) -> np.ndarray:
        """(P,) int32 object id of every primitive."""
        if self._lut is None:
            self._lut = np.asarray(self._object_ids, dtype=np.int32)
        return self._lut

    def primitive(self, prim_id: int) -> dict:
        """``{"type", "T_world_prim", "params", "material", "object_id"}`` of one primitive."""
        d = dict(self._scene.primitive(_int(prim_id, "prim_id")))
        d["object_id"] = self._object_ids[prim_id]
        return d

    def bounds(self, prim_id: int) -> tuple[np.ndarray, np.ndarray]:
        """World axis-aligned bounds (lo, hi) of a primitive (planes: +-inf)."""
        lo, hi = self._scene.bounds(_int(prim_id, "prim_id"))
        return np.asarray(lo), np.asarray(hi)

    def build(self) -> None:
        """Build the BVH now (otherwise done lazily by the first cast after a change)."""
        self._scene.build()

    # ---- casting --------------------------------------------------------------------------------------
    def cast_camera(self, K, T_world_cam, width: int, height: int) -> Hits:
        """Ray cast a pinhole camera (OpenCV frame) with intrinsics ``K`` (3, 3) at ``T_world_cam`` (4, 4)."""
        K = _matrix(K, (3, 3), "K")
        width, height = _int(width, "width"), _int(height, "height")
        if width <= 0 or height <= 0:
            raise ValueError(f"width and height must be > 0, got {width} and {height}")
        check_memory(f"cast_camera width x height = {width} x {height} ({HIT_BYTES} bytes of Hits a pixel)",
                     float(width) * height * HIT_BYTES)
        d = self._scene.cast_camera(K, _matrix(T_world_cam, (4, 4), "T_world_cam"), width, height)
        prim = d["prim_id"]
        lut = self.object_ids
        obj = np.full(prim.shape, -1, np.int32)
        if len(lut):
            hit = prim >= 0
            obj[hit] = lut[prim[hit]]
        return Hits(depth=d["depth"], distance=d["distance"], prim_id=prim, material=d["material"], object_id=obj,
                    point=d["point"], normal=d["normal"], local=d["local"])

    def cast_rays(self, origins, directions, max_range: float) -> tuple[np.ndarray, np.ndarray]:
        """Cast N rays; returns ``(distance (N,) float64, prim_id (N,) int32)``, +inf / -1 when nothing is
        hit within ``max_range``. Directions are normalised (zero ones raise ValueError). ``origins`` may
        be a single (3,) point shared by all rays."""
        o, d = self._rays(origins, directions)
        return self._scene.cast_rays(o, d, _scalar(max_range, "max_range"))

    def occluded(self, origins, directions, max_range: float) -> np.ndarray:
        """Any-hit query (shadow rays): (N,) bool, True where the ray hits something within ``max_range``.
        Same argument rules as :meth:`cast_rays`; faster because traversal stops at the first hit."""
        o, d = self._rays(origins, directions)
        return self._scene.cast_occlusion(o, d, _scalar(max_range, "max_range"))

    @staticmethod
    def _rays(origins, directions) -> tuple[np.ndarray, np.ndarray]:
        d = np.ascontiguousarray(np.asarray(directions, dtype=np.float64))
        if d.ndim != 2 or d.shape[1] != 3:
            raise ValueError(f"directions must have shape (N, 3), got {d.shape}")
        o = np.asarray(origins, dtype=np.float64)
        if o.shape == (3,):
            o = np.broadcast_to(o, d.shape)
        o = np.ascontiguousarray(o)
        if o.ndim != 2 or o.shape[1] != 3:
            raise ValueError(f"origins must have shape (N, 3) or (3,), got {o.shape}")
        return o, d
