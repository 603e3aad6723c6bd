"""Keyframe group filter (system B): groups of N frames, filtered, pushed into local scene graphs.

Frames enter the *active group*. When it holds N frames (default 50) it is copied to the *optimal group* and
filtered: the observations are merged into objects (:func:`.extraction.extract_objects`); an object is a fake
detection, and dropped, when it is infrequent and discrete - detected in fewer than ``min_frames`` frames or in
less than ``min_rate`` of the group's frames in which its centre is in view and not occluded (checked on each
frame's pose and a subsampled depth image); the kept objects carry their averaged position and size. The
filtered group is handed to ``on_group`` (which recomputes relations and attributes, runs MAP and pushes the
local scene graph); the second half of the group (frames N/2+1 .. N) stays as the start of the next one, so
consecutive groups overlap by N/2 frames. :meth:`finish` flushes the last, partial group. The filter
keeps a pose and a coarse depth per view (:meth:`views_of`), so the same rule can run again on the global
graph, where a fake seen twice in the few frames of a group that had it in view shows up as rare over the whole
sequence (``global_min_frames``, ``global_min_rate``; :meth:`.merge.GlobalGraphBuilder.drop_fakes`). A frame
taken from (almost) the pose of a kept view with (almost) its depth (``global_view_distance``,
``global_view_angle``, ``global_view_depth``) counts as one more frame of that view instead of being stored, so a
camera that stands still or patrols the same path adds no memory: what is kept grows with the distinct views,
not with time.
"""
from __future__ import annotations

import math
from array import array
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..config import Config, option
from .extraction import ExtractedObject, ExtractionConfig, Observation, extract_objects, merge_observations
from .model import Box3D
from .rows import RowConfig, split_rows
from .tag_objects import is_tag_object

__all__ = ["KGFConfig", "FrameRecord", "KeyframeGroupFilter", "entry_fraction"]


