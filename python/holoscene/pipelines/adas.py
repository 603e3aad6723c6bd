"""The ADAS pipeline (``holoscene adas SEQ_DIR --out OUT``) on a street sequence in the simulator's layout
(KITTI-like ``image_2``/``image_3``/``calib.txt``, CARMEN ``laser.carmen.log``, ``times.txt``; ``labels/`` and
``occupancy_gt.npz`` only for the simulated scene regions and the evaluation) or a ROS bag (stereo images,
CameraInfo, LaserScan, optional Odometry and tf; :mod:`holoscene.io.street`).

Per frame, in the vehicle frame (x forward, y left):

1. SGM disparity of the left/right pair -> v-disparity ground line (:func:`~holoscene.stereo.estimate_ground`)
   -> stixels and obstacle blobs (:mod:`holoscene.detect.stixels`) -> stereo occupancy grid from the
   road/obstacle pixel labels (:func:`~holoscene.grid.stereo_grid`);
2. the laser scan nearest in time -> ICP ego-motion (:class:`~holoscene.registration.LaserOdometry`) -> a
   rolling, vehicle-centred laser grid (moved by the ICP increment, then the scan inserted);
3. fused grid (:func:`~holoscene.grid.fuse`, eq. 3.3: stereo trusted only within its range and field of view);
4. pedestrians: the stereo pedestrian mode (:func:`~holoscene.detect.detect_pedestrians_stereo`: HOG
   around the stereo hypotheses, re-scored by metric height and foot on the ground plane); vehicles: the
   shipped bag-of-words classifier on the stereo vehicle hypotheses; scene regions (sky, road, sidewalk, tree, building), by
   ``region_source``: ``labels``, the simulated detector (:class:`~holoscene.sim.detector.SimulatedDetector`) on
   the frame's labels, as ``holoscene eval context`` uses it; ``learned``, the region classifier
   (:class:`~holoscene.detect.regions.RegionDetector`, ``region_model``) on the left image, disparity and
   ground line; ``auto`` (default): labels when the sequence has ``labels/``, else learned (a bag);
5. context re-weighting by the learned tree model (:class:`~holoscene.context.ContextModel`; default: the
   model shipped in ``holoscene/context/models/street_context.json``), without the boxes the model can add
   (split hypotheses, proposals: ``holoscene eval context`` scores those), so each record is one detection;
6. feedback of the fused grid (:mod:`.adas_feedback`): an object detection (pedestrian, vehicle) whose
   footprint (``feedback``: the grid cells under the box at its median stereo depth, widened by the depth
   error; or ``contact``: the box bottom put on the road by the ground line) the sensors saw as *free* in
   every cell (observed, occupancy probability below ``free_threshold``, grown by ``free_radius`` cells) has
   its re-weighted score multiplied by ``suppression`` (kept, flagged ``suppressed``: it stands in free
   space). An occupied or unobserved footprint cell leaves it alone.
7. tracking (``track``): the pedestrian and vehicle detections (raw scores: the track evidence stays
   independent of the context model) lifted to the world ground plane with this frame's SGM disparity and the
   ICP vehicle pose (:func:`~holoscene.track.lift_detections`), then :class:`~holoscene.track.MultiObjectTracker`;
   optionally (``track_support``) the causal track support fused into the final score.

Outputs in ``OUT``: ``frames/NNNNNN_grid.png`` (fused grid: white free, black occupied, grey unknown,
vehicle at the left edge's centre, x to the right), ``frames/NNNNNN.json`` (detections with ``score_raw``,
``score_context``, ``score`` (final), ``suppressed``, ``box_context`` (only when the context model's box
refinement moved the box: the box of ``score_context`` and ``score``) and ``track_id``: the confirmed track it
updated, null when none), ``tracks/NNNNNN.json`` (:mod:`holoscene.track.io`), ``frames/NNNNNN_overlay.png`` (``#id``: the track), ``summary.json``
(per-stage timing in ms per frame and share of the total, the evaluation against the simulator's ground
truth when present) and ``adas_config.yaml`` (the config used).
"""
from __future__ import annotations

