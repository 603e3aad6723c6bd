"""Structured 3D scene graph of an RGB-D sequence (system B end to end; ``holoscene scenegraph``).

Per frame: RGB + depth (TUM layout, :mod:`holoscene.io.tum_rgbd`) + the frame's detections JSON
(``detections/<t>.json`` or ``--detections DIR``) + the camera pose (``groundtruth.txt``; without it the first
frame is the origin, gravity comes from its depth and later poses from RGB-D odometry) -> one upright world box
per detection (:func:`holoscene.cloud.fit_object_boxes`). Then, for the three variants of the seed's ablation:

* ``base``: every observation merged into objects (:func:`.extraction.extract_objects`), relations, graph;
* ``base_map``: the same objects under the MAP parse graph (S-AOG priors);
* ``full``: keyframe group filter (groups of N frames, fakes removed, MAP per group -> local scene graphs),
  local graphs merged into the global graph by eq. 10-12, the filter's fake rule once more over the whole
  sequence, relations recomputed, MAP per room.

Bad input (unreadable or missing frames, RGB/depth size mismatch, malformed detections, detections files of no
frame, boxes with no depth) is skipped with a warning and counted in the summary.
"""
from __future__ import annotations

import json
import logging
import time
from collections import Counter
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Literal

import cv2
import numpy as np

from ..cloud import GravityConfig, ObjectBoxConfig, estimate_gravity, fit_object_boxes, gravity_pose
from ..config import Config, option
from ..detect.detection import read_detections
from ..rgbd import RgbdOdometry, RgbdOdometryConfig
from ..io.images import check_file_decode_budget
from ..io.spill import SpilledRows
from ..io.tum_rgbd import TumRgbdSequence, decode_depth, load_rgb, read_tum_rgbd
from ..scenegraph.assemble import (assemble_graph, carriers_of_floating, ground_standing, parse_objects,
                                   rooms_following_support)
from ..scenegraph.extraction import (ExtractedObject, ExtractionConfig, Observation, extract_objects,
                                     suppress_duplicates)
from ..scenegraph.keyframes import KeyframeGroupFilter, KGFConfig
from ..scenegraph.merge import GlobalGraphBuilder, MergeConfig
from ..scenegraph.model import Box3D, SceneGraph
from ..scenegraph.relations import RelationConfig
from ..scenegraph.rooms import RoomConfig, RoomTracker
from ..scenegraph.size_prior import SizePriorConfig, complete_sizes, mean_camera
from ..scenegraph.tag_objects import TagObjectConfig, TagObjectDetector, load_tag_map

__all__ = ["SceneGraphConfig", "SceneGraphRun", "run_scenegraph", "load_priors", "VARIANTS"]

log = logging.getLogger("holoscene.scenegraph")

VARIANTS = ("base", "base_map", "full")


@dataclass
class SceneGraphConfig(Config):
    """Everything ``holoscene scenegraph`` does (written beside its output)."""

    use_map: bool = option(True, doc="MAP parse graph under the S-AOG priors")
    use_kgf: bool = option(True, doc="keyframe group filter + global merge (eq. 10-12)")
    depth_unit: Literal["factor", "mm", "m"] = option(
        "factor", doc="depth PNGs: uint16 / intrinsics depth_factor (TUM 5000), uint16 mm, or float32 metres")
    min_score: float = option(0.0, ge=0, le=1, doc="detections below this score are ignored")
    max_frames: int | None = option(None, ge=1, doc="process at most this many frames")
    poses: Literal["auto", "gt", "rgbd"] = option(
        "auto", doc="poses: groundtruth.txt when present (auto), required (gt), or own RGB-D odometry (rgbd)")
    boxes: ObjectBoxConfig = field(default_factory=ObjectBoxConfig)
    extraction: ExtractionConfig = field(default_factory=ExtractionConfig)
    relations: RelationConfig = field(default_factory=RelationConfig)
    kgf: KGFConfig = field(default_factory=KGFConfig)
    merge: MergeConfig = field(default_factory=MergeConfig)
    gravity: GravityConfig = field(default_factory=GravityConfig)
    rgbd_odometry: RgbdOdometryConfig = field(default_factory=RgbdOdometryConfig)
    rooms: RoomConfig = field(default_factory=RoomConfig)
    tags: TagObjectConfig = field(default_factory=TagObjectConfig)
    size_prior: SizePriorConfig = field(default_factory=SizePriorConfig)
    standing_max_supported: float = option(
        0.05, ge=0, le=1, doc="categories the priors see resting on another object in less than this share of "
        "instances stand on the floor: their boxes reach down to it (0: off)")
    map_attributes: bool = option(False, doc="give MAP the observed colour names (see scenegraph.assemble)")
    map_frame_evidence: bool = option(True, doc="full variant: MAP reads an object's frame count as evidence, "
                                      "detection probability 1 - (1 - score)^sqrt(frames) "
                                      "(scenegraph.parse.detection_probability); never in base_map, whose frame "
                                      "counts include the repeated fakes the keyframe group filter removes")
    keep_fake_carriers: bool = option(True, doc="full variant: a node the global fake rule removes stays when it "
                                      "carries a kept object that nothing kept carries "
                                      "(scenegraph.assemble.carriers_of_floating; false: removed as before)")
    object_threshold: float = option(0.05, ge=0, le=1, doc="MAP: objects below this posterior are dropped")
    relation_threshold: float = option(0.05, ge=0, le=1, doc="MAP: relations below this posterior are dropped")


