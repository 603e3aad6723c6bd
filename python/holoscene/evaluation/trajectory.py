"""Trajectory evaluation: absolute trajectory error (ATE/APE) and relative pose error (RPE), computed the way
evo (``evo_ape`` / ``evo_rpe``) computes them, so the numbers agree with evo on the same files.

* **Association** by timestamp within ``max_dt`` (evo's ``associate_trajectories``: the shorter trajectory's
  stamps look up their nearest stamp in the longer one; pairs farther apart than ``max_dt`` are dropped).
  KITTI files have no stamps: poses pair by index (and must be equally many).
* **Alignment** of the estimate onto the reference by Umeyama's least-squares method on the associated
  positions: ``se3`` (rotation + translation, evo ``--align``), ``sim3`` (+ scale, evo ``--align
  --correct_scale``), ``se2`` (both trajectories projected to the xy plane first, z = 0 and yaw only, then
  Umeyama in 2D: rotation about z + xy translation; for planar robots), ``none``.
* **ATE** = ``|t(Q_i^-1 S P_i)|`` per pose (evo's APE of the translation part), reported as RMSE, mean,
  median, std, min, max.
* **RPE** over pose pairs ``(i, i + delta)`` (delta in frames): ``E_i = (Q_i^-1 Q_j)^-1 (P_i^-1 P_j)``; the
  translation error is ``|t(E_i)|`` (m), the rotation error the angle of ``R(E_i)`` (degrees). As in evo, RPE
  is taken after the same alignment (only the scale of sim3 changes it).

One implementation for every evaluation in holoscene (laser odometry, scene-graph camera poses, ...).
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from ..config import Config, option
from ..io.tum import read_tum

__all__ = ["TrajectoryEvalConfig", "Trajectory", "read_trajectory", "associate", "umeyama", "align_trajectory", "ate", "rpe",
           "evaluate_trajectory", "TrajectoryMetrics", "ALIGNMENTS"]

Alignment = Literal["se2", "se3", "sim3", "none"]
ALIGNMENTS: tuple[str, ...] = ("se2", "se3", "sim3", "none")


@dataclass
class TrajectoryEvalConfig(Config):
    """Settings of ``holoscene eval trajectory`` (evo's defaults)."""

    align: Literal["se2", "se3", "sim3", "none"] = option("se3", doc="se3 (evo -a), sim3 (evo -a -s), se2, none")
    max_dt: float = option(0.01, ge=0, doc="stamp association tolerance (s)")
    delta: int = option(1, ge=1, doc="RPE pose pairs (i, i + delta), in frames")


@dataclass
class Trajectory:
    """Stamped poses: ``stamps (N,)`` seconds (None for KITTI files: pair by index) and ``poses (N, 4, 4)``."""

    poses: np.ndarray
    stamps: np.ndarray | None = None
    name: str = ""

    def __post_init__(self) -> None:
        P = np.asarray(self.poses, dtype=np.float64)
        if P.ndim != 3 or P.shape[1:] != (4, 4):
            raise ValueError(f"{self.name or 'poses'}: poses must have shape (N, 4, 4), got {P.shape}")
        if not np.isfinite(P).all():
            raise ValueError(f"{self.name or 'poses'}: poses must be finite")
        self.poses = P
        if self.stamps is not None:
            t = np.asarray(self.stamps, dtype=np.float64).reshape(-1)
            if len(t) != len(P):
                raise ValueError(f"{self.name or 'trajectory'}: {len(t)} stamps for {len(P)} poses")
            if not np.isfinite(t).all():
                raise ValueError(f"{self.name or 'trajectory'}: stamps must be finite")
            self.stamps = t

    def __len__(self) -> int:
        return len(self.poses)

    @property
    def positions(self) -> np.ndarray:
        """(N, 3) positions of the poses."""
        return self.poses[:, :3, 3]


def _read_kitti(p: Path) -> np.ndarray:
    poses = []
    with open(p, encoding="utf-8", errors="replace") as fh:
        for lineno, line in enumerate(fh, 1):
            s = line.strip()
            if not s or s.startswith("#"):
                continue
            try:
                v = np.array([float(x) for x in s.split()])
            except ValueError:
                raise ValueError(f"{p}: line {lineno}: KITTI pose fields must be numbers, got {s[:60]!r}") from None
            if v.size != 12:
                raise ValueError(f"{p}: line {lineno}: KITTI pose needs 12 fields (3x4 row-major), got {v.size}")
            T = np.eye(4)
            T[:3, :] = v.reshape(3, 4)
            poses.append(T)
    return np.asarray(poses).reshape(-1, 4, 4)


def read_trajectory(path: str | os.PathLike, topic: str | None = None, flag: str = "--topic") -> Trajectory:
    """Read a TUM (``t x y z qx qy qz qw``, also holoscene's ``trajectory.tum``) or KITTI (12 numbers per line,
    no stamps) trajectory; the format is told by the number of fields on the first pose line. A ROS bag gives
    the poses of ``topic`` (PoseStamped, PoseWithCovarianceStamped, TransformStamped or Odometry; default: the
    only such topic, else an error naming ``flag``).
    OSError if unreadable, ValueError naming the file and line if malformed or empty."""
    from ..io.rosbag import is_bag

    if is_bag(path):
        from ..io.rosbag.trajectory import read_bag_trajectory

        stamps, poses = read_bag_trajectory(path, topic, flag)
        return Trajectory(poses, stamps, f"{Path(path).name}:{topic or 'poses'}")
    if topic is not None:
        raise ValueError(f"{flag} {topic}: {str(path)!r} is a file, not a ROS bag; a topic applies to bags only")
    p = Path(path)
    if not p.is_file():
        raise OSError(f"trajectory {str(p)!r} does not exist or is not a file")
    with open(p, encoding="utf-8", errors="replace") as fh:
        first = next((ln.split() for ln in fh if ln.strip() and not ln.lstrip().startswith("#")), None)
    if first is None:
        raise ValueError(f"{p}: the trajectory has no poses")
    nfields = len(first[0].split(",")) if len(first) == 1 else len(first)
    if nfields == 12:
        return Trajectory(_read_kitti(p), None, p.name)
    stamps, poses = read_tum(p)
    if not len(stamps):
        raise ValueError(f"{p}: the trajectory has no poses")
    return Trajectory(poses, stamps, p.name)


def _matching(stamps_1: np.ndarray, stamps_2: np.ndarray, max_dt: float) -> tuple[list[int], list[int]]:
    """For each stamp of ``stamps_1`` the nearest of (sorted) ``stamps_2`` within ``max_dt`` (evo's rule, ties to
    the earlier stamp)."""
    if np.any(np.diff(stamps_2) < 0):
        i1, i2 = [], []
        for i, s in enumerate(stamps_1):
            d = np.abs(stamps_2 - s)
            j = int(np.argmin(d))
            if d[j] <= max_dt:
                i1.append(i)
                i2.append(j)
        return i1, i2
    i1, i2 = [], []
    n = len(stamps_2)
    for i, s in enumerate(stamps_1):
        if s < stamps_2[0] - max_dt or s > stamps_2[-1] + max_dt:
            continue
        j = min(int(np.searchsorted(stamps_2, s, side="right")), n - 1)
        ub = stamps_2[j] - s
        lb = s - stamps_2[j - 1] if j > 0 else math.inf
        if ub <= max_dt and ub < lb:
            best = j
        elif lb <= max_dt and lb <= ub:
            best = j - 1
        else:
            continue
        i1.append(i)
        i2.append(best)
    return i1, i2


def associate(ref: Trajectory, est: Trajectory, max_dt: float = 0.01) -> tuple[np.ndarray, np.ndarray]:
    """Indices ``(i_ref, i_est)`` of the associated poses. Stamped trajectories: the shorter one's stamps find
    their nearest within ``max_dt`` in the longer one. Without stamps (KITTI): by index, equal lengths required.
    ValueError when nothing associates."""
    if not max_dt >= 0:
        raise ValueError(f"max_dt must be >= 0, got {max_dt}")
    if ref.stamps is None or est.stamps is None:
        if len(ref) != len(est):
            raise ValueError(f"trajectories without stamps pair by index and must have the same length, got "
                             f"{len(ref)} ({ref.name or 'reference'}) and {len(est)} ({est.name or 'estimate'})")
        idx = np.arange(len(ref))
        return idx, idx.copy()
    if len(est) > len(ref):
        i_ref, i_est = _matching(ref.stamps, est.stamps, max_dt)
    else:
        i_est, i_ref = _matching(est.stamps, ref.stamps, max_dt)
    if not i_ref:
        raise ValueError(f"no timestamps of {est.name or 'the estimate'} "
                         f"[{est.stamps[0]:.6f}, {est.stamps[-1]:.6f}] match {ref.name or 'the reference'} "
                         f"[{ref.stamps[0]:.6f}, {ref.stamps[-1]:.6f}] within max_dt = {max_dt} s")
    return np.asarray(i_ref), np.asarray(i_est)


def umeyama(x: np.ndarray, y: np.ndarray, with_scale: bool = False) -> tuple[np.ndarray, np.ndarray, float]:
    """Least-squares ``(R, t, c)`` with ``y ~ c R x + t`` for point sets ``x, y`` of shape (N, m) (Umeyama 1991).
    ValueError when the points are too few or degenerate (rank < m - 1)."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if x.shape != y.shape or x.ndim != 2:
        raise ValueError(f"x and y must be (N, m) arrays of one shape, got {x.shape} and {y.shape}")
    n, m = x.shape
    mx, my = x.mean(axis=0), y.mean(axis=0)
    xc, yc = x - mx, y - my
    sigma_x = float((xc ** 2).sum()) / n
    cov = yc.T @ xc / n
    u, d, vt = np.linalg.svd(cov)
    if np.count_nonzero(d > np.finfo(d.dtype).eps) < m - 1:
        raise ValueError(f"alignment impossible: the {n} associated positions are degenerate "
                         f"(covariance rank < {m - 1}); use --align none")
    s = np.eye(m)
    if np.linalg.det(u) * np.linalg.det(vt) < 0:
        s[-1, -1] = -1
    R = u @ s @ vt
    c = float(np.trace(np.diag(d) @ s) / sigma_x) if with_scale else 1.0
    t = my - c * R @ mx
    return R, t, c


def _project_xy(poses: np.ndarray) -> np.ndarray:
    """Poses moved into the xy plane: z = 0, rotation reduced to its yaw (evo's ``project(Plane.XY)`` uses the
    sxyz Euler yaw, which is atan2(R10, R00))."""
    out = np.tile(np.eye(4), (len(poses), 1, 1))
    yaw = np.arctan2(poses[:, 1, 0], poses[:, 0, 0])
    c, s = np.cos(yaw), np.sin(yaw)
    out[:, 0, 0], out[:, 0, 1], out[:, 1, 0], out[:, 1, 1] = c, -s, s, c
    out[:, :2, 3] = poses[:, :2, 3]
    return out


def align_trajectory(ref_poses: np.ndarray, est_poses: np.ndarray, align: Alignment = "se3"
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Associated (N, 4, 4) poses -> ``(ref, est aligned, S, scale)``: S (4x4, rotation + translation) and scale
    map the estimate onto the reference (``p' = scale * R p + t``). se2 projects both to the xy plane first."""
    if align not in ALIGNMENTS:
        raise ValueError(f"align must be one of {', '.join(ALIGNMENTS)}, got {align!r}")
    ref = np.array(ref_poses, dtype=np.float64)
    est = np.array(est_poses, dtype=np.float64)
    if align == "se2":
        ref, est = _project_xy(ref), _project_xy(est)
    S, scale = np.eye(4), 1.0
    if align == "none":
        return ref, est, S, scale
    if align == "se2":
        R2, t2, _ = umeyama(est[:, :2, 3], ref[:, :2, 3])
        S[:2, :2], S[:2, 3] = R2, t2
    else:
        R, t, scale = umeyama(est[:, :3, 3], ref[:, :3, 3], with_scale=(align == "sim3"))
        S[:3, :3], S[:3, 3] = R, t
    est = est.copy()
    est[:, :3, 3] *= scale  # evo: scale the positions, then transform
    est = S @ est
    return ref, est, S, scale


def _stats(e: np.ndarray) -> dict[str, float]:
    return {"rmse": float(np.sqrt(np.mean(e ** 2))), "mean": float(np.mean(e)), "median": float(np.median(e)),
            "std": float(np.std(e)), "min": float(np.min(e)), "max": float(np.max(e)),
            "sse": float(np.sum(e ** 2)), "count": int(e.size)}


def _inv(T: np.ndarray) -> np.ndarray:
    """Inverse of rigid (..., 4, 4) transforms."""
    out = np.zeros_like(T)
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, T[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


def ate(ref: np.ndarray, est: np.ndarray) -> np.ndarray:
    """Per-pose translation error ``|t(Q_i^-1 P_i)|`` (m) of associated, aligned (N, 4, 4) poses."""
    E = _inv(ref) @ est
    return np.linalg.norm(E[:, :3, 3], axis=1)


def _rotation_angle(R: np.ndarray) -> np.ndarray:
    cos = np.clip((np.trace(R, axis1=-2, axis2=-1) - 1.0) / 2.0, -1.0, 1.0)
    return np.arccos(cos)


def rpe(ref: np.ndarray, est: np.ndarray, delta: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Relative pose errors over the pairs ``(i, i + delta)``: (translation m, rotation deg) arrays."""
    if delta < 1:
        raise ValueError(f"delta must be >= 1 frame, got {delta}")
    if len(ref) <= delta:
        raise ValueError(f"RPE with delta {delta} needs more than {delta} associated poses, got {len(ref)}")
    i = np.arange(0, len(ref) - delta)
    j = i + delta
    Q = _inv(ref[i]) @ ref[j]
    P = _inv(est[i]) @ est[j]
    E = _inv(Q) @ P
    return np.linalg.norm(E[:, :3, 3], axis=1), np.degrees(_rotation_angle(E[:, :3, :3]))


@dataclass
class TrajectoryMetrics:
    """What :func:`evaluate_trajectory` measured (``to_dict`` is the ``--json`` content)."""

    align: str
    max_dt: float
    delta: int
    num_ref: int
    num_est: int
    num_associated: int
    scale: float
    alignment: np.ndarray  #: 4x4 S (rotation + translation applied after the scale)
    ate: dict[str, float] = field(default_factory=dict)
    rpe_translation: dict[str, float] = field(default_factory=dict)
    rpe_rotation_deg: dict[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict:
        """The metrics as the versioned JSON document."""
        cfg = TrajectoryEvalConfig(self.align, self.max_dt, self.delta)  # type: ignore[arg-type]
        return {"format": "holoscene.trajectory_metrics", "version": 1, "config": cfg.to_dict(),
                "align": self.align, "max_dt": self.max_dt,
                "delta_frames": self.delta, "poses": {"reference": self.num_ref, "estimate": self.num_est,
                                                      "associated": self.num_associated},
                "scale": self.scale, "alignment": self.alignment.tolist(), "ate": self.ate,
                "rpe": {"translation": self.rpe_translation, "rotation_deg": self.rpe_rotation_deg}}


def evaluate_trajectory(ref: Trajectory, est: Trajectory, align: Alignment = "se3", max_dt: float = 0.01,
                        delta: int = 1) -> TrajectoryMetrics:
    """Associate, align (see the module docs) and measure ATE and RPE of ``est`` against ``ref``."""
    i_ref, i_est = associate(ref, est, max_dt)
    R, E, S, scale = align_trajectory(ref.poses[i_ref], est.poses[i_est], align)
    m = TrajectoryMetrics(align, float(max_dt), int(delta), len(ref), len(est), len(i_ref), scale, S)
    m.ate = _stats(ate(R, E))
    if len(i_ref) > delta:
        t_err, r_err = rpe(R, E, delta)
        m.rpe_translation, m.rpe_rotation_deg = _stats(t_err), _stats(r_err)
    return m