import dataclasses
import json
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from ..config import Config, option
from ..context.scenes import STREET_CLASS_MAP
from ..detect.detection import Detection
from ..detect.hog import HOGConfig
from ..detect.pedestrians import StereoPedestrianConfig, pedestrian_obstacle_config
from ..detect.stixels import ObstacleConfig, StixelConfig
from ..grid import FusionConfig, SensorModel, StereoGridConfig
from ..registration import LaserOdometryConfig
from ..sim.detector import DetectorConfig
from ..stereo import SGMConfig
from ..track import LiftConfig, TrackerConfig
from .adas_feedback import contact_free as _contact_free, current_hits, footprint_free
from ..track.config import DEFAULT_ACCEL_NOISE, DEFAULT_CENTRE_OFFSET, DEFAULT_CLASS_GROUPS, DEFAULT_INIT_SPEED

__all__ = ["AdasConfig", "run_adas", "DEFAULT_CONTEXT_MODEL", "STAGES", "OBJECT_CLASSES", "REGION_CLASSES"]

#: the context model shipped with the package (see docs/adas.md for the command and seed that made it)
DEFAULT_CONTEXT_MODEL = Path(__file__).resolve().parent.parent / "context" / "models" / "street_context.json"

STAGES = ("sgm", "ground", "stixels", "stereo_grid", "icp", "laser_grid", "fusion", "pedestrians", "vehicles",
          "regions", "context", "feedback", "lift", "track", "output")
OBJECT_CLASSES = ("pedestrian", "vehicle")  #: found by the real detectors; these get the free-space feedback
REGION_CLASSES = ("tree", "building", "road", "sidewalk", "sky")  #: from the simulated detector


@dataclass
class AdasConfig(Config):
    """Settings of :func:`run_adas` (the CLI flags write into them)."""

    max_frames: int | None = option(None, ge=1, doc="process at most this many frames")
    sgm: SGMConfig = field(default_factory=lambda: SGMConfig(max_disparity=128))
    label_tolerance: float = option(1.0, gt=0, doc="road/obstacle pixel labels: disparity tolerance (px) of the ground line")
    stixel: StixelConfig = field(default_factory=StixelConfig)
    # stixel-seeded pedestrian windows on, as in the stereo pedestrian mode (they change no vehicle hypothesis)
    obstacle: ObstacleConfig = field(default_factory=pedestrian_obstacle_config)
    resolution: float = option(0.2, gt=0, doc="grid cell size (m)")
    ahead: float = option(40.0, gt=0, doc="grid extent ahead of the vehicle (m)")
    behind: float = option(10.0, ge=0, doc="grid extent behind the vehicle (m)")
    side: float = option(20.0, gt=0, doc="grid extent to each side (m)")
    stereo_max_range: float = option(40.0, gt=0, doc="usable stereo depth (m)")
    stereo_grid: StereoGridConfig = field(default_factory=StereoGridConfig)
    stereo_grid_step: int = option(2, ge=1, doc="stereo grid from every n-th pixel of every n-th row (the map "
                                               "decimated, intrinsics and disparities divided by n: same depths)")
    fusion: FusionConfig = field(default_factory=FusionConfig)
    odometry: LaserOdometryConfig = field(default_factory=LaserOdometryConfig)
    sensor_model: SensorModel = field(default_factory=SensorModel)
    hog: HOGConfig = field(default_factory=HOGConfig)
    hog_threshold: float | None = option(None, doc="HOG hit threshold around stereo hypotheses (null: the "
                                                   "pedestrians config's; set, it overrides that)")
    pedestrians: StereoPedestrianConfig = field(default_factory=StereoPedestrianConfig)
    vehicle_model: str | None = option(None, doc="vehicle classifier model (null: the shipped default)")
    vehicle_threshold: float = option(0.5, ge=0, le=1, doc="vehicle classifier score threshold")
    regions: bool = option(True, doc="detect scene regions (road, sidewalk, sky, building, tree)")
    region_source: Literal["auto", "labels", "learned"] = option(
        "auto", doc="scene regions: simulated detector on labels/, learned classifier, or auto (labels if present)")
    region_model: str | None = option(None, doc="region classifier model .npz (null: the shipped default)")
    detector: DetectorConfig = field(default_factory=DetectorConfig)
    context_model: str | None = option(None, doc="context model JSON (null: the shipped default)")
    context: bool = option(True, doc="re-weight the detections by the context model")
    feedback: Literal["footprint", "contact"] = option(
        "footprint", doc="free-space test: the object's footprint at its stereo depth, or the box bottom's contact "
                         "point on the ground line (pipelines/adas_feedback.py)")
    free_threshold: float = option(0.3, gt=0, lt=0.5, doc="a fused cell below this occupancy probability is free")
    free_radius: int = option(1, ge=0, doc="the footprint (contact cell) grown by this many cells must be free")
    footprint_extent: float = option(0.5, ge=0, doc="footprint: half the object's extent along the ray (m)")
    footprint_sigmas: float = option(2.0, ge=0, doc="footprint: stereo depth standard deviations added to it")
    suppression: float = option(0.2, ge=0, le=1, doc="factor on the score of a detection standing in free space")
    seed: int = option(0, doc="seed of the context NBP (frame k uses seed + k) and the simulated detector")
    iou: float = option(0.5, gt=0, le=1, doc="evaluation: IoU of a correct detection")
    track: bool = option(True, doc="track the pedestrians and vehicles (track ids, tracks/NNNNNN.json)")
    tracker: TrackerConfig = field(default_factory=lambda: _adas_tracker_config())
    lift: LiftConfig = field(default_factory=lambda: LiftConfig(
        centre_offset={**DEFAULT_CENTRE_OFFSET, "vehicle": DEFAULT_CENTRE_OFFSET["car"]}))
    track_support: bool = option(False, doc="fold the (causal) track support into the final score "
                                            "(holoscene.track.fuse_support; off: the tracker only adds ids)")
    track_support_weight: float = option(1.0, gt=0, doc="exponent of the support's odds in the fused score")


