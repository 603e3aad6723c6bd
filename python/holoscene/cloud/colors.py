"""Colour attribute: the name of a mean RGB colour (data: a small palette of basic colour words)."""
from __future__ import annotations

import numpy as np

__all__ = ["COLOR_NAMES", "color_name"]

#: Basic colour words and a representative sRGB value each.
COLOR_NAMES: dict[str, tuple[int, int, int]] = {
    "black": (20, 20, 20), "grey": (128, 128, 128), "white": (235, 235, 235), "red": (200, 30, 30),
    "orange": (240, 140, 30), "yellow": (230, 220, 40), "green": (40, 160, 60), "blue": (40, 80, 200),
    "purple": (130, 50, 160), "pink": (240, 150, 190), "brown": (130, 85, 50), "beige": (215, 195, 160),
}


def _lab(rgb: np.ndarray) -> np.ndarray:
    """sRGB 0..255 -> CIE L*a*b* (D65), rows."""
    c = np.asarray(rgb, dtype=float).reshape(-1, 3) / 255.0
    c = np.where(c > 0.04045, ((c + 0.055) / 1.055) ** 2.4, c / 12.92)
    M = np.array([[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722], [0.0193, 0.1192, 0.9505]])
    xyz = c @ M.T / np.array([0.95047, 1.0, 1.08883])
    f = np.where(xyz > 0.008856, np.cbrt(xyz), 7.787 * xyz + 16 / 116)
    return np.stack([116 * f[:, 1] - 16, 500 * (f[:, 0] - f[:, 1]), 200 * (f[:, 1] - f[:, 2])], axis=1)


_NAMES = list(COLOR_NAMES)
_PALETTE_LAB = _lab(np.array(list(COLOR_NAMES.values())))


def color_name(rgb) -> str:
    """Nearest colour word (CIE Lab distance) of an RGB triple in 0..255."""
    lab = _lab(np.asarray(rgb, dtype=float))[0]
    return _NAMES[int(np.argmin(np.linalg.norm(_PALETTE_LAB - lab, axis=1)))]
