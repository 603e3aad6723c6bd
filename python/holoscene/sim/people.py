"""Rendered standing people on a textured road, with exact tight boxes (test and benchmark images for the
pedestrian detectors; no photo data set is downloaded).

A person is drawn with OpenCV primitives, anti-aliased at 1/8 pixel: head (skin), neck, torso and arms
(shirt), legs and feet (trousers, shoes) in a walking pose. The figure spans ``h`` pixels from the top of the
head to the soles, and its tight box is the bounding box of everything drawn (arms and feet included), so
the box is exact to the pixel. The background is a fBm value-noise asphalt with a vertical brightness
gradient, lane markings and a kerb, then a light blur and sensor noise (seeded).
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .textures import fbm3

__all__ = ["Person", "road_background", "draw_person", "render_people"]

_SUB = 3  # OpenCV drawing shift: coordinates in 1/8 pixel
_S = 1 << _SUB


@dataclass(frozen=True)
class Person:
    """A standing person: horizontal centre ``cx``, head top ``top``, height ``height`` (pixels); ``stride``
    (feet apart, fraction of the height), ``arm_swing`` (hands away from the hips, fraction) and the clothes'
    RGB colours."""

    cx: float
    top: float
    height: float
    stride: float = 0.18
    arm_swing: float = 0.04
    shirt: tuple[int, int, int] = (60, 70, 120)
    trousers: tuple[int, int, int] = (35, 35, 45)
    skin: tuple[int, int, int] = (205, 160, 130)


def road_background(height: int, width: int, seed: int = 0) -> np.ndarray:
    """(H, W, 3) float32 asphalt: fBm noise, brighter towards the bottom, two dashed lane markings, a kerb."""
    ys, xs = np.mgrid[0:height, 0:width].astype(np.float32)
    p = np.stack([xs.ravel() / 6.0, ys.ravel() / 6.0, np.zeros(xs.size, np.float32)], axis=1)
    n = fbm3(p, seed=seed, octaves=4).reshape(height, width)
    grey = 95.0 + 70.0 * (n - n.mean()) + np.linspace(-12.0, 12.0, height, dtype=np.float32)[:, None]
    img = np.repeat(grey[:, :, None], 3, axis=2)
    img[..., 2] += 4.0  # a slightly blue asphalt
    for frac in (0.2, 0.8):  # dashed lane markings, low in the image
        x = int(frac * width)
        for y0 in range(int(0.75 * height), height, 40):
            img[y0:y0 + 20, x - 3:x + 3] = 200.0
    img[int(0.72 * height):int(0.72 * height) + 4] += 50.0  # kerb edge
    return img


def draw_person(img: np.ndarray, person: Person) -> tuple[float, float, float, float]:
    """Draw ``person`` into ``img`` (H, W, 3) in place; returns its tight box [x0, y0, x1, y1] (x1/y1 exclusive,
    the pixel extent of the drawing as it would be measured on the mask)."""
    h, cx, y0 = float(person.height), float(person.cx), float(person.top)
    mask = np.zeros(img.shape[:2], np.uint8)

    def P(x: float, y: float) -> tuple[int, int]:
        return int(round((cx + x * h) * _S)), int(round((y0 + y * h) * _S))

    def t(f: float) -> int:
        return max(1, int(round(f * h)))

    def line(a, b, color, f):
        for dst, col in ((img, color), (mask, 255)):
            cv2.line(dst, P(*a), P(*b), col, t(f), cv2.LINE_AA, _SUB)

    def poly(pts, color):
        for dst, col in ((img, color), (mask, 255)):
            cv2.fillPoly(dst, [np.array([P(*q) for q in pts], np.int32)], col, cv2.LINE_AA, _SUB)

    def ellipse(c, ax, ay, color, a0=0, a1=360):
        for dst, col in ((img, color), (mask, 255)):
            cv2.ellipse(dst, P(*c), (int(ax * h * _S), int(ay * h * _S)), 0, a0, a1, col, -1, cv2.LINE_AA, _SUB)

    s, a = person.stride, person.arm_swing
    trousers, shirt, skin = (tuple(float(v) for v in c) for c in (person.trousers, person.shirt, person.skin))
    shoes = (25.0, 20.0, 20.0)
    # Legs from the hips to the ankles, feet pointing outwards; the soles touch y = 1.
    line((-0.04, 0.50), (-s / 2, 0.965), trousers, 0.075)
    line((0.04, 0.50), (s / 2, 0.965), trousers, 0.075)
    line((-s / 2, 0.975), (-s / 2 - 0.05, 0.98), shoes, 0.04)
    line((s / 2, 0.975), (s / 2 + 0.05, 0.98), shoes, 0.04)
    # Torso with rounded shoulders, arms hanging down and slightly away from the hips.
    poly([(-0.12, 0.17), (0.12, 0.17), (0.10, 0.53), (-0.10, 0.53)], shirt)
    ellipse((0.0, 0.185), 0.12, 0.04, shirt, 180, 360)
    line((-0.12, 0.19), (-0.12 - a, 0.50), shirt, 0.055)
    line((0.12, 0.19), (0.12 + a, 0.50), shirt, 0.055)
    ellipse((-0.12 - a, 0.51), 0.025, 0.03, skin)
    ellipse((0.12 + a, 0.51), 0.025, 0.03, skin)
    # Neck and head.
    line((0.0, 0.10), (0.0, 0.16), skin, 0.05)
    ellipse((0.0, 0.068), 0.055, 0.068, skin)
    ellipse((0.0, 0.035), 0.056, 0.04, (50.0, 35.0, 25.0), 180, 360)  # hair
    ys, xs = np.nonzero(mask >= 128)
    if len(xs) == 0:
        raise ValueError(f"person {person} lies outside the image")
    return float(xs.min()), float(ys.min()), float(xs.max() + 1), float(ys.max() + 1)


def render_people(height: int, width: int, people: list[Person] | tuple[Person, ...] = (), seed: int = 0,
                  noise: float = 3.0) -> tuple[np.ndarray, list[tuple[float, float, float, float]]]:
    """An (H, W, 3) uint8 RGB road image with ``people`` drawn on it, and their tight boxes (same order)."""
    img = road_background(height, width, seed)
    boxes = [draw_person(img, p) for p in people]
    img = cv2.GaussianBlur(img, (0, 0), 0.7)
    img += np.random.default_rng([seed, 1]).normal(0.0, noise, img.shape).astype(np.float32)
    return np.ascontiguousarray(np.clip(img + 0.5, 0, 255).astype(np.uint8)), boxes