def _adas_tracker_config() -> TrackerConfig:
    """The street tracker's settings for the ADAS detectors' classes: their 'vehicle' moves like a car."""
    return TrackerConfig(categories=list(OBJECT_CLASSES),
                         class_groups={**DEFAULT_CLASS_GROUPS, "vehicle": "vehicle"},
                         accel_noise={**DEFAULT_ACCEL_NOISE, "vehicle": DEFAULT_ACCEL_NOISE["car"]},
                         init_speed={**DEFAULT_INIT_SPEED, "vehicle": DEFAULT_INIT_SPEED["car"]})


# ---- per-frame helpers ---------------------------------------------------------------------------------
def _decimated_stereo_grid(disp, labels, camera, like, config, step: int):
    """:func:`~holoscene.grid.stereo_grid` on every ``step``-th pixel: pixel (v, u) of the decimated map is
    (step v, step u) of the full one; with focal, cx, cy and the disparities divided by ``step`` every pixel keeps
    its depth and ray (Z = f b / d), so the grid sees the same points, ``step``^2 times fewer of them."""
    from ..grid import stereo_grid

    if step == 1:
        return stereo_grid(disp, labels, camera, like=like, config=config)
    d = np.ascontiguousarray(disp[::step, ::step] / np.float32(step))
    cam = camera.updated({"focal": camera.focal / step, "cx": camera.cx / step, "cy": camera.cy / step,
                          "image_width": -(-camera.image_width // step) if camera.image_width else None})
    cfg = config.updated({"min_disparity": config.min_disparity / step,
                          "sigma_disparity": config.sigma_disparity / step})
    return stereo_grid(d, np.ascontiguousarray(labels[::step, ::step]), cam, like=like, config=cfg)


def _grid_image(p: np.ndarray, observed: np.ndarray) -> np.ndarray:
    """Grey image of a vehicle-frame grid: x (forward) to the right, y (left) up; unknown = 128."""
    img = np.where(observed, 255.0 * (1.0 - p), 128.0).astype(np.uint8)
    return np.ascontiguousarray(img[::-1])


def _region_detections(lab: dict | None, det, size, frame: int) -> list[Detection]:
    from ..pipelines.eval_context import IGNORE_SIDE_PX
    from ..sim.detector import gt_boxes_from_labels

    if lab is None:
        return []
    cats = [k for k, v in STREET_CLASS_MAP.items() if v in REGION_CLASSES]
    gt = gt_boxes_from_labels(lab, categories=cats, min_size=IGNORE_SIDE_PX, regions=True)
    out = det.detect(gt, size, frame_index=frame).detections
    return [dataclasses.replace(d, category=STREET_CLASS_MAP.get(d.category, d.category), source="sim")
            for d in out]


def _region_detector(cfg: AdasConfig, src):
    """("labels", None): the simulated detector on labels/, or ("learned", the RegionDetector), by
    ``region_source``."""
    source = cfg.region_source
    if source == "auto":
        source = "labels" if src.has_labels() else "learned"
    if source == "labels":
        if not src.has_labels():
            raise ValueError(f"region_source: 'labels' needs the simulator's labels/, {src.directory} has none "
                             f"(use 'learned' or 'auto')")
        return "labels", None
    from ..detect.regions import RegionDetector

    return "learned", (RegionDetector.load_default() if cfg.region_model is None else
                       RegionDetector.load(cfg.region_model))


def _camera_geometry(src):
    """The tracker's left camera; ValueError when the sequence does not say where the camera sits."""
    from ..track import CameraGeometry

    if src.T_base_cam is None:
        raise ValueError(f"seq_dir: {src.directory} does not give the left camera's pose on the vehicle (a "
                         f"T_base_cam2 line in calib.txt; in a bag, tf from the base frame to the left image's "
                         f"frame): tracking needs it to find the ground plane (run with --no-track)")
    return CameraGeometry(src.K, src.calibration["baseline"], src.T_base_cam, src.image_size)


def _progress(n: int, enabled: bool):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=n, desc="adas", unit="frame", file=sys.stderr, leave=False)


def _T_world_base(T_base: np.ndarray) -> np.ndarray:
    """The 3x3 SE(2) vehicle pose of the laser ICP as the 4x4 pose the tracker's lifting takes (flat road)."""
    T = np.eye(4)
    T[:2, :2], T[:2, 3] = T_base[:2, :2], T_base[:2, 2]
    return T


# ---- the pipeline --------------------------------------------------------------------------------------
def run_adas(seq_dir: str | os.PathLike, out_dir: str | os.PathLike, config: AdasConfig | None = None,
             progress: bool = True, topics: dict | None = None, observer=None,
             sequence_label: str | None = None) -> dict:
    """Run the ADAS pipeline on ``seq_dir`` (a street folder or a ROS bag; ``topics``: the bag's topic choice,
    keywords of :class:`~holoscene.io.rosbag.street.StreetBag`), write its outputs into ``out_dir`` (created if
    missing) and return the summary (also written to ``summary.json``). ``observer`` (e.g.
    :class:`holoscene.viz.rerun_log.RerunLog`) gets every frame's results through ``observer.adas_frame``
    (untimed). The outputs are all or nothing (built in a temporary folder beside ``out_dir``, moved into it at
    the end); ``sequence_label``: the sequence's path in ``summary.json`` (default: ``seq_dir``'s), for a caller
    that builds the input in a temporary folder too."""
    import cv2

    from ..context import ContextModel
    from ..detect.hog import HOGPedestrianDetector, non_maximum_suppression
    from ..detect.pedestrians import _detect_around_hypotheses as detect_around_hypotheses
    from ..detect.stixels import obstacles, stixels
    from ..detect.vehicle import VehicleClassifier
    from ..grid import OccupancyGrid, StereoCamera, fuse, stereo_grid
    from ..io.atomic import atomic_directory, atomic_write_bytes
    from ..io.background import BackgroundWriter
    from ..io.street import open_street
    from ..registration import LaserOdometry
    from ..sim.detector import SimulatedDetector
    from ..stereo import SGM, estimate_ground
    from ..track import MultiObjectTracker, lift_detections, track_support, write_tracks
    from ..track.project import BoxPredictor
    from ..track.support import fuse_support
    from ..viz import draw_detections, save_image
    from ..track.project import coasting_boxes

    if config is not None and not isinstance(config, AdasConfig):
        raise ValueError(f"config must be an AdasConfig, got {type(config).__name__}")
    cfg = (config or AdasConfig()).validate()
    src = open_street(seq_dir, progress=progress, **(topics or {}))
    seq, cal, log = src.directory, src.calibration, src.laser
    use_odom = getattr(log, "has_odometry", True)  # a bag without odometry: ICP's own motion prediction
    scan_t = np.array([s.timestamp for s in log.scans])
    max_range = float(log.max_range or 80.0)
    T_base_laser = log.T_base_laser()
    ctx_path = Path(cfg.context_model) if cfg.context_model else DEFAULT_CONTEXT_MODEL
    model = ContextModel.load(ctx_path) if cfg.context else None
    if model is not None:  # one record per detection: the model's added boxes (splits, proposals) are not kept
        model.config = dataclasses.replace(model.config, split_boxes=False, propose=False)
    W_img, H_img = src.image_size
    sgm_cfg = cfg.sgm if cfg.sgm.max_disparity <= W_img else cfg.sgm.updated({"max_disparity": W_img // 2})
    sgm = SGM.from_config(sgm_cfg)
    hog = HOGPedestrianDetector(cfg.hog)
    ped_cfg = (cfg.pedestrians if cfg.hog_threshold is None
               else dataclasses.replace(cfg.pedestrians, hit_threshold=cfg.hog_threshold)).validate()
    clf = VehicleClassifier.default() if cfg.vehicle_model is None else VehicleClassifier.load(cfg.vehicle_model)
    sim_det = SimulatedDetector(cfg.detector.updated({"seed": cfg.detector.seed + cfg.seed}))
    region_source, region_det = _region_detector(cfg, src) if cfg.regions else (None, None)
    odo = LaserOdometry(cfg.odometry.updated({"max_range": max_range}))
    laser = OccupancyGrid(cfg.resolution, cfg.ahead + cfg.behind, 2 * cfg.side, (-cfg.behind, -cfg.side),
                          model=cfg.sensor_model)
    fusion_cfg = cfg.fusion.updated({"stereo_max_range": min(cfg.fusion.stereo_max_range, cfg.stereo_max_range)})

    # all or nothing: every file goes into a temporary folder beside out_dir, moved into it at the end; the
    # writer writes a frame's files while the next frame is computed
    with atomic_directory(out_dir) as out, BackgroundWriter() as writer:
        fdir = out / "frames"
        fdir.mkdir(parents=True, exist_ok=True)
        cfg.dump(out / "adas_config.yaml")
        tracker = MultiObjectTracker(cfg.tracker) if cfg.track else None
        cam_geo = _camera_geometry(src) if cfg.track else None
        tdir = out / "tracks"
        if cfg.track:
            tdir.mkdir(exist_ok=True)
        track_ids: set[int] = set()
        times = {s: 0.0 for s in STAGES}
        cpu = {s: 0.0 for s in STAGES}  # process CPU time (all threads) per stage
        T_prev_base = None
        per_frame, eval_frames = [], []
        n_max = min(len(src), cfg.max_frames) if cfg.max_frames else len(src)
        bar = _progress(n_max, progress)
        n = 0
        for k, frame in enumerate(src.frames(cfg.max_frames)):
            name, left, right, lab = frame.name, frame.left, frame.right, frame.labels
            clock, cclock = time.perf_counter(), time.process_time()

            def lap(stage: str) -> None:
                nonlocal clock, cclock
                now, cnow = time.perf_counter(), time.process_time()
                times[stage] += now - clock
                cpu[stage] += cnow - cclock
                clock, cclock = now, cnow

            if left.shape != right.shape or left.shape[:2] != (H_img, W_img):
                raise ValueError(f"seq_dir: frame {name}: left {left.shape} and right {right.shape} images must "
                                 f"have the first frame's size {(H_img, W_img)}")
            clock, cclock = time.perf_counter(), time.process_time()  # reading the images is not a stage
            disp = sgm.compute(np.ascontiguousarray(cv2.cvtColor(left, cv2.COLOR_RGB2GRAY)),
                               np.ascontiguousarray(cv2.cvtColor(right, cv2.COLOR_RGB2GRAY)))
            lap("sgm")
            try:
                ground = estimate_ground(disp, cal["focal"], cal["baseline"], cal["cy"])
            except ValueError:
                ground = None  # no road visible: this frame's grid is the laser's alone, no stereo hypotheses
            lap("ground")
            hyp_ped = hyp_veh = np.zeros((0, 4))
            blobs = None
            if ground is not None:
                try:
                    blobs = obstacles(stixels(disp, ground, cal["focal"], cal["baseline"], cal["cy"], cfg.stixel,
                                              cx=cal["cx"]), cfg.obstacle)
                    hyp_ped, hyp_veh = blobs.hypotheses("pedestrian"), blobs.hypotheses("vehicle")
                except ValueError:
                    blobs = None  # the ground line does not fit the stixel model here: no hypotheses this frame
            lap("stixels")
            camera = StereoCamera(focal=cal["focal"], baseline=cal["baseline"], cx=cal["cx"], cy=cal["cy"],
                                  height=float(ground.height) if ground is not None and ground.height else 1.3,
                                  pitch=float(ground.pitch or 0.0) if ground is not None else 0.0,
                                  max_range=cfg.stereo_max_range, image_width=W_img, x_offset=cal["x_cam"])
            if ground is not None:
                sgrid = _decimated_stereo_grid(disp, ground.label_pixels(disp, cfg.label_tolerance), camera, laser,
                                               cfg.stereo_grid, cfg.stereo_grid_step)
            else:
                sgrid = laser.like(SensorModel())
            lap("stereo_grid")
            scan = log.scans[int(np.argmin(np.abs(scan_t - frame.timestamp)))]
            odo.update(scan.ranges, scan.angles, odom=scan.laser_pose if use_odom else None, timestamp=scan.timestamp)
            T_base = odo.poses[-1] @ np.linalg.inv(T_base_laser)
            lap("icp")
            if T_prev_base is not None:
                laser.move(np.linalg.inv(T_base) @ T_prev_base)
            laser.insert_scan(scan.ranges, scan.angles, T_base_laser, max_range)
            T_prev_base = T_base
            lap("laser_grid")
            fused = fuse(laser, sgrid, camera, fusion_cfg)
            p_fused, obs_fused = fused.probabilities(), fused.observed_mask()
            lap("fusion")
            peds = (detect_around_hypotheses(hog, left, disp, blobs, hyp_ped, ped_cfg, cfg.stixel)
                    if blobs is not None and len(hyp_ped) else [])
            lap("pedestrians")
            vehs = clf.verify(left, hyp_veh, cfg.vehicle_threshold) if len(hyp_veh) else []
            if vehs:
                keep = non_maximum_suppression(np.array([d.box for d in vehs]), np.array([d.score for d in vehs]), 0.5)
                vehs = [vehs[i] for i in keep]
            lap("vehicles")
            if region_source is None:
                regions = []
            elif region_source == "labels":
                regions = _region_detections(lab, sim_det, (W_img, H_img), int(lab.get("frame", k)) if lab else k)
            else:
                regions = region_det.detect(left, disp, ground)  # source "regions"
            lap("regions")
            raw = list(peds) + list(vehs) + regions
            ctx = model.infer(raw, (W_img, H_img), seed=cfg.seed + k).detections if (model and raw) else raw
            lap("context")
            free = obs_fused & (p_fused < cfg.free_threshold)
            if cfg.feedback == "contact":
                def in_free(d):
                    return _contact_free(d, ground, cal, fused, free, cfg.free_radius)
            else:
                free &= ~current_hits(fused, scan.ranges, scan.angles, T_base_laser, max_range, sgrid)

                def in_free(d):
                    return footprint_free(d, disp, ground, cal, fused, free, cfg.free_radius, cfg.footprint_extent,
                                          cfg.stereo_grid.sigma_disparity, cfg.footprint_sigmas)
            records, final = [], []
            for d_raw, d_ctx in zip(raw, ctx):
                sup = d_raw.category in OBJECT_CLASSES and in_free(d_raw)
                score = d_ctx.score * (cfg.suppression if sup else 1.0)
                final.append(dataclasses.replace(d_ctx, score=score))
                rec = d_raw.to_dict()
                rec.update(score_raw=d_raw.score, score_context=d_ctx.score, score=score, suppressed=bool(sup))
                if d_ctx.box != d_raw.box:  # moved by the context model's box refinement: the final box
                    rec["box_context"] = list(d_ctx.box)
                records.append(rec)
            lap("feedback")
            if tracker is not None:
                T_wb = _T_world_base(T_base)
                lifted = lift_detections(raw, cam_geo, T_wb, disp, cfg.lift)
                lap("lift")
                ft = tracker.update(lifted, frame.timestamp, BoxPredictor(cam_geo, T_wb))
                ft.tracks = coasting_boxes(ft.tracks, cam_geo, T_wb)
                support = track_support([ft], cfg.tracker.birth_hits, offline=False)[0]
                for j, (u, rec) in enumerate(zip(ft.assignment.tolist(), records)):
                    rec["track_id"] = ft.uid_to_id.get(u) if u >= 0 else None
                    if cfg.track_support:
                        rec["track_support"] = round(float(support[j]), 4)
                        rec["score"] = fuse_support(rec["score"], support[j], cfg.track_support_weight)
                        final[j] = dataclasses.replace(final[j], score=rec["score"])
                track_ids.update(t.id for t in ft.tracks)
                lap("track")
                write_tracks(tdir / f"{name}.json", k, ft.timestamp, ft.tracks, "icp")
            shown = [dataclasses.replace(d, tag_id=r.get("track_id")) for d, r in zip(final, records)
                     if d.category in OBJECT_CLASSES]  # "#id" on the overlay: the detection's track
            writer.submit(atomic_write_bytes, fdir / f"{name}.json", (json.dumps(records, indent=1) + "\n").encode())
            grid_img = _grid_image(p_fused, obs_fused)  # the PNG and the live view show the same image
            writer.submit(save_image, fdir / f"{name}_grid.png", grid_img)
            writer.submit(lambda path, img, dets: save_image(path, draw_detections(img, dets)),
                          fdir / f"{name}_overlay.png", left, shown)
            lap("output")
            if observer is not None:
                observer.adas_frame(k, float(frame.timestamp), left, disp, grid_img, records,
                                    ft.tracks if tracker is not None else None, T_base)
            per_frame.append({"frame": name, "detections": len(raw), "suppressed": int(sum(r["suppressed"] for r in records)),
                              "ground": ground is not None, "pedestrian_hypotheses": int(len(hyp_ped)),
                              "vehicle_hypotheses": int(len(hyp_veh))})
            eval_frames.append({"raw": raw, "context": ctx, "final": final, "labels": lab, "p": p_fused,
                                "observed": obs_fused, "res": fused.resolution, "origin": fused.origin})
            n += 1
            if bar is not None:
                bar.update(1)
        if bar is not None:
            bar.close()
        clock, cclock = time.perf_counter(), time.process_time()
        writer.close()  # the last frame's files; counted as output
        times["output"] += time.perf_counter() - clock
        cpu["output"] += time.process_time() - cclock
        if n == 0:
            raise ValueError(f"seq_dir: {seq} gave no stereo pair")
        total = sum(times.values())
        summary = {
            "sequence": sequence_label or str(seq), "frames": n, "image_size": [W_img, H_img], "max_disparity": sgm_cfg.max_disparity,
            "timing": {s: {"ms_per_frame": round(1000.0 * t / n, 3), "share": round(t / total, 4) if total else 0.0,
                           "cpu_ms_per_frame": round(1000.0 * cpu[s] / n, 3)} for s, t in times.items()},
            "ms_per_frame": round(1000.0 * total / n, 3),
            "cpu_ms_per_frame": round(1000.0 * sum(cpu.values()) / n, 3),
            "detections": int(sum(f["detections"] for f in per_frame)),
            "suppressed": int(sum(f["suppressed"] for f in per_frame)),
            "per_frame": per_frame,
            "context_model": str(ctx_path) if cfg.context else None,
            "tracks": len(track_ids) if cfg.track else None,   # confirmed tracks over the sequence
        }
        from .adas_eval import evaluate_adas

        # a bag has no ground truth: no metrics
        gt = src.ground_truth
        summary["metrics"] = evaluate_adas(gt, eval_frames, cfg.iou, cfg.free_threshold) if gt is not None else {}
        summary["region_source"] = region_source
        atomic_write_bytes(out / "summary.json", (json.dumps(summary, indent=1) + "\n").encode())
        return summary
