"""Object models of the indoor world: analytic parts (:class:`Part`), support surfaces (:class:`Surface`)
and the builder of each grammar model (:func:`build_model`), in the object frame (centre of the footprint on
the bottom face, local +y = back, front = -y), plus the pose of an AprilTag quad on a face (:func:`tag_pose`)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..geometry import pose
from .grammar import CATEGORIES

__all__ = ["Part", "Surface", "build_model", "tag_pose", "TAG_OFFSET"]

TAG_OFFSET = 0.0005  # tag quads float 0.5 mm in front of their face (inside the 1 mm GT tolerance)


@dataclass
class Part:
    """One analytic primitive of an object, in the object frame. ``shape`` box (params = size, centred),
    cylinder (params = (radius, height), base at local z = 0), sphere (params = (radius,), centred) or quad
    (params = (width, height), in the local z = 0 plane); ``texture`` plain / wood / tag / screen / fabric."""

    shape: str
    T: np.ndarray
    params: tuple
    color: tuple[int, int, int]
    texture: str = "plain"
    tag_id: int | None = None

    def local_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned (min, max) corners of the part in its object's frame."""
        if self.shape == "box":
            h = np.abs(self.T[:3, :3]) @ (0.5 * np.asarray(self.params))
            return self.T[:3, 3] - h, self.T[:3, 3] + h
        if self.shape == "cylinder":
            r, ht = self.params
            ax = self.T[:3, 2]
            a, b = self.T[:3, 3], self.T[:3, 3] + ht * ax
            ext = r * np.sqrt(np.clip(1 - ax ** 2, 0, 1))
            return np.minimum(a, b) - ext, np.maximum(a, b) + ext
        if self.shape == "sphere":
            r = self.params[0]
            return self.T[:3, 3] - r, self.T[:3, 3] + r
        w, h = self.params
        half = np.abs(self.T[:3, 0]) * w / 2 + np.abs(self.T[:3, 1]) * h / 2
        return self.T[:3, 3] - half, self.T[:3, 3] + half


@dataclass
class Surface:
    """A horizontal support surface of an object (local frame): top at ``z``, rectangle ``rect`` =
    (x0, x1, y0, y1), free height ``clearance``; ``inside`` for boards inside a container."""

    z: float
    rect: tuple[float, float, float, float]
    clearance: float = 1.0
    inside: bool = False
    reserved: list = field(default_factory=list)  # local (x0, x1, y0, y1) rectangles kept free (tags)



def _box(size, center, color, texture="plain") -> Part:
    return Part("box", pose(None, center), tuple(float(v) for v in size), tuple(color), texture)


def _cyl(r, h, base, color, texture="plain") -> Part:
    return Part("cylinder", pose(None, base), (float(r), float(h)), tuple(color), texture)


def _shade(color, f: float) -> tuple[int, int, int]:
    return tuple(int(np.clip(round(c * f), 0, 255)) for c in color)


