"""Image detections lifted to the world ground plane: a position (x, y) and its 2x2 covariance per box.

The depth of a box comes from two cues (:class:`~holoscene.track.config.LiftConfig`):

* disparity: ``z = f b / d`` with ``d`` the median of the valid disparities in the box's central half that lie
  near the disparity the ground cue predicts (the object's own pixels, not an occluder's nor the background's),
  or, when there are too few of them or no ground cue, a high quantile of them all (the object in front wins
  over the background seen beside it), ``sigma_z = z^2 / (f b) * disparity_std``;
* ground plane: the ray through the box's bottom centre meets the road (z = 0 in the vehicle frame),
  ``sigma_z = |dz/dv| * pixel_std``; unusable when the bottom is at the image's lower edge, when the ray points
  up, or when the disparity just below the box is clearly larger than the road's there (something in front
  hides the bottom, ``occlusion_strip``: the box's bottom is then no contact point, and the object's disparity
  is the median of the box's pixels behind that occluder).

Agreeing cues are fused by inverse variance; otherwise the disparity one is kept (the bottom of an occluded
box touches no ground). The point is the bottom centre at that depth, moved by ``T_world_base @ T_base_cam``
into the world (``point``: the visible surface), then pushed along the viewing direction by its class's
``centre_offset`` to the object's centre (``position``). The covariance is the first-order propagation of
(sigma_u, sigma_z), so near objects weigh more than far ones in the tracker, plus (offset / 2)^2 along the view
(the true offset depends on the viewing angle). A box with neither cue is kept with ``valid = False`` (the tracker skips it).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..detect.detection import Detection
from ..io.kitti import read_stereo_calib
from .config import LiftConfig

__all__ = ["CameraGeometry", "LiftedDetections", "lift_detections", "read_camera_geometry"]


@dataclass
class CameraGeometry:
    """Rectified left camera: intrinsics ``K`` (3x3), stereo ``baseline`` (m), ``T_base_cam`` (4x4, camera in the
    vehicle frame, whose z = 0 plane is the road) and the image size (width, height)."""

    K: np.ndarray
    baseline: float
    T_base_cam: np.ndarray
    image_size: tuple[int, int]

    def __post_init__(self) -> None:
        self.K = np.asarray(self.K, np.float64)
        self.T_base_cam = np.asarray(self.T_base_cam, np.float64)
        if self.K.shape != (3, 3) or not np.isfinite(self.K).all() or not self.K[0, 0] > 0:
            raise ValueError(f"K must be a finite 3x3 matrix with fx > 0, got {self.K.tolist()}")
        if self.T_base_cam.shape != (4, 4) or not np.isfinite(self.T_base_cam).all():
            raise ValueError(f"T_base_cam must be a finite 4x4 matrix, got shape {self.T_base_cam.shape}")
        if not (math.isfinite(self.baseline) and self.baseline > 0):
            raise ValueError(f"baseline must be finite and > 0, got {self.baseline}")
        self.Kinv = np.linalg.inv(self.K)

    @property
    def focal(self) -> float:
        """Focal length (px)."""
        return float(self.K[0, 0])


def read_camera_geometry(seq_dir: str | Path) -> CameraGeometry:
    """The left camera of a street sequence from its ``calib.txt`` (``P2``, ``baseline``, ``T_base_cam2``) and the
    image size from ``sim_config.json`` (else the first ``image_2`` PNG)."""
    seq = Path(seq_dir)
    calib = read_stereo_calib(seq / "calib.txt")
    T = None
    for line in (seq / "calib.txt").read_text(encoding="utf-8").splitlines():
        if line.startswith("T_base_cam2:"):
            vals = np.array([float(v) for v in line.split(":", 1)[1].split()])
            if vals.size != 12:
                raise ValueError(f"{seq / 'calib.txt'}: T_base_cam2 must be 12 numbers, got {vals.size}")
            T = np.vstack([vals.reshape(3, 4), [0.0, 0.0, 0.0, 1.0]])
    if T is None:
        raise ValueError(f"{seq / 'calib.txt'}: no T_base_cam2 line (the camera's pose on the vehicle is needed "
                         f"to find the ground plane)")
    size = _image_size(seq)
    return CameraGeometry(calib.K, calib.baseline, T, size)


def _image_size(seq: Path) -> tuple[int, int]:
    import json

    cfg = seq / "sim_config.json"
    if cfg.is_file():
        cam = json.loads(cfg.read_text(encoding="utf-8")).get("camera", {})
        if "width" in cam and "height" in cam:
            return int(cam["width"]), int(cam["height"])
    import cv2

    first = sorted((seq / "image_2").glob("*.png"))
    img = cv2.imread(str(first[0]), cv2.IMREAD_UNCHANGED) if first else None
    if img is None:
        raise OSError(f"{str(seq)!r}: no sim_config.json and no readable image_2/*.png to take the image size from")
    return int(img.shape[1]), int(img.shape[0])


@dataclass
class LiftedDetections:
    """One frame's detections on the world ground plane. ``position`` (M, 2) and ``covariance`` (M, 2, 2) are NaN
    where ``valid`` is False; ``depth`` (M,) along the optical axis; ``source`` (M,) 'disparity', 'ground',
    'fused' or 'none'."""

    detections: list[Detection]
    position: np.ndarray
    covariance: np.ndarray
    depth: np.ndarray
    valid: np.ndarray
    source: list[str]
    point: np.ndarray | None = None   # (M, 3) world point of the box's bottom centre (None: unknown)

    def __len__(self) -> int:
        return len(self.detections)

    @staticmethod
    def from_positions(detections: list[Detection], position, covariance) -> "LiftedDetections":
        """Detections whose world positions are known already (tests, other sensors)."""
        pos = np.asarray(position, np.float64).reshape(-1, 2)
        cov = np.asarray(covariance, np.float64)
        if cov.shape == (2, 2):
            cov = np.broadcast_to(cov, (len(pos), 2, 2)).copy()
        if len(pos) != len(detections) or cov.shape != (len(pos), 2, 2):
            raise ValueError(f"position must be ({len(detections)}, 2) and covariance ({len(detections)}, 2, 2), "
                             f"got {pos.shape} and {cov.shape}")
        valid = np.isfinite(pos).all(1) & np.isfinite(cov).all((1, 2))
        return LiftedDetections(list(detections), pos, cov, np.full(len(pos), np.nan), valid,
                                ["given" if v else "none" for v in valid])


def _box_disparities(disp: np.ndarray, box, cfg: LiftConfig, nearer=()) -> np.ndarray:
    """Valid disparities of the box's central half (columns), without the pixels inside ``nearer`` boxes (other
    detections standing in front of this one: those pixels are theirs)."""
    H, W = disp.shape
    x0, y0, x1, y1 = box
    w = x1 - x0
    c0, c1 = int(max(math.floor(x0 + 0.25 * w), 0)), int(min(math.ceil(x1 - 0.25 * w), W))
    r0, r1 = int(max(math.floor(y0), 0)), int(min(math.ceil(y1), H))
    if c1 <= c0 or r1 <= r0:
        return np.zeros(0, np.float32)
    d = disp[r0:r1, c0:c1]
    keep = np.isfinite(d) & (d >= cfg.min_disparity)
    for b in nearer:
        a0, a1 = int(max(math.floor(b[0]), c0)) - c0, int(min(math.ceil(b[2]), c1)) - c0
        e0, e1 = int(max(math.floor(b[1]), r0)) - r0, int(min(math.ceil(b[3]), r1)) - r0
        if a1 > a0 and e1 > e0:
            keep[e0:e1, a0:a1] = False
    return d[keep]


def _nearer_boxes(boxes: np.ndarray, i: int, cfg: LiftConfig) -> np.ndarray:
    """The detections that overlap box ``i`` and stand in front of it: on the road, the nearer of two objects
    has the lower bottom edge (by ``nearer_margin`` px at least)."""
    if not cfg.nearer_margin or len(boxes) < 2:
        return boxes[:0]
    b = boxes[i]
    over = (boxes[:, 0] < b[2]) & (boxes[:, 2] > b[0]) & (boxes[:, 1] < b[3]) & (boxes[:, 3] > b[1])
    over &= boxes[:, 3] > b[3] + cfg.nearer_margin
    over[i] = False
    return boxes[over]


def _bottom_occluder(disp: np.ndarray, box, u: float, v: float, cam: CameraGeometry, cfg: LiftConfig) -> float:
    """The disparity of what stands in front of the box's bottom edge, NaN if nothing does: the rows just below
    it are clearly nearer than the road at those rows would be (a road pixel there has the ground plane's
    disparity; an upright occluder, nearer than that road point, a larger one). Then the bottom is an occlusion
    boundary, not the object's contact with the road (a far truck seen over the car in front of the vehicle)."""
    H, W = disp.shape
    x0, _, x1, y1 = box
    rows = max(2, int(round(cfg.occlusion_strip * (box[3] - box[1]))))
    w = x1 - x0
    c0, c1 = int(max(math.floor(x0 + 0.25 * w), 0)), int(min(math.ceil(x1 - 0.25 * w), W))
    r0, r1 = int(math.ceil(y1)), min(int(math.ceil(y1)) + rows, H)
    if c1 <= c0 or r1 <= r0:
        return math.nan
    d = disp[r0:r1, c0:c1]
    d = d[np.isfinite(d) & (d >= cfg.min_disparity)]
    z_road, _ = _ground_depth(u, v + 0.5 * (r1 - r0), cam, cfg)
    z_next, _ = _ground_depth(u, v + 0.5 * (r1 - r0) + cfg.pixel_std, cam, cfg)
    if d.size < cfg.min_disparity_pixels or not (math.isfinite(z_road) and math.isfinite(z_next)):
        return math.nan
    fb = cam.focal * cam.baseline
    d_road = fb / z_road
    tol = cfg.agreement_sigma * math.hypot(cfg.disparity_std, fb / z_next - d_road)   # disparity and row noise
    d_below = float(np.median(d))
    return d_below if d_below > d_road + tol else math.nan