@dataclass
class SceneGraphRun:
    """Graphs of the variants asked for, with the run's counts and timing."""

    graphs: dict[str, SceneGraph]
    frames: int
    skipped: Counter
    ms_per_frame: float  # boxes + extraction + KGF per frame (images already decoded; no detector)
    ms_per_frame_total: float  # including reading the images
    poses: np.ndarray  # (N, 4, 4) T_world_cam used
    stamps: list[str]
    pose_source: str
    fakes_removed: int = 0
    ms_per_frame_tags: float = 0.0  # of ms_per_frame: AprilTag doors (detection, or the wait for its worker)

    def summary(self) -> dict:
        """Frames, timing and graph sizes as JSON-ready data."""
        return {"frames": self.frames, "skipped": dict(self.skipped), "ms_per_frame": round(self.ms_per_frame, 2),
                "ms_per_frame_total": round(self.ms_per_frame_total, 2), "pose_source": self.pose_source,
                "fakes_removed": self.fakes_removed, "ms_per_frame_tags": round(self.ms_per_frame_tags, 2),
                **{f"{k}_objects": len(g.objects) for k, g in self.graphs.items()},
                **{f"{k}_relations": len(g.relations) for k, g in self.graphs.items()}}


def load_priors(path: str | None):
    """``ScenePriors`` from a file, or the shipped default priors."""
    from ..scenegraph import priors as pr

    return pr.ScenePriors.load(path) if path else pr.default_priors()


def _read_depth(path: Path, unit: str, factor: float) -> np.ndarray:
    check_file_decode_budget(path, f"depth image {str(path)!r}")
    raw = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if raw is None:
        raise OSError(f"cannot read depth image {str(path)!r}")
    if unit == "m":
        if raw.dtype != np.float32 or raw.ndim != 2:
            raise ValueError(f"{path}: depth_unit 'm' needs a float32 (H, W) image, got {raw.dtype} {raw.shape}")
        d = raw.copy()
        d[~(d > 0)] = np.nan
        return d
    return decode_depth(raw, 1000.0 if unit == "mm" else factor)


def _scene_posterior(dets, priors) -> dict[str, float] | None:
    """Scene-type posterior of one frame's detections (None without detections or priors)."""
    if not dets or priors is None:
        return None
    from ..scenegraph.parse import CandidateObject, map_parse_graph

    return map_parse_graph([CandidateObject(d.category, float(d.score)) for d in dets], [], priors).scene_posterior


WARN_PER_KIND = 10  # a long run logs the first few of each kind of skipped input; the summary counts them all


def _warn(skipped: Counter, kind: str, msg: str) -> None:
    skipped[kind] += 1
    if skipped[kind] <= WARN_PER_KIND:
        log.warning(msg)
    elif skipped[kind] == WARN_PER_KIND + 1:
        log.warning(f"more {kind.replace('_', ' ')} warnings are not shown; the summary counts them all")


