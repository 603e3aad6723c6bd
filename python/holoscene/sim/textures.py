"""Procedural textures and shading for ray-cast images (numpy, vectorised).

Textures are functions of the hit point in the primitive's LOCAL frame (``Hits.local``), so they stick to
moving objects and are identical in the left and right views (stereo-matchable). Noise is a hashed 3D
value noise summed over octaves (fBm); octaves finer than the pixel footprint are faded out (a cheap
anti-aliasing, so distant surfaces do not shimmer differently in the two views).

Shading is Lambertian: ``albedo * (ambient + (1 - ambient) * max(0, n . sun) * lit)``, with optional cast
shadows (one shadow ray per pixel through the same ray caster), and a sky gradient where nothing is hit.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Mapping

import math

import numpy as np

from .render import Hits, Scene

__all__ = ["Material", "value_noise3", "fbm3", "albedo", "shade", "sky_colors", "camera_ray_dirs",
           "default_sun"]

_M1, _M2, _M3 = np.uint32(0x8DA6B343), np.uint32(0xD8163841), np.uint32(0xCB1AB31F)


def _mix(h: np.ndarray) -> np.ndarray:
    """Finalise a uint32 hash (in place) and map it to float32 in [0, 1)."""
    h ^= h >> np.uint32(15)
    h *= np.uint32(0x2C1B3C6D)
    h ^= h >> np.uint32(12)
    h *= np.uint32(0x297A2D39)
    h ^= h >> np.uint32(15)
    return (h >> np.uint32(8)).astype(np.float32) * np.float32(1.0 / (1 << 24))


def value_noise3(p: np.ndarray, seed: int = 0) -> np.ndarray:
    """Smooth 3D value noise in [0, 1) at points ``p`` (N, 3) (lattice spacing 1): hashed lattice values,
    trilinear interpolation with smoothstep weights."""
    p = np.asarray(p)
    if p.dtype != np.float32 and p.dtype != np.float64:
        p = p.astype(np.float64)
    fl = np.floor(p)
    f = (p - fl).astype(np.float32, copy=False)
    i = fl.astype(np.int32).view(np.uint32)
    w = f * f * (np.float32(3.0) - np.float32(2.0) * f)  # smoothstep
    hx0 = i[:, 0] * _M1
    hx1 = hx0 + _M1
    hy = [i[:, 1] * _M2, None]
    hy[1] = hy[0] + _M2
    sd = np.uint32((seed * 0x9E3779B1) & 0xFFFFFFFF)
    hz0 = i[:, 2] * _M3
    hz = [hz0 ^ sd, (hz0 + _M3) ^ sd]
    wx, wy, wz = w[:, 0], w[:, 1], w[:, 2]
    out = np.zeros(len(p), np.float32)
    for dz in (0, 1):
        cz = wz if dz else np.float32(1.0) - wz
        for dy in (0, 1):
            cy = wy if dy else np.float32(1.0) - wy
            hyz = hy[dy] ^ hz[dz]
            c0 = _mix(hx0 ^ hyz)
            c1 = _mix(hx1 ^ hyz)
            out += (c0 + (c1 - c0) * wx) * (cy * cz)
    return out


def fbm3(p: np.ndarray, seed: int = 0, base_scale: float = 1.0, octaves: int = 4, gain: float = 0.55,
         footprint: np.ndarray | None = None) -> np.ndarray:
    """Fractal sum of value noise around 0.5 with the spread of one octave (std ~0.14; not clipped).

    ``base_scale`` is the wavelength (m) of the coarsest octave; each octave halves it. ``footprint`` (N,)
    is the pixel size (m) on the surface: octaves whose wavelength is below ~2-4 pixels are faded out (a
    cheap anti-aliasing; they are not evaluated where fully faded)."""
    # float32 is exact enough here: coordinates stay well below 2^16 lattice cells for street-sized worlds.
    p = np.asarray(p, dtype=np.float32)
    total = np.zeros(len(p), np.float32)
    energy = 0.0
    amp = 1.0
    wavelength = float(base_scale)
    for o in range(octaves):
        energy += amp * amp
        inv, shift, oseed = np.float32(1.0 / wavelength), np.float32(17.31 * o), seed + 101 * o
        if footprint is None:
            total += np.float32(amp) * (value_noise3(p * inv + shift, oseed) - np.float32(0.5))
        else:
            k = np.clip(np.float32(wavelength / 2.0) / footprint - np.float32(1.0), 0.0, 1.0)
            idx = np.nonzero(k > 0)[0]
            if len(idx) == len(p):
                n = value_noise3(p * inv + shift, oseed)
                total += np.float32(amp) * (n - np.float32(0.5)) * k
            elif len(idx):
                n = value_noise3(p[idx] * inv + shift, oseed)
                total[idx] += np.float32(amp) * (n - np.float32(0.5)) * k[idx]
        amp *= gain
        wavelength /= 2.0
    # Normalise by the octaves' energy (not their sum) so the contrast does not shrink with the octave count.
    return np.float32(0.5) + total / np.float32(math.sqrt(energy))


TextureFn = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


@dataclass
class Material:
    """Surface appearance.

    ``color``: base RGB in [0, 1]; ``pattern``: "noise" (fBm modulated colour), "flat" (base colour plus a
    weak fine noise, e.g. paint), "grain" (fine high-contrast grain, asphalt/gravel), "custom" (``texture``
    is called as ``texture(local (N,3), world (N,3), footprint (N,)) -> RGB (N,3) float in [0,1]``);
    ``scale``: wavelength (m) of the coarsest noise octave; ``contrast``: modulation depth (0..1);
    ``tint``: per-channel colour variation depth; ``seed``: texture seed; ``space``: "local" (texture
    coordinates in the primitive frame: it moves with the object) or "world" (seamless across adjacent
    primitives, for static scenery such as sidewalks built from many boxes); ``gain``: amplitude ratio of
    successive octaves (None: 0.7 for "noise", 0.82 for "grain"; higher = more fine detail)."""

    color: tuple[float, float, float] = (0.5, 0.5, 0.5)
    pattern: str = "noise"
    scale: float = 1.0
    contrast: float = 0.6
    tint: float = 0.15
    octaves: int = 5
    seed: int = 0
    space: str = "local"
    gain: float | None = None
    texture: TextureFn | None = field(default=None, repr=False, compare=False)


def albedo(material: Material, local: np.ndarray, world: np.ndarray, footprint: np.ndarray) -> np.ndarray:
    """RGB albedo (N, 3) float32 in [0, 1] of ``material`` at texture coordinates ``local`` (N, 3) (the
    caller picks local or world coordinates per ``material.space``), world points ``world`` (N, 3) and pixel
    footprints (m) ``footprint`` (N,)."""
    n = len(local)
    base = np.asarray(material.color, np.float32)[None, :]
    if material.pattern == "custom":
        if material.texture is None:
            raise ValueError("material.texture must be set for pattern 'custom'")
        rgb = np.asarray(material.texture(local, world, footprint), np.float32)
        if rgb.shape != (n, 3):
            raise ValueError(f"material.texture must return shape ({n}, 3), got {rgb.shape}")
        return np.clip(rgb, 0.0, 1.0)
    if material.pattern == "flat":
        g = fbm3(local, material.seed, material.scale, min(material.octaves, 3), footprint=footprint)
        mod = 1.0 + material.contrast * (g - 0.5)
        return np.clip(base * mod[:, None], 0.0, 1.0)
    if material.pattern not in ("noise", "grain"):
        raise ValueError(f"material.pattern must be noise, flat, grain or custom, got {material.pattern!r}")
    g = fbm3(local, material.seed, material.scale, material.octaves,
             gain=material.gain if material.gain is not None else (0.7 if material.pattern == "noise" else 0.82),
             footprint=footprint)
    mod = 1.0 + 2.0 * material.contrast * (g - 0.5)
    rgb = base * mod[:, None]
    if material.tint > 0:
        t = fbm3(local, material.seed + 7, material.scale * 2.0, 1, footprint=footprint)
        rgb = rgb * (1.0 + material.tint * (np.stack([t, 1.0 - t, t * 0.5 + 0.25], axis=1) - 0.5))
    return np.clip(rgb, 0.0, 1.0)


def default_sun() -> np.ndarray:
    """Unit direction TOWARDS the sun (world, z up): elevation ~50 deg, from the south-west."""
    d = np.array([-0.45, -0.55, 0.95])
    return d / np.linalg.norm(d)


def camera_ray_dirs(K: np.ndarray, T_world_cam: np.ndarray, width: int, height: int) -> np.ndarray:
    """Unit world ray directions (H, W, 3) of every pixel centre (float32)."""
    M = (np.asarray(T_world_cam, np.float64)[:3, :3] @ np.linalg.inv(np.asarray(K, np.float64))).astype(np.float32)
    u = np.arange(width, dtype=np.float32)
    v = np.arange(height, dtype=np.float32)
    d = (u[None, :, None] * M[:, 0] + v[:, None, None] * M[:, 1]) + M[:, 2]
    d /= np.sqrt(np.einsum("hwc,hwc->hw", d, d))[..., None]
    return d


def sky_colors(dirs: np.ndarray, up: np.ndarray = np.array([0.0, 0.0, 1.0])) -> np.ndarray:
    """Sky gradient (..., 3) float32 for unit directions: pale near the horizon, deeper blue up high."""
    e = np.clip(dirs @ up, -1.0, 1.0)[..., None].astype(np.float32)
    horizon = np.array([0.85, 0.88, 0.92], np.float32)
    zenith = np.array([0.35, 0.52, 0.85], np.float32)
    t = np.sqrt(np.clip(e, 0.0, 1.0))
    return horizon * (1 - t) + zenith * t


def shade(hits: Hits, materials: Mapping[int, Material], K: np.ndarray, T_world_cam: np.ndarray,
          scene: Scene | None = None, sun: np.ndarray | None = None, ambient: float = 0.35,
          up: np.ndarray = np.array([0.0, 0.0, 1.0]), noise_sigma: float = 0.0, seed: int = 0,
          default: Material | None = None) -> np.ndarray:
    """Shade a ray-cast frame into an (H, W, 3) uint8 RGB image.

    ``materials`` maps the material ids of ``hits.material`` to :class:`Material` (missing ids use
    ``default``, or raise ValueError if it is None). With ``scene`` given, cast shadows are traced towards
    ``sun``. ``noise_sigma`` adds seeded Gaussian sensor noise (grey levels)."""
    H, W = hits.depth.shape
    sun = default_sun() if sun is None else np.asarray(sun, np.float64) / np.linalg.norm(sun)
    img = np.empty((H * W, 3), np.float32)
    dirs = camera_ray_dirs(K, T_world_cam, W, H).reshape(-1, 3)
    valid = hits.valid.ravel()
    miss_idx = np.flatnonzero(~valid)
    hit_idx = np.flatnonzero(valid)
    if len(miss_idx):
        img[miss_idx] = sky_colors(dirs[miss_idx], up)
    if len(hit_idx):
        mat = hits.material.ravel()[hit_idx]
        local = hits.local.reshape(-1, 3)[hit_idx]
        world = hits.point.reshape(-1, 3)[hit_idx]
        normal = hits.normal.reshape(-1, 3)[hit_idx].astype(np.float64)
        f = 0.5 * (K[0, 0] + K[1, 1])
        cos = np.abs(np.einsum("ij,ij->i", normal, dirs[hit_idx]))
        footprint = (hits.distance.ravel()[hit_idx] / np.float32(f) /
                     np.sqrt(np.maximum(cos, 0.05)).astype(np.float32)).astype(np.float32)
        np.maximum(footprint, np.float32(1e-9), out=footprint)
        alb = np.empty((len(mat), 3), np.float32)
        order = np.argsort(mat, kind="stable")
        mids, starts = np.unique(mat[order], return_index=True)
        ends = np.r_[starts[1:], len(order)]
        for mid, a, b in zip(mids, starts, ends):
            m = materials.get(int(mid), default)
            if m is None:
                raise ValueError(f"materials has no entry for material id {int(mid)} and no default was given")
            if m.space not in ("local", "world"):
                raise ValueError(f"material.space must be 'local' or 'world', got {m.space!r}")
            sel = order[a:b]
            w_sel = world[sel]
            coords = w_sel if m.space == "world" else local[sel]
            alb[sel] = albedo(m, coords, w_sel, footprint[sel])
        lam = np.clip(normal @ sun, 0.0, 1.0)
        if scene is not None:
            lit_idx = np.flatnonzero(lam > 0)
            if len(lit_idx):
                origins = world[lit_idx] + normal[lit_idx] * 1e-3
                shadowed = scene.occluded(origins, np.broadcast_to(sun, origins.shape), 1e3)
                lam[lit_idx[shadowed]] = 0.0
        # Hemispheric ambient (sky above, ground below) + direct sun.
        amb = ambient * (0.8 + 0.2 * (normal @ np.asarray(up, np.float64)))
        light = (amb + (1.0 - ambient) * lam).astype(np.float32)
        img[hit_idx] = alb * light[:, None]
    img *= np.float32(255.0)
    if noise_sigma > 0:
        img += np.random.default_rng(seed).standard_normal(img.shape, dtype=np.float32) * np.float32(noise_sigma)
    img += np.float32(0.5)
    np.clip(img, 0, 255, out=img)
    return img.astype(np.uint8).reshape(H, W, 3)