def _ground_depth(u: float, v: float, cam: CameraGeometry, cfg: LiftConfig) -> tuple[float, float]:
    R, t = cam.T_base_cam[:3, :3], cam.T_base_cam[:3, 3]
    g = R[2] @ cam.Kinv                   # base-frame height rate of the ray K^-1 (u, v, 1) per unit depth
    dz = g[0] * u + g[1] * v + g[2]
    if not dz < -1e-9 or t[2] <= 0:
        return math.nan, math.nan
    s = -t[2] / dz                        # depth along the optical axis (the ray's third component is 1)
    ds_dv = t[2] / (dz * dz) * g[1]
    return s, abs(ds_dv) * cfg.pixel_std


def lift_detections(detections: list[Detection], cam: CameraGeometry, T_world_base: np.ndarray,
                    disparity: np.ndarray | None = None, config: LiftConfig | None = None) -> LiftedDetections:
    """Lift each detection's box to a world ground-plane position with covariance (module docstring).
    ``disparity`` (H, W) float32 with NaN = invalid, or None (ground plane only)."""
    cfg = config or LiftConfig()
    T_wb = np.asarray(T_world_base, np.float64)
    if T_wb.shape != (4, 4) or not np.isfinite(T_wb).all():
        raise ValueError(f"T_world_base must be a finite 4x4 matrix, got shape {T_wb.shape}")
    if disparity is not None:
        disparity = np.asarray(disparity)
        if disparity.ndim != 2:
            raise ValueError(f"disparity must have shape (H, W), got {disparity.shape}")
    T_wc = T_wb @ cam.T_base_cam
    R_wc = T_wc[:3, :3]
    W, H = cam.image_size
    fb = cam.focal * cam.baseline
    n = len(detections)
    pos = np.full((n, 2), np.nan)
    cov = np.full((n, 2, 2), np.nan)
    depth = np.full(n, np.nan)
    src = ["none"] * n
    pts = np.full((n, 3), np.nan)
    boxes = np.array([d.box for d in detections], np.float64).reshape(n, 4)
    for i, det in enumerate(detections):
        x0, y0, x1, y1 = det.box
        u, v = 0.5 * (x0 + x1) - 0.5, y1 - 0.5
        zd = sd = zg = sg = d_occ = math.nan
        if cfg.use_ground and y1 < H - cfg.edge_margin:
            zg, sg = _ground_depth(u, v, cam, cfg)
            if disparity is not None and cfg.occlusion_strip > 0 and math.isfinite(zg):
                d_occ = _bottom_occluder(disparity, det.box, u, v, cam, cfg)
                if math.isfinite(d_occ):
                    zg = sg = math.nan
        if disparity is not None:
            d = _box_disparities(disparity, det.box, cfg)
            behind = d[d < d_occ - cfg.agreement_sigma * cfg.disparity_std]
            if behind.size >= cfg.min_disparity_pixels:
                zd = fb / float(np.median(behind))   # an occluded object lies behind its occluder
            if d.size >= cfg.min_disparity_pixels:
                if math.isfinite(zg):
                    # the object's own pixels are those near the disparity its contact point predicts; a nearer
                    # occluder inside the box (the high quantile's choice) must not pull it forward
                    dg = fb / zg
                    tol = max(cfg.agreement_sigma * fb / (zg * zg) * sg, cfg.agreement_sigma * cfg.disparity_std)
                    near = d[np.abs(d - dg) <= tol]
                    if near.size >= cfg.min_disparity_pixels:
                        d = near
                        zd = fb / float(np.median(d))
            if d.size >= cfg.min_disparity_pixels and not math.isfinite(zd):
                # no contact point to pick the object's pixels: the box's high quantile, after dropping the
                # pixels of detections in front of it (else a nearer car across the box would be its depth)
                own = _box_disparities(disparity, det.box, cfg, _nearer_boxes(boxes, i, cfg))
                zd = fb / float(np.quantile(own if own.size >= cfg.min_disparity_pixels else d,
                                            cfg.disparity_quantile))
            sd = zd * zd / fb * cfg.disparity_std
        if math.isfinite(zd) and math.isfinite(zg) and abs(zd - zg) <= cfg.agreement_sigma * math.hypot(sd, sg):
            wd, wg = 1.0 / sd ** 2, 1.0 / sg ** 2
            z, sz, src[i] = (wd * zd + wg * zg) / (wd + wg), math.sqrt(1.0 / (wd + wg)), "fused"
        elif math.isfinite(zd):
            z, sz, src[i] = zd, sd, "disparity"
        elif math.isfinite(zg):
            z, sz, src[i] = zg, sg, "ground"
        else:
            continue
        if not 0 < z <= cfg.max_depth:
            src[i] = "none"
            continue
        ray = cam.Kinv @ np.array([u, v, 1.0])
        k0 = cam.Kinv[:, 0]
        c3 = sz * sz * np.outer(ray, ray) + (cfg.pixel_std * z) ** 2 * np.outer(k0, k0)
        cw = R_wc @ c3 @ R_wc.T
        p = T_wc[:3, :3] @ (z * ray) + T_wc[:3, 3]
        off = cfg.centre_offset.get(det.category, cfg.default_centre_offset)
        view = p[:2] - T_wc[:2, 3]
        view /= max(float(np.linalg.norm(view)), 1e-9)
        pos[i] = p[:2] + off * view
        pts[i] = p
        cov[i] = cw[:2, :2] + (0.5 * off) ** 2 * np.outer(view, view) + np.eye(2) * 0.01   # 10 cm floor
        depth[i] = z
    valid = np.isfinite(pos).all(1)
    return LiftedDetections(list(detections), pos, cov, depth, valid, src, pts)