class _Odometry:
    """Poses when the sequence has no ground truth: gravity-aligned first frame, then RGB-D odometry."""

    def __init__(self, K: np.ndarray, cfg: SceneGraphConfig) -> None:
        self.K, self.cfg = K, cfg
        self.tracker = None
        self.T0 = None

    def pose(self, rgb: np.ndarray, depth: np.ndarray) -> np.ndarray:
        if self.T0 is None:
            self.T0 = gravity_pose(estimate_gravity(depth, self.K, config=self.cfg.gravity))
            self.tracker = RgbdOdometry(self.K, self.cfg.rgbd_odometry)
        T_first_cam = self.tracker.track(rgb, depth)
        return self.T0 @ T_first_cam


def _read_frames(frames, order, cfg: SceneGraphConfig, intr, det_dir: Path, skipped: Counter):
    """(index, frame, rgb, depth, detections, seconds reading) of each usable frame of ``order``; the others are
    warned about and counted in ``skipped``."""
    for i in order:
        fr = frames[i]
        t0 = time.perf_counter()
        try:
            rgb = load_rgb(fr.rgb_path)
            depth = _read_depth(fr.depth_path, cfg.depth_unit, intr.depth_factor)
        except (OSError, ValueError) as e:
            _warn(skipped, "unreadable_frame", f"frame {fr.rgb_path.stem}: {e}; skipped")
            continue
        if rgb.shape[:2] != depth.shape:
            _warn(skipped, "size_mismatch", f"frame {fr.rgb_path.stem}: rgb {rgb.shape[:2]} and depth {depth.shape} "
                                            "differ; skipped")
            continue
        if depth.shape != (intr.height, intr.width):
            _warn(skipped, "size_mismatch", f"frame {fr.rgb_path.stem}: image {depth.shape} is not the intrinsics' "
                                            f"({intr.height}, {intr.width}); skipped")
            continue
        det_path = det_dir / f"{fr.rgb_path.stem}.json"
        dets = []
        if det_path.is_file():
            try:
                dets = [d for d in read_detections(det_path) if d.score >= cfg.min_score]
                dets = [dets[k] for k in suppress_duplicates(dets, cfg.extraction.duplicate_iou)]
            except (OSError, ValueError) as e:
                _warn(skipped, "bad_detections", f"{det_path}: {e}; no detections used")
        else:
            skipped["frames_without_detections"] += 1
        yield i, fr, rgb, depth, dets, time.perf_counter() - t0