def build_model(category: str, size: np.ndarray, color, rng: np.random.Generator, standing: bool = False,
                wooden: bool = False):
    """Parts, support surfaces and AprilTag slots of one object (object frame). Tag slot =
    (center, outward normal, up, side length)."""
    w, d, h = (float(v) for v in size)
    model = CATEGORIES[category]["model"]
    wood = "wood" if wooden else "plain"
    parts: list[Part] = []
    surfaces: list[Surface] = []
    slots: list[tuple] = []
    dark = _shade(color, 0.6)
    if model == "block":
        parts.append(_box((w, d, h), (0, 0, h / 2), color, wood))
        if category == "counter":
            parts[-1] = _box((w, d - 0.02, h - 0.04), (0, 0.01, (h - 0.04) / 2), color, wood)
            parts.append(_box((w, d, 0.04), (0, 0, h - 0.02), _shade(color, 0.8)))
        surfaces.append(Surface(h, (-w / 2 + 0.03, w / 2 - 0.03, -d / 2 + 0.03, d / 2 - 0.03)))
        front = -d / 2 + (0.01 if category == "counter" else 0.0)
        ts = min(0.2, 0.7 * h, 0.7 * w)
        slots.append(((0.0, front, min(0.6 * h, h - 0.6 * ts - 0.05)), (0, -1, 0), (0, 0, 1), ts))
    elif model == "desk":
        t = 0.03
        parts.append(_box((w, d, t), (0, 0, h - t / 2), color, wood))
        parts.append(_box((0.4, d - 0.04, h - t), (w / 2 - 0.22, 0, (h - t) / 2), color, wood))  # drawer pedestal
        parts.append(_box((0.03, d - 0.04, h - t), (-w / 2 + 0.035, 0, (h - t) / 2), color, wood))
        parts.append(_box((w - 0.5, 0.02, 0.35), (-0.2, d / 2 - 0.04, h - t - 0.175), dark))
        surfaces.append(Surface(h, (-w / 2 + 0.03, w / 2 - 0.03, -d / 2 + 0.03, d / 2 - 0.03)))
        slots.append(((w / 2 - 0.22, -(d - 0.04) / 2, 0.42), (0, -1, 0), (0, 0, 1), 0.2))
    elif model == "table":
        t, leg = 0.04, 0.05
        parts.append(_box((w, d, t), (0, 0, h - t / 2), color, wood))
        for sx in (-1, 1):
            for sy in (-1, 1):
                parts.append(_box((leg, leg, h - t), (sx * (w / 2 - 0.06), sy * (d / 2 - 0.06), (h - t) / 2), dark))
        ts = 0.2
        tc = (-w / 2 + 0.04 + ts / 2, -d / 2 + 0.04 + ts / 2)
        surf = Surface(h, (-w / 2 + 0.03, w / 2 - 0.03, -d / 2 + 0.03, d / 2 - 0.03))
        surf.reserved.append((tc[0] - ts / 2 - 0.02, tc[0] + ts / 2 + 0.02, tc[1] - ts / 2 - 0.02, tc[1] + ts / 2 + 0.02))
        surfaces.append(surf)
        slots.append(((tc[0], tc[1], h), (0, 0, 1), (0, 1, 0), ts))
    elif model == "chair":
        seat = 0.46
        parts.append(_box((w, d, 0.05), (0, 0, seat - 0.025), color, "fabric"))
        for sx in (-1, 1):
            for sy in (-1, 1):
                parts.append(_box((0.035, 0.035, seat - 0.05), (sx * (w / 2 - 0.03), sy * (d / 2 - 0.03),
                                                                (seat - 0.05) / 2), dark))
        parts.append(_box((w, 0.04, h - seat), (0, d / 2 - 0.02, seat + (h - seat) / 2), color, "fabric"))
    elif model in ("cabinet", "shelf"):
        t = 0.02
        plinth = 0.1 if model == "cabinet" else 0.26
        parts.append(_box((t, d, h), (-w / 2 + t / 2, 0, h / 2), color, wood))
        parts.append(_box((t, d, h), (w / 2 - t / 2, 0, h / 2), color, wood))
        parts.append(_box((w - 2 * t, t, h - plinth), (0, d / 2 - t / 2, plinth + (h - plinth) / 2), dark))
        parts.append(_box((w - 2 * t, d, t), (0, 0, h - t / 2), color, wood))
        parts.append(_box((w - 2 * t, d - t, plinth), (0, -t / 2, plinth / 2), color, wood))  # plinth / bottom
        inner = (-w / 2 + t + 0.01, w / 2 - t - 0.01, -d / 2 + 0.02, d / 2 - t - 0.01)
        if model == "cabinet":
            mid = plinth + (h - plinth - t) / 2
            parts.append(_box((w - 2 * t, d - t, t), (0, -t / 2, mid), color, wood))
            # Left half closed by a door; objects go in the open right half.
            parts.append(_box((w / 2 - t, t, h - plinth - t), (-w / 4, -d / 2 - t / 2, plinth + (h - plinth - t) / 2),
                              _shade(color, 0.9), wood))
            half = (t + 0.01, w / 2 - t - 0.01, inner[2], inner[3])
            surfaces.append(Surface(plinth, half, mid - t / 2 - plinth, inside=True))
            surfaces.append(Surface(mid + t / 2, half, h - t - mid - t / 2, inside=True))
            surfaces.append(Surface(h, (-w / 2 + 0.03, w / 2 - 0.03, -d / 2 + 0.03, d / 2 - 0.03)))
            slots.append(((-w / 4, -d / 2 - t, plinth + 0.55 * (h - plinth)), (0, -1, 0), (0, 0, 1),
                          min(0.2, w / 2 - 0.1)))
        else:
            n_boards = int(rng.integers(3, 5))
            z_levels = np.linspace(plinth, h - t, n_boards + 1)
            for zb in z_levels[1:-1]:
                parts.append(_box((w - 2 * t, d - t, t), (0, -t / 2, zb), color, wood))
            for i in range(n_boards):
                z_lo = plinth if i == 0 else z_levels[i] + t / 2
                z_hi = z_levels[i + 1] - t / 2
                surfaces.append(Surface(z_lo, inner, z_hi - z_lo, inside=True))
            slots.append(((0.0, -d / 2 - 0.0, plinth / 2), (0, -1, 0), (0, 0, 1), min(0.2, plinth - 0.04)))
    elif model == "bed":
        base = 0.3
        parts.append(_box((w, d, base), (0, 0, base / 2), dark, "plain"))
        parts.append(_box((w - 0.04, d - 0.1, h - base), (0, -0.03, base + (h - base) / 2), color, "fabric"))
        parts.append(_box((w, 0.06, 1.0), (0, d / 2 - 0.03, 0.5), _shade(color, 0.7)))
        parts.append(_box((0.5, 0.35, 0.12), (-w / 4, d / 2 - 0.3, h + 0.06), (240, 240, 240), "fabric"))
        slots.append(((0.0, -d / 2, base / 2), (0, -1, 0), (0, 0, 1), 0.2))
    elif model == "sofa":
        seat = 0.42
        parts.append(_box((w - 0.36, d - 0.2, seat), (0, -0.1, seat / 2), color, "fabric"))
        parts.append(_box((w, 0.2, h), (0, d / 2 - 0.1, h / 2), _shade(color, 0.85), "fabric"))
        for sx in (-1, 1):
            parts.append(_box((0.18, d - 0.2, 0.6), (sx * (w / 2 - 0.09), -0.1, 0.3), _shade(color, 0.9), "fabric"))
        slots.append(((0.0, -d / 2, seat / 2), (0, -1, 0), (0, 0, 1), 0.2))
    elif model == "toilet":
        parts.append(_box((w * 0.8, d - 0.2, 0.4), (0, -0.1, 0.2), color))
        parts.append(_box((w, 0.2, h), (0, d / 2 - 0.1, h / 2), color))
    # ---- small objects ----
    elif model == "cylinder":
        parts.append(_cyl(w / 2, h, (0, 0, 0), color))
    elif model == "bottle":
        parts.append(_cyl(w / 2, 0.7 * h, (0, 0, 0), color))
        parts.append(_cyl(w / 5, 0.3 * h, (0, 0, 0.7 * h), color))
    elif model == "box":
        parts.append(_box((w, d, h), (0, 0, h / 2), color))
    elif model == "book":
        if standing:  # on a shelf: spine to the front; thickness along x
            parts.append(_box((h, w, d), (0, 0, d / 2), color))
        else:
            parts.append(_box((w, d, h), (0, 0, h / 2), color))
    elif model == "laptop":
        parts.append(_box((w, d, 0.02), (0, 0, 0.01), color))
        parts.append(_box((w, 0.01, h - 0.02), (0, d / 2 - 0.005, 0.02 + (h - 0.02) / 2), color, "screen"))
    elif model == "monitor":
        parts.append(_box((min(0.25, w), d, 0.02), (0, 0, 0.01), color))
        parts.append(_box((0.05, 0.04, 0.14), (0, d / 4, 0.09), color))
        parts.append(_box((w, 0.04, h - 0.14), (0, d / 2 - 0.06, 0.14 + (h - 0.14) / 2), color, "screen"))
    elif model == "lamp":
        parts.append(_cyl(w / 3, 0.03, (0, 0, 0), _shade(color, 0.5)))
        parts.append(_cyl(0.012, 0.7 * h, (0, 0, 0.03), _shade(color, 0.5)))
        parts.append(_cyl(w / 2, 0.3 * h, (0, 0, 0.7 * h), color))
    elif model == "plant":
        pot_h = 0.35 * h
        r = min(w / 2, (h - pot_h) / 2 + 0.02)
        parts.append(_cyl(w / 3, pot_h, (0, 0, 0), (170, 90, 60)))
        parts.append(Part("sphere", pose(None, (0, 0, h - r)), (float(r),), tuple(color), "foliage"))
    else:
        raise ValueError(f"unknown model {model!r} for {category!r}")
    return parts, surfaces, slots


def tag_pose(T_world_obj: np.ndarray, center, normal, up) -> np.ndarray:
    """Quad frame of a tag on a face: x = tag right (as seen by a viewer in front), y = tag down, z = -normal;
    offset TAG_OFFSET along the normal."""
    n = np.asarray(normal, float)
    u = np.asarray(up, float)
    r = np.cross(u, n)
    R_local = np.column_stack([r, -u, -n])
    c = np.asarray(center, float) + TAG_OFFSET * n
    return T_world_obj @ pose(R_local, c)
