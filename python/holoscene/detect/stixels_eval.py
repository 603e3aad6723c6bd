"""Stixels and obstacle hypotheses against the street simulator's ground truth (``labels/NNNNNN.json``, exact
``disp_gt``): the one definition of a correct stixel, a road-only band and a found object, shared by the tests
and ``benchmarks/stixels_sim_street.py``.

* A GT car/van/truck/pedestrian box *covers* a band when the band's centre column lies in the box (object closer
  than ``max_depth`` m, occluded < 5 %, not truncated; only columns >= ``min_col``, e.g. where SGM can match).
  The band is *correct* when it holds a stixel whose base row is within max(3 px, 15 % of the box height) of the
  box bottom and whose depth is within 10 % + 0.5 m + half the object's footprint diagonal of the GT depth.
* A band is *road-only* when no GT obstacle pixel (GT disparity above the true road line by > 0.5 px) nearer
  than ``max_depth`` falls in it; a stixel there is a false one.
* A GT pedestrian (vehicle) closer than ``max_depth``, occluded < 20 %, not truncated, is *found* when its best
  hypothesis of its kind has IoU >= 0.5.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .evaluate import iou_matrix
from .stixels import Stixels

__all__ = ["StixelMatch", "match_stixels", "road_only_bands", "OBJECT_CLASSES", "VEHICLE_CLASSES"]

OBJECT_CLASSES = ("car", "van", "truck", "pedestrian")
VEHICLE_CLASSES = ("car", "van", "truck")


@dataclass
class StixelMatch:
    """Counts of one or more frames (``+`` adds them)."""

    covered: int = 0
    correct: int = 0
    objects: dict = field(default_factory=lambda: {"pedestrian": [0, 0], "vehicle": [0, 0]})  # [GT, found]
    base_errors: list = field(default_factory=list)   # px, stixel base row - box bottom, on covered bands
    depth_errors: list = field(default_factory=list)  # m, stixel depth - GT depth

    def __add__(self, other: "StixelMatch") -> "StixelMatch":
        return StixelMatch(self.covered + other.covered, self.correct + other.correct,
                           {k: [a + b for a, b in zip(v, other.objects[k])] for k, v in self.objects.items()},
                           self.base_errors + other.base_errors, self.depth_errors + other.depth_errors)


def match_stixels(st: Stixels, labels: dict, hypotheses: dict, max_depth: float, min_col: int = 0) -> StixelMatch:
    """Compare one frame's stixels and ``hypotheses`` ({"pedestrian": (N, 4), "vehicle": (M, 4)}) with its GT."""
    m = StixelMatch()
    centres = st.u0 + 0.5 * (st.u1 - st.u0)
    for o in labels.get("objects", []):
        if o["class"] not in OBJECT_CLASSES:
            continue
        z = o["location_cam"][2]
        if z > max_depth or o["truncated"] > 0:
            continue
        x0, y0, x1, y1 = o["box"]
        _, w, length = o["dimensions_hwl"]
        if o["occluded"] < 0.05:
            tol_z = 0.1 * z + 0.5 + 0.5 * math.hypot(w, length)
            for k in np.flatnonzero((centres >= max(x0, min_col)) & (centres < x1)):
                m.covered += 1
                if not st.valid[k]:
                    continue
                be = int(st.base_row[k]) + 1 - y1
                de = float(st.depth[k]) - z
                m.base_errors.append(be)
                m.depth_errors.append(de)
                m.correct += abs(be) <= max(3.0, 0.15 * (y1 - y0)) and abs(de) <= tol_z
        if o["occluded"] < 0.2 and x0 >= min_col:
            kind = "pedestrian" if o["class"] == "pedestrian" else "vehicle"
            boxes = hypotheses.get(kind, np.zeros((0, 4)))
            m.objects[kind][0] += 1
            m.objects[kind][1] += bool(len(boxes) and iou_matrix([o["box"]], boxes).max() >= 0.5)
    return m


def road_only_bands(gt_disparity: np.ndarray, focal: float, baseline: float, cy: float, camera_height: float,
                    max_depth: float, stixel_width: int = 5) -> np.ndarray:
    """(bands,) bool: bands of ``stixel_width`` columns without a GT obstacle pixel nearer than ``max_depth``
    (the true road line of a level camera at ``camera_height``: d = baseline / height * (v - cy))."""
    h, w = gt_disparity.shape
    v = np.arange(h, dtype=np.float64)[:, None]
    with np.errstate(invalid="ignore"):
        obst = (gt_disparity > baseline / camera_height * (v - cy) + 0.5) & (gt_disparity >= focal * baseline / max_depth)
    nb = -(-w // stixel_width)
    pad = np.zeros((h, nb * stixel_width), bool)
    pad[:, :w] = obst
    return ~pad.reshape(h, nb, stixel_width).any(axis=(0, 2))