def run_scenegraph(sequence: str | Path, config: SceneGraphConfig | None = None, *,
                   detections_dir: str | Path | None = None, priors_path: str | None = None,
                   variants: tuple[str, ...] | None = None, progress: bool = True, priors=None,
                   on_frame=None) -> SceneGraphRun:
    """Build the scene graph(s) of a TUM RGB-D sequence; ``variants`` default to the one the config asks for
    (``full``, ``base_map`` with ``use_kgf`` False, ``base`` with both off). ``on_frame(index, timestamp, rgb,
    depth, K, T_world_cam, detections)`` is called for every processed frame (untimed; e.g. a live view)."""
    cfg = config or SceneGraphConfig()
    if variants is None:
        variants = ("full" if cfg.use_kgf else "base_map" if cfg.use_map else "base",)
    for v in variants:
        if v not in VARIANTS:
            raise ValueError(f"variants: expected names from {list(VARIANTS)}, got {v!r}")
    seq: TumRgbdSequence = read_tum_rgbd(sequence)
    if not len(seq):
        raise ValueError(f"{sequence}: no frame has both an RGB and a depth image")
    intr = seq.intrinsics
    K = intr.K
    det_dir = Path(detections_dir) if detections_dir is not None else seq.directory / "detections"
    if not det_dir.is_dir():
        raise OSError(f"detections directory {str(det_dir)!r} does not exist")
    frames = seq.frames[: cfg.max_frames] if cfg.max_frames else seq.frames
    have_gt = all(f.T_world_cam is not None for f in frames)
    if cfg.poses == "gt" and not have_gt:
        raise ValueError(f"{sequence}: poses 'gt' needs groundtruth.txt poses for every frame")
    use_gt = have_gt and cfg.poses != "rgbd"
    odo = None if use_gt else _Odometry(K, cfg)
    if priors is None:
        priors = load_priors(priors_path)
    skipped: Counter = Counter()
    names = {f.rgb_path.stem for f in seq.frames}  # a detections file of a frame beyond max_frames is no orphan
    for p in det_dir.glob("*.json"):
        if p.stem not in names:
            _warn(skipped, "detections_of_no_frame", f"{p}: detections of no frame of the sequence, ignored")

    # Memory: per frame only its pose (128 bytes) and its index in the sequence (8 bytes; the stamps are named
    # from the index at the end) are kept for the result, on disk past one block (SpilledRows); every
    # observation only when a base variant needs them; the full variant's local graphs go into the global
    # builder as each group completes.
    keep_obs = "base" in variants or "base_map" in variants
    all_obs: list[Observation] = []
    poses, done = SpilledRows((4, 4)), SpilledRows((), np.int64)
    builder = GlobalGraphBuilder(cfg.merge) if "full" in variants else None

    rooms = RoomTracker(cfg.rooms)
    tag_objects = None
    tag_map_path = Path(cfg.tags.tag_map) if cfg.tags.tag_map else seq.directory / "tag_map.json"
    if cfg.tags.enabled and (cfg.tags.tag_map or tag_map_path.is_file()):
        family, tag_map = load_tag_map(tag_map_path)
        tag_objects = TagObjectDetector(tag_map, family, K, cfg.tags)

    # A group's relations are never used (only its objects go on), so the second adjacency pass is skipped.
    group_relations = replace(cfg.relations, adjacency_after_map=False)

    def on_group(kept: list[ExtractedObject], group_frames) -> None:
        kept = ground_standing(kept, priors, cfg.standing_max_supported)
        # MAP per room of the group (a group can straddle a doorway).
        by_room: dict[int, list[ExtractedObject]] = {}
        for ob, r in zip(kept, rooms_following_support(kept, [rooms.room_of(ob.frames) for ob in kept],
                                                       cfg.relations, priors)):
            by_room.setdefault(r, []).append(ob)
        objs, post = [], []
        for r, members in by_room.items():
            parsed = parse_objects(members, priors, cfg.use_map, group_relations, cfg.object_threshold,
                                   cfg.relation_threshold, map_attributes=cfg.map_attributes,
                                   frame_evidence=cfg.map_frame_evidence,
                                   scene_type=rooms.room_type[r] if rooms.room_type else None)
            objs += parsed.objects
            post += parsed.posteriors
        builder.add_local(objs, post)

    kgf = KeyframeGroupFilter(K, (intr.width, intr.height), cfg.kgf, on_group) if "full" in variants else None
    t_proc = t_all = t_tags = 0.0
    n_done = 0
    it = range(len(frames))
    if progress:
        from tqdm import tqdm

        it = tqdm(it, desc="scenegraph", unit="frame")

    def start_tags(item) -> tuple:
        """The frame's tag detection begun (on the worker) and the seconds that took here."""
        nonlocal t_tags
        if item is None or tag_objects is None:
            return None, 0.0
        t = time.perf_counter()
        job = tag_objects.start(item[2])
        dt = time.perf_counter() - t
        t_tags += dt
        return job, dt

    reader = _read_frames(frames, it, cfg, intr, det_dir, skipped)
    ahead = next(reader, None)
    ahead_job, ahead_start = start_tags(ahead)
    while ahead is not None:
        (i, fr, rgb, depth, dets, t_read), tag_job, t_start = ahead, ahead_job, ahead_start
        # one frame ahead: the next frame is read and its tags started while this frame's tags run on the worker;
        # each frame waits for its own tags, so the observations are the serial run's
        ahead = next(reader, None)
        ahead_job, ahead_start = start_tags(ahead)
        t1 = time.perf_counter()
        T = fr.T_world_cam if use_gt else odo.pose(rgb, depth)
        boxes = fit_object_boxes(depth, rgb, K, T, np.array([d.box for d in dets]).reshape(-1, 4), cfg.boxes)
        obs = []
        for d, b in zip(dets, boxes):
            if not b.valid:
                _warn(skipped, "box_without_depth", f"frame {fr.rgb_path.stem}: {d.category} box {list(d.box)} "
                                                    "has no usable depth; skipped")
                continue
            obs.append(Observation(n_done, d.category, d.score, Box3D(tuple(b.center), tuple(b.size), b.yaw),
                                   tuple(b.mean_rgb), d.tag_id, tuple(d.box)))
        if tag_objects is not None:  # doors from their AprilTags (timed apart: the wait for the worker + lifting)
            t_tag = time.perf_counter()
            obs += tag_objects.finish(tag_job, n_done, depth, T)
            t_tags += time.perf_counter() - t_tag
        if keep_obs:
            all_obs.extend(obs)
        rooms.add_frame(_scene_posterior(dets, priors), T, depth, K)
        if kgf is not None:
            kgf.add_frame(n_done, obs, T, depth)
        poses.append(T)
        done.append(i)
        n_done += 1
        t2 = time.perf_counter()
        t_proc += t2 - t1 + t_start
        t_all += t2 - t1 + t_start + t_read
        if on_frame is not None:
            on_frame(n_done - 1, fr.timestamp, rgb, depth, K, T, dets)
    if tag_objects is not None:
        tag_objects.close()
    if n_done == 0:
        raise ValueError(f"{sequence}: no frame could be read ({dict(skipped)})")
    if kgf is not None:
        kgf.finish()
    attrs = {"source": "holoscene.scenegraph", "frame": "world, z up", "frames": n_done,
             "poses": "groundtruth" if use_gt else "rgbd_odometry"}
    graphs: dict[str, SceneGraph] = {}
    trajectory = poses.array()
    cams = trajectory[:, :3, 3]

    def final_boxes(objs: list[ExtractedObject]) -> list[ExtractedObject]:
        """Floor-standing objects down to the floor, then partial boxes completed by the learned sizes."""
        objs = ground_standing(objs, priors, cfg.standing_max_supported)
        return complete_sizes(objs, priors, lambda ob: mean_camera(ob.frames, cams), cfg.size_prior)

    base_objs = None
    if "base" in variants or "base_map" in variants:
        base_objs = final_boxes(extract_objects(all_obs, cfg.extraction))
    common = dict(relation_config=cfg.relations, map_attributes=cfg.map_attributes,
                  object_threshold=cfg.object_threshold, relation_threshold=cfg.relation_threshold)
    if base_objs is not None:
        base_rooms, base_types = rooms.final_rooms([o.frames for o in base_objs], [o.box.center for o in base_objs])
    if "base" in variants:
        graphs["base"] = assemble_graph(base_objs, base_rooms, priors, False, attributes={**attrs, "variant": "base"},
                                        room_types=base_types, **common)
    if "base_map" in variants:
        graphs["base_map"] = assemble_graph(base_objs, base_rooms, priors, True,
                                            attributes={**attrs, "variant": "base_map"}, room_types=base_types,
                                            **common)
    n_global_fakes = 0
    if "full" in variants:
        builder.join_overlapping(lambda ob: ground_standing([ob], priors, cfg.standing_max_supported)[0].box,
                                 kgf.frames_in_view)
        rescue = None
        if cfg.keep_fake_carriers:
            def rescue(kept, removed):
                return carriers_of_floating(ground_standing(kept, priors, cfg.standing_max_supported),
                                            ground_standing(removed, priors, cfg.standing_max_supported),
                                            cfg.relations, priors)
        n_global_fakes = builder.drop_fakes(cfg.kgf.global_min_frames, cfg.kgf.global_min_rate, kgf.views_of,
                                             cfg.kgf.occlusion_by_box, rescue)
        post = [n.posterior for n in builder.nodes]
        full_objs = final_boxes(builder.objects())
        full_rooms, full_types = rooms.final_rooms([o.frames for o in full_objs], [o.box.center for o in full_objs])
        graphs["full"] = assemble_graph(full_objs, full_rooms, priors, cfg.use_map,
                                        attributes={**attrs, "variant": "full"}, posteriors=post,
                                        room_types=full_types, frame_evidence=cfg.map_frame_evidence, **common)
    stamps = [frames[i].rgb_path.stem for i in done.array().tolist()]
    poses.close()
    done.close()
    return SceneGraphRun(graphs, n_done, skipped, 1000 * t_proc / n_done, 1000 * t_all / n_done, trajectory,
                         stamps, "groundtruth" if use_gt else "rgbd_odometry",
                         (kgf.removed if kgf else 0) + n_global_fakes, 1000 * t_tags / n_done)