def entry_fraction(origins: np.ndarray, box: Box3D, targets: np.ndarray | None = None) -> np.ndarray:
    """Per camera origin (N, 3), where the segment origin -> box centre (or -> ``targets`` (N, 3), points inside
    the box) enters the upright ``box``, as a fraction of its length (0 when the origin is inside; slab method in
    the box's frame). The entry point's camera depth is this fraction times the target's, since depth grows
    linearly along a ray."""
    ctr = np.asarray(box.center, dtype=float)
    o = np.atleast_2d(np.asarray(origins, dtype=float)) - ctr
    c, s = math.cos(box.yaw), math.sin(box.yaw)

    def to_box(x: np.ndarray) -> np.ndarray:
        return np.stack([c * x[:, 0] + s * x[:, 1], -s * x[:, 0] + c * x[:, 1], x[:, 2]], axis=1)

    local = to_box(o)
    d = -local if targets is None else to_box(np.atleast_2d(np.asarray(targets, dtype=float)) - ctr) - local
    h = 0.5 * np.asarray(box.size, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = (-h - local) / d, (h - local) / d
    # an axis the segment runs parallel to bounds nothing (the target, and so the segment, is inside that slab)
    near = np.where(np.abs(d) > 1e-12, np.minimum(t1, t2), -np.inf)
    return np.clip(near.max(axis=1), 0.0, 1.0)


@dataclass
class KGFConfig(Config):
    """Settings of :class:`KeyframeGroupFilter`."""

    group_size: int = option(50, ge=2, doc="N, frames per group")
    min_frames: int = option(2, ge=1, doc="an object detected in fewer frames of a group is a fake ...")
    min_rate: float = option(0.25, ge=0, le=1, doc="... or in less than this share of the frames that see it")
    depth_step: int = option(4, ge=1, doc="subsampling of the depth kept per frame for the visibility check")
    occlusion_margin: float = option(0.15, ge=0, doc="m in front of an object's near side that occludes it")
    occlusion_by_box: bool = option(False, doc="the near side is where the sight line to the centre enters the "
                                    "object's box (off: half the box diagonal before the centre, which lets a wall "
                                    "hide nothing behind it within 0.3-1 m: a shelf backed against a wall counts "
                                    "as in view from the next room and can be removed as a fake; off by default: on "
                                    "held-out sequences it also kept duplicates, BENCHMARKS.md sgworst9; with "
                                    "``merge.covisible`` no better on held-out ones either, sgdup10)")
    truncation_weight: bool = option(False, doc="with occlusion_by_box, the global rule counts a view by the share "
                                     "of the object's projected box inside the image (a detector misses what the "
                                     "image edge cuts: a fridge seen a third inside was 'in view'; off: on dev it also kept duplicate fragments "
                                     "of furniture, BENCHMARKS.md sgworst9)")
    box_margin: float = option(0.08, ge=0, doc="with occlusion_by_box: m of depth before the entry point that "
                               "occludes (below a wall's thickness, 0.1 m, so the wall before an object backed "
                               "against it hides it; above the depth noise of a Kinect-class sensor within ~4 m)")
    global_min_frames: int = option(50, ge=1, doc="after the global merge, an object seen in fewer frames (50: "
                                    "a group's worth; was 3, which kept every fake seen thrice) ...")
    global_min_rate: float = option(0.25, ge=0, le=1, doc="... and in less than this share of the frames that "
                                    "had it in view is a fake (the filter's rule over the whole sequence)")
    global_depth_step: int = option(16, ge=1, doc="subsampling of the depth kept per frame for the global rule")
    global_view_distance: float = option(0.02, ge=0, doc="a frame within this distance (m) ...")
    global_view_angle: float = option(1.0, ge=0, doc="... and this rotation (deg) of the last kept view, whose ...")
    global_view_depth: float = option(0.05, ge=0, doc="... coarse depth is within this (m) of the view's on 99 % of "
                                      "its pixels, counts as that view again for the global rule (0, 0, 0: every "
                                      "frame is a view)")
    split_rows: bool = option(True, doc="an extracted object whose observations hold two detections of one frame "
                              "side by side in 3D (each a whole object's size, centres apart) is split into the "
                              "objects of the row (:func:`.rows.split_rows`: books in a row, plates) before the "
                              "fake test (off: the extraction's objects as they are; BENCHMARKS.md sgbook11)")
    rows: RowConfig = field(default_factory=RowConfig)
    extraction: ExtractionConfig = field(default_factory=ExtractionConfig)


@dataclass
class FrameRecord:
    """What the filter keeps of one frame."""

    index: int
    observations: list[Observation]
    T_world_cam: np.ndarray
    depth_small: np.ndarray | None  # subsampled depth (NaN = none), or None: every object counts as in view


class KeyframeGroupFilter:
    """See the module docstring. ``K`` and ``image_size`` (w, h) define the visibility check."""

    def __init__(self, K: np.ndarray, image_size: tuple[int, int], config: KGFConfig | None = None,
                 on_group: Callable[[list[ExtractedObject], list[FrameRecord]], None] | None = None) -> None:
        self.cfg = config or KGFConfig()
        self.K = np.asarray(K, dtype=float)
        self.size = image_size
        self.on_group = on_group
        self.active: list[FrameRecord] = []
        # Without on_group the flushed groups are kept here; with it they are handed over and not kept (a long
        # run would otherwise hold every group's objects and observations: the scene-graph soak, issue 13).
        self.groups: list[list[ExtractedObject]] = []
        self.removed = 0  # fake objects removed over all groups
        self._fresh = 0  # frames in the active group not yet part of a flushed group
        # The distinct views' poses, coarse depths and frame counts, for the global rule's visibility (views_of).
        self._poses: list[np.ndarray] = []
        self._coarse: list[np.ndarray | None] = []
        self._weight: list[int] = []
        self._cells: dict[tuple[int, int, int], list[int]] = {}  # position hash of the views
        # frame index -> its view (12 bytes a frame, beside the pipeline's 136): which frames saw an object
        self._frame_index, self._frame_view = array("q"), array("i")

    def add_frame(self, index: int, observations: list[Observation], T_world_cam: np.ndarray,
                  depth: np.ndarray | None = None) -> list[ExtractedObject] | None:
        """Add one frame; returns the filtered objects when this frame completed a group."""
        s = self.cfg.depth_step
        small = None if depth is None else np.ascontiguousarray(np.asarray(depth, dtype=np.float32)[::s, ::s])
        self.active.append(FrameRecord(index, list(observations), np.asarray(T_world_cam, dtype=float), small))
        self._frame_index.append(int(index))
        self._frame_view.append(self._add_view(np.asarray(T_world_cam, dtype=float), depth))
        self._fresh += 1
        if len(self.active) >= self.cfg.group_size:
            out = self._flush()
            self.active = self.active[self.cfg.group_size // 2:]
            self._fresh = 0
            return out
        return None

    def _add_view(self, T: np.ndarray, depth: np.ndarray | None) -> int:
        """Keep a frame as a new view, or count it as one more frame of a kept view taken from (almost) the same
        pose with the same depth (looked up in a hash of the views' positions: a revisited place is found too);
        returns the view's index."""
        g, d = self.cfg.global_depth_step, self.cfg.global_view_distance
        coarse = None if depth is None else np.asarray(depth, dtype=np.float32)[::g, ::g].copy()
        cell = tuple(np.floor(T[:3, 3] / d).astype(np.int64)) if d > 0 else None
        if cell is not None:
            near = (self._cells.get((cell[0] + i, cell[1] + j, cell[2] + k), ())
                    for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1))
            for v in (v for vs in near for v in vs):
                other = self._poses[v]
                cos = np.clip((np.trace(other[:3, :3].T @ T[:3, :3]) - 1.0) / 2.0, -1.0, 1.0)
                if (np.linalg.norm(T[:3, 3] - other[:3, 3]) <= d and np.degrees(np.arccos(cos)) <= self.cfg.global_view_angle
                        and self._same_depth(coarse, self._coarse[v])):
                    self._weight[v] += 1  # the same view again (a still camera, a patrol): no new memory
                    return v
            self._cells.setdefault(cell, []).append(len(self._poses))
        self._poses.append(T)
        self._coarse.append(coarse)
        self._weight.append(1)
        return len(self._poses) - 1

    def _same_depth(self, a: np.ndarray | None, b: np.ndarray | None) -> bool:
        """Coarse depths that would give the same visibility: equal NaN pattern and within global_view_depth on
        99 % of the pixels (something that moved in front of the camera makes a new view)."""
        if a is None or b is None:
            return a is None and b is None
        if a.shape != b.shape:
            return False
        fa, fb = np.isfinite(a), np.isfinite(b)
        close = np.abs(np.where(fa, a, 0.0) - np.where(fb, b, 0.0)) <= self.cfg.global_view_depth
        return bool(((fa == fb) & (~fa | close)).mean() >= 0.99)

    def finish(self) -> list[ExtractedObject] | None:
        """Flush the last group if it holds frames no earlier group covered."""
        if not self.active or self._fresh == 0:
            return None
        self._fresh = 0
        return self._flush()

    # ---- the optimal group ----------------------------------------------------------------------
    def in_view(self, center: np.ndarray, near: float, rec: FrameRecord, box: Box3D | None = None) -> bool:
        """Is a point in the frame's view and not hidden behind depth more than ``occlusion_margin`` nearer than
        ``near`` before it - or, with ``box`` (the point its centre), more than ``box_margin`` nearer than where
        the sight line enters the box?"""
        T_cam_world = np.linalg.inv(rec.T_world_cam)
        p = T_cam_world[:3, :3] @ center + T_cam_world[:3, 3]
        if p[2] <= 0.1:
            return False
        u, v = (self.K @ (p / p[2]))[:2]
        w, h = self.size
        if not (0 <= u < w and 0 <= v < h):
            return False
        if rec.depth_small is None:
            return True
        s = self.cfg.depth_step
        d = rec.depth_small[min(int(v) // s, rec.depth_small.shape[0] - 1), min(int(u) // s, rec.depth_small.shape[1] - 1)]
        if box is None:
            front = p[2] - near - self.cfg.occlusion_margin
        else:
            front = p[2] * float(entry_fraction(rec.T_world_cam[:3, 3], box)[0]) - self.cfg.box_margin
        return not (np.isfinite(d) and d > 0 and d < front)

    def views_of(self, center: np.ndarray, near: float, box: Box3D | None = None) -> float:
        """In how many of all frames added so far a point is in view and not hidden (:meth:`in_view` on every
        kept view, vectorised, on a depth subsampled by ``global_depth_step``, each view counting its frames;
        ``box``: the near side by its box, as there, and with ``truncation_weight`` each frame counted by the
        share of the box's projection inside the image)."""
        if not self._poses:
            return 0
        ok = self._visible_views(center, near, box)
        weight = np.asarray(self._weight, dtype=float)
        if box is not None and self.cfg.truncation_weight:
            weight = weight * self._inside_share(np.stack(self._poses), box)
        return float(weight[ok].sum()) if box is not None and self.cfg.truncation_weight else int(weight[ok].sum())

    def frames_in_view(self, frames, box: Box3D, share: float = 0.5) -> set[int]:
        """Which of ``frames`` (indices given to :meth:`add_frame`) had the object of ``box`` in view: at least
        ``share`` of nine points of it (its centre and the points halfway to its corners) in the image of the
        frame's kept view and not hidden - no depth more than ``box_margin`` before where the sight line to the
        point enters the box (the rule of ``occlusion_by_box`` on each point: a chair's seat hidden behind a
        table while its back is in sight is in view). Frames never added are not in view."""
        if not (isinstance(share, (int, float)) and 0.0 < share <= 1.0):
            raise ValueError(f"share must be in (0, 1], got {share!r}")
        q = np.fromiter(frames, np.int64)
        if not self._poses or not len(q):
            return set()
        idx, view = np.frombuffer(self._frame_index, np.int64), np.frombuffer(self._frame_view, np.int32)
        order = np.argsort(idx, kind="stable")
        pos = np.clip(np.searchsorted(idx[order], q), 0, len(idx) - 1)
        known = idx[order][pos] == q
        views = np.unique(view[order][pos][known])
        if not len(views):  # none of the frames was added
            return set()
        signs = np.array([[0, 0, 0]] + [[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
        cy, sy = math.cos(box.yaw), math.sin(box.yaw)
        loc = 0.25 * signs * np.asarray(box.size, dtype=float)
        pts = np.asarray(box.center, float) + np.stack([cy * loc[:, 0] - sy * loc[:, 1],
                                                        sy * loc[:, 0] + cy * loc[:, 1], loc[:, 2]], axis=1)
        T = np.stack([self._poses[v] for v in views])
        p = np.einsum("nji,nkj->nki", T[:, :3, :3], pts[None] - T[:, None, :3, 3])  # (V, 9, 3) camera frame
        z = p[..., 2]
        ok = z > 0.1
        zs = np.where(ok, z, 1.0)
        u = self.K[0, 0] * p[..., 0] / zs + self.K[0, 2]
        v = self.K[1, 1] * p[..., 1] / zs + self.K[1, 2]
        w, h = self.size
        ok &= (u >= 0) & (u < w) & (v >= 0) & (v < h)
        g = self.cfg.global_depth_step
        for a, vi in enumerate(views):
            d = self._coarse[vi]
            if d is None or not ok[a].any():
                continue
            front = z[a] * entry_fraction(np.repeat(T[a, None, :3, 3], len(pts), 0), box, pts) - self.cfg.box_margin
            uu = np.minimum(np.where(ok[a], u[a], 0).astype(int) // g, d.shape[1] - 1)
            vv = np.minimum(np.where(ok[a], v[a], 0).astype(int) // g, d.shape[0] - 1)
            dk = d[vv, uu]
            ok[a] &= ~(np.isfinite(dk) & (dk > 0) & (dk < front))
        seen = set(views[ok.mean(axis=1) >= share].tolist())
        return {int(f) for f, k, vi in zip(q, known, view[order][pos]) if k and int(vi) in seen}

    def _visible_views(self, center: np.ndarray, near: float, box: Box3D | None) -> np.ndarray:
        """Per kept view, is the point in view and not hidden (see :meth:`views_of`)?"""
        T = np.stack(self._poses)
        p = np.einsum("nji,nj->ni", T[:, :3, :3], np.asarray(center, float)[None] - T[:, :3, 3])  # camera frame
        z = p[:, 2]
        ok = z > 0.1
        zs = np.where(ok, z, 1.0)
        u = self.K[0, 0] * p[:, 0] / zs + self.K[0, 2]
        v = self.K[1, 1] * p[:, 1] / zs + self.K[1, 2]
        w, h = self.size
        ok &= (u >= 0) & (u < w) & (v >= 0) & (v < h)
        g = self.cfg.global_depth_step
        if box is None:
            front = z - near - self.cfg.occlusion_margin
        else:
            front = z * entry_fraction(T[:, :3, 3], box) - self.cfg.box_margin
        for k in np.flatnonzero(ok):
            d = self._coarse[k]
            if d is None:
                continue
            dk = d[min(int(v[k]) // g, d.shape[0] - 1), min(int(u[k]) // g, d.shape[1] - 1)]
            if np.isfinite(dk) and 0 < dk < front[k]:
                ok[k] = False
        return ok

    def _inside_share(self, T: np.ndarray, box: Box3D) -> np.ndarray:
        """Per view (poses ``T``), the share of the box's projected bounding rectangle (its 8 corners, depth
        clipped at 0.1 m) that lies inside the image."""
        h = 0.5 * np.asarray(box.size, dtype=float)
        c, s = math.cos(box.yaw), math.sin(box.yaw)
        signs = np.array([[x, y, zz] for x in (-1, 1) for y in (-1, 1) for zz in (-1, 1)], dtype=float)
        loc = signs * h
        corners = np.asarray(box.center, dtype=float) + np.stack(
            [c * loc[:, 0] - s * loc[:, 1], s * loc[:, 0] + c * loc[:, 1], loc[:, 2]], axis=1)
        p = np.einsum("nji,nkj->nki", T[:, :3, :3], corners[None] - T[:, None, :3, 3])  # (N, 8, 3) camera frame
        z = np.maximum(p[..., 2], 0.1)
        u = self.K[0, 0] * p[..., 0] / z + self.K[0, 2]
        v = self.K[1, 1] * p[..., 1] / z + self.K[1, 2]
        w, hh = self.size
        u0, u1, v0, v1 = u.min(1), u.max(1), v.min(1), v.max(1)
        area = np.maximum(u1 - u0, 1e-9) * np.maximum(v1 - v0, 1e-9)
        inside = np.clip(np.minimum(u1, w) - np.maximum(u0, 0), 0, None) * np.clip(np.minimum(v1, hh) - np.maximum(v0, 0), 0, None)
        return np.clip(inside / area, 0.0, 1.0)

    def filter_group(self, frames: list[FrameRecord]) -> list[ExtractedObject]:
        """Merge a group's observations and drop the fake objects (module docstring)."""
        objs = extract_objects((o for f in frames for o in f.observations), self.cfg.extraction)
        if self.cfg.split_rows:
            objs = [part for ob in objs for part in self._split(ob)]
        kept = []
        need = min(self.cfg.min_frames, len(frames))
        for ob in objs:
            c = np.asarray(ob.box.center)
            near = 0.5 * float(np.linalg.norm(ob.box.size))
            seen = set(ob.frames)
            box = ob.box if self.cfg.occlusion_by_box else None
            visible = sum(1 for f in frames if f.index in seen or self.in_view(c, near, f, box))
            # a decoded AprilTag is a fiducial, not a detector's fake (scenegraph.tag_objects)
            if is_tag_object(ob.observations) or (ob.n_frames >= need
                                                  and ob.n_frames >= self.cfg.min_rate * max(visible, 1)):
                kept.append(ob)
            else:
                self.removed += 1
        return kept

    def _split(self, ob: ExtractedObject) -> list[ExtractedObject]:
        """``split_rows``: the objects side by side that ``ob`` holds (``[ob]`` when none)."""
        parts = split_rows(ob.observations, self.cfg.rows)
        if len(parts) == 1:
            return [ob]
        return [merge_observations(p, elongation_yaw=self.cfg.extraction.elongation_yaw) for p in parts]

    def _flush(self) -> list[ExtractedObject]:
        frames = list(self.active)
        kept = self.filter_group(frames)
        if self.on_group is not None:
            self.on_group(kept, frames)
        else:
            self.groups.append(kept)
        return kept
