"""Completing partial boxes with the learned size prior (system B).

Depth shows only the faces turned to the camera: a monitor or laptop seen from the front is fitted to its screen or
lid (the base behind it is not in the depth its detection box covers), a chair seen from behind to its back, a
counter seen from its end to that end. Such a box is implausibly thin along the direction the camera looked. The
S-AOG priors learn each category's box extents from labelled scenes (:meth:`.priors.ScenePriors.size_quantile`);
:func:`complete_sizes` grows a merged box whose extent along the viewing direction is below a low quantile of the
category's short side (``thin_axis``: its thinner horizontal side; else the side nearest the viewing direction;
``whole_other_side``: only when the other side is a whole one, so fragments stay as they are),
keeping the face the camera saw and moving the far face away from the camera (about the centre when the camera
saw that side edge-on), and stops at the first other object's box behind it (known occupied space). Categories without a learned size are unchanged.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from ..config import Config, option
from .extraction import ExtractedObject
from .model import Box3D

__all__ = ["SizePriorConfig", "complete_sizes", "mean_camera"]

SIDEWAYS = 0.25  # |cos| of the angle between the viewing direction and the side below which it was seen sideways
VERTICAL_TOLERANCE = 0.02  # boxes overlapping in height by less than this (m) are stacked (a supporter), not a stop


@dataclass
class SizePriorConfig(Config):
    """Settings of :func:`complete_sizes` (``size_prior:`` in the scene-graph config)."""

    enabled: bool = option(False, doc="grow boxes implausibly thin along the viewing direction to the category's "
                           "learned short side (priors with sizes; off: BENCHMARKS.md sgsize11)")
    below: float = option(0.05, ge=0, le=1, doc="an extent along the viewing direction below this quantile of the "
                          "category's learned short side is a partial view")
    target: float = option(0.5, ge=0, le=1, doc="such an extent grows to this quantile (the strength)")
    stop_at_objects: bool = option(True, doc="the growth stops at another object's box behind the seen face")
    whole_other_side: bool = option(True, doc="complete only a box whose other horizontal side is at least that "
                                    "low quantile too (a partial view shows the whole width; a box small both ways "
                                    "is a fragment or a misfit, not a hidden depth)")
    thin_axis: bool = option(True, doc="complete the box's thinner horizontal side (a mean camera position over "
                             "many frames says little about which side was hidden); off: the side nearest the "
                             "viewing direction only")


def mean_camera(frames: Sequence[int], camera_positions: np.ndarray) -> np.ndarray | None:
    """Mean camera position (x, y, z) over the object's ``frames`` (rows of ``camera_positions``), None if none."""
    idx = [f for f in frames if 0 <= f < len(camera_positions)]
    return np.asarray(camera_positions)[idx].mean(axis=0) if idx else None


def _interval(box: Box3D, origin: np.ndarray, axis: np.ndarray, side: np.ndarray) -> tuple[float, float, float, float]:
    """The footprint of ``box`` projected on ``axis`` and ``side`` (unit vectors) from ``origin``: (lo, hi) twice."""
    c, s = math.cos(box.yaw), math.sin(box.yaw)
    hx, hy = 0.5 * box.size[0], 0.5 * box.size[1]
    pts = np.array([[box.center[0] + c * u - s * v, box.center[1] + s * u + c * v]
                    for u in (-hx, hx) for v in (-hy, hy)]) - origin
    a, b = pts @ axis, pts @ side
    return float(a.min()), float(a.max()), float(b.min()), float(b.max())


def complete_sizes(objects: Sequence[ExtractedObject], priors, camera_of: Callable[[ExtractedObject], np.ndarray | None],
                   config: SizePriorConfig | None = None) -> list[ExtractedObject]:
    """``objects`` with every partial box completed along its viewing direction (module doc). ``camera_of(ob)``:
    where the camera stood when it saw ``ob`` (e.g. :func:`mean_camera` of its frames), None: unchanged.
    Unchanged also when ``config.enabled`` is off, without priors, or for a category without a learned size."""
    cfg = config or SizePriorConfig()
    objs = list(objects)
    if not cfg.enabled or priors is None or not hasattr(priors, "size_quantile"):
        return objs
    out = []
    for i, ob in enumerate(objs):
        out.append(_complete(ob, i, objs, priors, camera_of(ob), cfg))
    return out


def _complete(ob: ExtractedObject, i: int, objs: Sequence[ExtractedObject], priors, cam, cfg: SizePriorConfig):
    if cam is None or not priors.has_sizes(ob.category):
        return ob
    low = priors.size_quantile(ob.category, "short", cfg.below)
    want = priors.size_quantile(ob.category, "short", cfg.target)
    b = ob.box
    centre = np.asarray(b.center[:2], dtype=float)
    view = centre - np.asarray(cam[:2], dtype=float)
    if low is None or want is None or float(np.linalg.norm(view)) < 1e-6:
        return ob
    c, s = math.cos(b.yaw), math.sin(b.yaw)
    axes = [np.array([c, s]), np.array([-s, c])]
    if cfg.thin_axis:
        k = int(b.size[1] < b.size[0])
    else:  # the box axis closest to the viewing direction
        k = int(abs(axes[1] @ view) > abs(axes[0] @ view))
    d = float(b.size[k])
    if d >= low or want <= d or (cfg.whole_other_side and float(b.size[1 - k]) < low):
        return ob
    along = float(axes[k] @ view) / float(np.linalg.norm(view))
    axis = axes[k] * (1.0 if along >= 0 else -1.0)  # pointing away from the camera
    side = axes[1 - k]
    if abs(along) < SIDEWAYS:  # seen from the side: no hidden side to tell, grow about the centre
        near = -0.5 * want
    else:
        near = -0.5 * d  # the seen face, in the axis coordinate from the centre
    far = near + want
    lo_h, hi_h = b.bottom, b.top
    hs = 0.5 * float(b.size[1 - k])
    for j, other in enumerate(objs if cfg.stop_at_objects else ()):  # stop at known occupied space behind the seen face
        if j == i:
            continue
        ob_ = other.box
        if min(hi_h, ob_.top) - max(lo_h, ob_.bottom) <= VERTICAL_TOLERANCE:
            continue
        a0, a1, s0, s1 = _interval(ob_, centre, axis, side)
        if s1 <= -hs or s0 >= hs or a1 <= near:
            continue
        if a0 < 0.5 * d:  # overlapping the fitted box already: no evidence of free space from it
            continue
        far = min(far, a0)
    if far <= 0.5 * d:
        return ob
    shift = 0.5 * (near + far)
    new_c = (b.center[0] + axis[0] * shift, b.center[1] + axis[1] * shift, b.center[2])
    size = list(b.size)
    size[k] = far - near
    return dataclasses.replace(ob, box=Box3D(new_c, tuple(size), b.yaw))
