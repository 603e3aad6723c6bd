"""Multi-object tracker on the world ground plane.

Each track is a Kalman filter with state (x, y, vx, vy) in the world frame (constant velocity; white-noise
acceleration of the track's class, :class:`~holoscene.track.config.TrackerConfig`). With ``static_model`` a
stationary filter (velocity 0, slow position drift) runs beside it, mixed one way as in an IMM. The reported
velocity is the two models' mixture, so a parked object reports ~0 instead of its depth noise. Prediction and
association stay the constant-velocity filter's (docs/tracking.md). Every frame:

1. predict all tracks to the frame's time (``dt`` from the previous frame; time going backwards is a ValueError);
2. cost of track i and detection j: ``d2 + ln det S`` (the negative log-likelihood of the innovation, ``d2`` its
   squared Mahalanobis distance, ``S = P_xy + R_j``), forbidden when ``d2 > gate_chi2`` or when their classes are
   in different groups (``class_groups``: car/van/truck/bus track together); tentative tracks pay
   ``tentative_penalty`` so that confirmed tracks are served first; Hungarian assignment
   (``scipy.optimize.linear_sum_assignment``); with a box predictor, the image overlap of the track's predicted
   box and the detection's box is gated and added to the cost too;
3. matched tracks are updated; unmatched detections that are not duplicates of a matched track
   (``d2 < birth_suppression_chi2``) start tentative tracks;
4. a tentative track is confirmed with ``birth_hits`` hits within its first ``birth_window`` frames, or as soon
   as its detections' scores add up to ``birth_score`` (two confident ones), and deleted when it can no longer
   be; a confirmed track is deleted after ``max_misses`` consecutive misses, so it keeps its id through shorter
   occlusions (coasting on its prediction; reported for ``report_misses`` frames if it has ``birth_hits`` hits).
   Misses while its predicted box is hidden behind a nearer detection (``occlusion_cover``) are explained: they
   do not count towards ``max_misses`` (at most ``occluded_max_misses`` in all), and a hidden track is not
   reported.

All tracks live in structure-of-arrays form, so one frame is a handful of batched numpy operations whatever the
number of objects (< 1 ms for 50, ``benchmarks/track_street.py``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

from .config import TrackerConfig
from .lift import LiftedDetections

__all__ = ["Track", "FrameTracks", "MultiObjectTracker"]

_FORBIDDEN = 1e9


MAX_GAP = 1e9  #: seconds one update may advance (about 32 years)
_STATIC_VAR = 1e-6  # velocity variance of the stationary model ((1 mm/s)^2: zero, kept invertible)
_MU_FLOOR = 1e-4    # no model's probability drops to 0 (it could never come back)


def _mixture(w0: np.ndarray, x: np.ndarray, P: np.ndarray) -> np.ndarray:
    """Moment-matched mixture of two Gaussians per track, weights (w0, 1 - w0), x (k, 2, 4), P (k, 2, 4, 4):
    (k, 20), the mean then the flattened covariance."""
    w0, w1 = w0[:, None], 1.0 - w0[:, None]
    d = x[:, 0] - x[:, 1]
    m = w0 * x[:, 0] + w1 * x[:, 1]
    C = w0[:, :, None] * P[:, 0] + w1[:, :, None] * P[:, 1] + (w0 * w1)[:, :, None] * d[:, :, None] * d[:, None, :]
    return np.concatenate([m, C.reshape(-1, 16)], 1)


def _inv2(S: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inverse and determinant of (k, 2, 2) symmetric matrices (closed form: cheaper than np.linalg for 2x2)."""
    a, b, d = S[:, 0, 0], S[:, 0, 1], S[:, 1, 1]
    det = a * d - b * b
    inv = np.empty_like(S)
    inv[:, 0, 0], inv[:, 1, 1] = d / det, a / det
    inv[:, 0, 1] = inv[:, 1, 0] = -b / det
    return inv, det


def _kf_update(x: np.ndarray, P: np.ndarray, z: np.ndarray, R: np.ndarray):
    """Batched Kalman update of (k, 4) states with (k, 2) position measurements; also the log-likelihood of the
    innovation (without the constant)."""
    Sinv, det = _inv2(P[:, 0:2, 0:2] + R)
    y = z - x[:, 0:2]
    K = P[:, :, 0:2] @ Sinv                                          # (k, 4, 2)
    x_new = x + np.einsum("kij,kj->ki", K, y)
    IKH = np.broadcast_to(np.eye(4), P.shape).copy()
    IKH[:, :, 0:2] -= K
    P_new = IKH @ P @ np.swapaxes(IKH, 1, 2) + K @ R @ np.swapaxes(K, 1, 2)   # Joseph form: stays PSD
    loglik = -0.5 * (np.einsum("ki,kij,kj->k", y, Sinv, y) + np.log(det))
    return x_new, 0.5 * (P_new + np.swapaxes(P_new, 1, 2)), loglik


@dataclass
class Track:
    """One track as reported for one frame (world frame, metres, seconds)."""

    id: int
    category: str
    box: tuple[float, float, float, float]
    position: tuple[float, float]
    velocity: tuple[float, float]
    covariance: list[list[float]]      # 4x4 over (x, y, vx, vy)
    age: float                         # seconds since the first detection
    hits: int
    misses: int                        # frames since the last detection (0: detected in this frame)
    score: float
    detection: int = -1                # index of the frame's detection that updated it (-1: coasting)
    anchor: tuple[float, ...] | None = None  # when ``box`` was measured: the world point of its bottom centre
    #                                          (x, y, z), its depth (m) and the measured centre (x, y)

    def to_dict(self) -> dict:
        """The track as JSON-ready data (rounded)."""
        return {"id": self.id, "category": self.category, "box": [round(v, 2) for v in self.box],
                "position": [round(v, 4) for v in self.position], "velocity": [round(v, 4) for v in self.velocity],
                "covariance": [[round(v, 6) for v in row] for row in self.covariance], "age": round(self.age, 4),
                "hits": self.hits, "misses": self.misses, "score": round(self.score, 4), "detection": self.detection,
                "anchor": None if self.anchor is None else [round(v, 4) for v in self.anchor]}

    @classmethod
    def from_dict(cls, d: dict) -> "Track":
        """A track from ``to_dict``'s form; ValueError for a missing or bad field."""
        try:
            return cls(id=int(d["id"]), category=str(d["category"]), box=tuple(float(v) for v in d["box"]),
                       position=tuple(float(v) for v in d["position"]),
                       velocity=tuple(float(v) for v in d["velocity"]),
                       covariance=[[float(v) for v in row] for row in d["covariance"]], age=float(d["age"]),
                       hits=int(d["hits"]), misses=int(d["misses"]), score=float(d["score"]),
                       detection=int(d.get("detection", -1)),
                       anchor=None if d.get("anchor") is None else tuple(float(v) for v in d["anchor"]))
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"track record {d!r}: {exc}") from None


@dataclass
class FrameTracks:
    """The tracker's output for one frame: the reported (confirmed) tracks and, for every input detection, the
    internal track it fed (``assignment[j]``: a track uid, -1 if it was skipped: no depth, filtered class or
    score, or a duplicate of a matched track), plus that track's state after the update (``support``)."""

    timestamp: float
    tracks: list[Track]
    assignment: np.ndarray
    confirmed: np.ndarray             # per detection: its track is confirmed (after this frame)
    hits: np.ndarray                  # per detection: its track's hits so far
    uid_to_id: dict[int, int] = field(default_factory=dict)


class MultiObjectTracker:
    """Online tracker (module docstring). ``update(lifted, t)`` once per frame, in time order."""

    def __init__(self, config: TrackerConfig | None = None) -> None:
        self.config = (config or TrackerConfig()).validate()
        self._groups: dict[str, int] = {}
        self._keep = set(self.config.categories)
        self.reset()

    def reset(self) -> None:
        """Forget every track (a new sequence starts; ids start again at 1)."""
        self.x = np.zeros((0, 4))                   # constant-velocity filter (association and prediction)
        self.P = np.zeros((0, 4, 4))
        self.xs = np.zeros((0, 2))                  # stationary filter: position only (its velocity is 0)
        self.Ps = np.zeros((0, 2, 2))
        self.mu = np.zeros(0)                       # probability that the track is stationary
        self.uid = np.zeros(0, np.int64)
        self.track_id = np.zeros(0, np.int64)        # public id, -1 until confirmed
        self.group = np.zeros(0, np.int64)
        self.q = np.zeros(0)                        # acceleration noise of the track's class
        self.hits = np.zeros(0, np.int64)
        self.misses = np.zeros(0, np.int64)
        self.hidden_misses = np.zeros(0, np.int64)   # of those, frames its predicted box was behind a nearer detection
        self.frames = np.zeros(0, np.int64)          # frames since birth (1 in the birth frame)
        self.first_t = np.zeros(0)
        self.score = np.zeros(0)
        self.score_sum = np.zeros(0)                 # sum of the scores of its detections (score-weighted birth)
        self.box = np.zeros((0, 4))
        self.anchor = np.zeros((0, 6))
        self.votes: list[dict[str, float]] = []
        self.t: float | None = None
        self._next_uid = 0
        self._next_id = 1

    # ---- helpers ---------------------------------------------------------------------------------------
    def _group_of(self, category: str) -> int:
        g = self.config.class_groups.get(category, category)
        return self._groups.setdefault(g, len(self._groups))

    def _accel(self, category: str) -> float:
        return self.config.accel_noise.get(category, self.config.default_accel_noise)

    def _speed0(self, category: str) -> float:
        return self.config.init_speed.get(category, self.config.default_init_speed)

    @property
    def num_tracks(self) -> int:
        """Number of live tracks."""
        return len(self.uid)

    def _predict(self, dt: float) -> None:
        if dt <= 0 or not len(self.x):
            return
        if self.config.static_model:
            self._mix(dt)
        self.x[:, 0:2] += dt * self.x[:, 2:4]
        P = self.P
        # F P F^T for F = [[I, dt I], [0, I]], written out (cheaper than two batched matmuls)
        Ppp, Ppv, Pvv = P[:, 0:2, 0:2], P[:, 0:2, 2:4], P[:, 2:4, 2:4]
        new_pp = Ppp + dt * (Ppv + np.swapaxes(Ppv, 1, 2)) + dt * dt * Pvv
        new_pv = Ppv + dt * Pvv
        q2 = (self.q ** 2)[:, None, None] * np.eye(2)
        P[:, 0:2, 0:2] = new_pp + q2 * (dt ** 4 / 4)
        P[:, 0:2, 2:4] = new_pv + q2 * (dt ** 3 / 2)
        P[:, 2:4, 0:2] = np.swapaxes(P[:, 0:2, 2:4], 1, 2)
        P[:, 2:4, 2:4] = Pvv + q2 * dt * dt

    def _mix(self, dt: float) -> None:
        """IMM mixing, one way: the stationary filter starts the frame from the mixture of both filters, weighted
        by the chance that the track switched (``static_switch_rate``) and by the models' probabilities; the
        constant-velocity filter keeps its own state (it alone predicts and associates, so a slow walker the
        models cannot yet tell from a standing one keeps its velocity through an occlusion). Then the stationary
        position drifts by ``static_drift`` (the visible surface slides as the view changes)."""
        stay = math.exp(-self.config.static_switch_rate * dt)
        c = self.mu * stay + (1 - self.mu) * (1 - stay)                 # predicted P(stationary)
        w = (1 - self.mu) * (1 - stay) / np.maximum(c, 1e-300)          # P(was moving | is stationary)
        d = self.x[:, 0:2] - self.xs
        self.xs = self.xs + w[:, None] * d
        self.Ps = (w[:, None, None] * self.P[:, 0:2, 0:2] + (1 - w)[:, None, None] * self.Ps
                   + (w * (1 - w))[:, None, None] * d[:, :, None] * d[:, None, :]
                   + np.eye(2) * (self.config.static_drift ** 2 * dt))
        self.mu = c

    def output_state(self, idx=slice(None)) -> tuple[np.ndarray, np.ndarray]:
        """The reported state of tracks ``idx``: (k, 4) and (k, 4, 4). With ``static_model``: the velocity and
        the covariance of the moment-matched mixture of the two models, the position of the constant-velocity
        filter (the one that predicts and associates: a coasting track's box follows it); else the
        constant-velocity filter's."""
        x, P = self.x[idx], self.P[idx]
        if not self.config.static_model:
            return x, P
        k = len(x)
        xs = np.zeros((k, 4))
        xs[:, 0:2] = self.xs[idx]
        Ps = np.zeros((k, 4, 4))
        Ps[:, 0:2, 0:2] = self.Ps[idx]
        Ps[:, 2, 2] = Ps[:, 3, 3] = _STATIC_VAR
        out = _mixture(1.0 - self.mu[idx], np.stack([x, xs], 1), np.stack([P, Ps], 1))
        return np.c_[x[:, 0:2], out[:, 2:4]], out[:, 4:].reshape(-1, 4, 4)

    # ---- one frame -------------------------------------------------------------------------------------
    def update(self, lifted: LiftedDetections, timestamp: float, box_predictor=None) -> FrameTracks:
        """Advance to ``timestamp`` (s, not earlier than the previous frame's) and fuse one frame's detections.

        ``box_predictor(position (n, 2), anchor (n, 6), box (n, 4)) -> (n, 4)`` (optional, e.g.
        :class:`holoscene.track.project.BoxPredictor`): the tracks' boxes at their predicted positions in this
        frame's image (NaN: unknown); pairs whose boxes overlap less than ``box_gate`` are then forbidden and
        ``box_weight * (1 - IoU)`` is added to the cost, so the precise image overlap helps where depth is poor."""
        c = self.config
        t = float(timestamp)
        if not math.isfinite(t):
            raise ValueError(f"timestamp must be finite, got {timestamp}")
        if self.t is not None and t < self.t:
            raise ValueError(f"timestamp must not go backwards: got {t:.6f} s after {self.t:.6f} s "
                             f"(call reset() to start a new sequence)")
        dt = 0.0 if self.t is None else t - self.t
        if not dt <= MAX_GAP:  # dt ** 4 of the prediction would overflow; no track survives such a gap anyway
            raise ValueError(f"timestamp jumps by {dt:.6g} s after {self.t:.6f} s (at most {MAX_GAP:g} s within one "
                             f"sequence; call reset() to start a new one)")
        self.t = t
        self._predict(dt)
        self.frames += 1

        dets = lifted.detections
        m = len(dets)
        cats = [d.category for d in dets]
        dscore = np.fromiter((d.score for d in dets), np.float64, m)
        dbox = np.array([d.box for d in dets], np.float64).reshape(m, 4)
        use = lifted.valid & (dscore >= c.min_score)
        if self._keep:
            use &= np.fromiter((cat in self._keep for cat in cats), bool, m)
        J = np.flatnonzero(use)
        z = lifted.position[J]
        R = lifted.covariance[J]
        dgroup = np.fromiter((self._group_of(cats[j]) for j in J), np.int64, len(J))
        n = self.num_tracks
        assignment = np.full(m, -1, np.int64)
        matched_t = np.zeros(0, np.int64)
        matched_d = np.zeros(0, np.int64)
        d2 = None
        pb = None
        if box_predictor is not None and n:
            pb = np.asarray(box_predictor(self.x[:, 0:2], self.anchor, self.box), np.float64)
        if n and len(J):
            # innovation y = z_j - x_i and its covariance S = P_i + R_j = [[a, b], [b, dd]], for all pairs
            yx = z[None, :, 0] - self.x[:, None, 0]
            yy = z[None, :, 1] - self.x[:, None, 1]
            a = self.P[:, 0, 0][:, None] + R[None, :, 0, 0]
            b = self.P[:, 0, 1][:, None] + R[None, :, 0, 1]
            dd = self.P[:, 1, 1][:, None] + R[None, :, 1, 1]
            with np.errstate(over="ignore", invalid="ignore"):  # far-apart pairs may overflow: gated out below
                det = a * dd - b * b
                d2 = (dd * yx * yx - 2 * b * yx * yy + a * yy * yy) / det
                cost = d2 + np.log(det)
            cost += np.where(self.track_id < 0, c.tentative_penalty, 0.0)[:, None]
            bad = ~np.isfinite(cost) | (d2 > c.gate_chi2) | (self.group[:, None] != dgroup[None, :])
            if pb is not None and c.box_weight > 0:
                from .metrics import iou_matrix

                known = np.isfinite(pb).all(1)
                if known.any():
                    iou = iou_matrix(pb[known], dbox[J])
                    cost[known] += c.box_weight * (1.0 - iou)
                    bad[known] |= iou < c.box_gate
            cost[bad] = _FORBIDDEN
            rows, cols = linear_sum_assignment(cost)
            ok = cost[rows, cols] < _FORBIDDEN
            matched_t, matched_d = rows[ok], cols[ok]
        anc = np.c_[lifted.point if lifted.point is not None else np.full((m, 3), np.nan), lifted.depth,
                    lifted.position]
        scores = np.zeros(n)
        if len(matched_t):
            self._kalman_update(matched_t, z[matched_d], R[matched_d])
            jm = J[matched_d]
            self.box[matched_t] = dbox[jm]
            self.anchor[matched_t] = anc[jm]
            scores[matched_t] = dscore[jm]
            for ti, j in zip(matched_t.tolist(), jm.tolist()):
                v = self.votes[ti]
                v[cats[j]] = v.get(cats[j], 0.0) + dscore[j]
            assignment[jm] = self.uid[matched_t]
        hit = np.zeros(n, bool)
        hit[matched_t] = True
        self.hits += hit
        self.misses = np.where(hit, 0, self.misses + 1)
        hidden = self._hidden(pb, dbox, lifted.depth, use) & ~hit
        self.hidden_misses = np.where(hit, 0, self.hidden_misses + hidden)
        self.score = (1 - c.score_alpha) * self.score + c.score_alpha * scores
        self.score_sum += scores

        # births from unmatched detections that do not duplicate a matched track
        free = np.ones(len(J), bool)
        free[matched_d] = False
        if d2 is not None and len(matched_t) and c.birth_suppression_chi2 > 0:
            free &= ~(d2[matched_t] < c.birth_suppression_chi2).any(axis=0)
        born = np.flatnonzero(free)
        if len(born):
            self._birth(J[born], z[born], R[born], cats, dscore, dbox, anc, t)
            assignment[J[born]] = self.uid[-len(born):]

        hidden = np.r_[hidden, np.zeros(self.num_tracks - n, bool)]          # the newborn are seen
        # confirmation and death
        tentative = self.track_id < 0
        confirm = np.flatnonzero(tentative & ((self.hits >= c.birth_hits) | (self.score_sum >= c.birth_score)))
        self.track_id[confirm] = np.arange(self._next_id, self._next_id + len(confirm))
        self._next_id += len(confirm)
        doomed = (tentative & (self.track_id < 0)
                  & (self.hits + np.maximum(c.birth_window - self.frames, 0) < c.birth_hits)) \
            | (~tentative & ((self.misses - self.hidden_misses >= c.max_misses)
                             | (self.misses >= max(c.occluded_max_misses, c.max_misses))))
        used = np.flatnonzero(assignment >= 0)
        idx = np.searchsorted(self.uid, assignment[used])       # uids are increasing
        conf_det = np.zeros(m, bool)
        hits_det = np.zeros(m, np.int64)
        conf_det[used] = self.track_id[idx] >= 0
        hits_det[used] = self.hits[idx]
        det_of = np.full(self.num_tracks, -1, np.int64)
        det_of[idx] = used
        conf = self.track_id >= 0
        uid_to_id = dict(zip(self.uid[conf].tolist(), self.track_id[conf].tolist()))
        # a coasting track is reported (its predicted box) unless its birth is too recent for a reliable
        # prediction or it is hidden behind a nearer object (its visible part is not where the box says)
        coast_ok = (self.hits >= c.birth_hits) & ~hidden
        report = np.flatnonzero(conf & (self.misses <= c.report_misses) & ~doomed & ((self.misses == 0) | coast_ok))
        tracks = self._report(report, t, det_of[report])
        if doomed.any():
            self._drop(~doomed)
        return FrameTracks(t, tracks, assignment, conf_det, hits_det, uid_to_id)

    def _hidden(self, pb: np.ndarray | None, dbox: np.ndarray, depth: np.ndarray, use: np.ndarray) -> np.ndarray:
        """Per track: its predicted box is covered (``occlusion_cover`` of its area) by a detection of this frame
        at least ``occlusion_margin`` nearer than the track was last seen: it is hidden behind that object, so
        the miss is expected and counts towards ``occluded_max_misses`` instead of ``max_misses``."""
        n = self.num_tracks
        c = self.config
        near = np.flatnonzero(use)
        if pb is None or not len(near) or c.occlusion_cover > 1:
            return np.zeros(n, bool)
        db = dbox[near]
        iw = np.minimum(pb[:, None, 2], db[None, :, 2]) - np.maximum(pb[:, None, 0], db[None, :, 0])
        ih = np.minimum(pb[:, None, 3], db[None, :, 3]) - np.maximum(pb[:, None, 1], db[None, :, 1])
        area = (pb[:, 2] - pb[:, 0]) * (pb[:, 3] - pb[:, 1])
        with np.errstate(invalid="ignore"):
            cover = np.clip(iw, 0, None) * np.clip(ih, 0, None) / area[:, None]
            nearer = depth[near][None, :] < self.anchor[:, 3:4] - c.occlusion_margin
            return ((cover >= c.occlusion_cover) & nearer).any(1)      # NaN (unknown box or depth): not hidden

    def _kalman_update(self, ti: np.ndarray, z: np.ndarray, R: np.ndarray) -> None:
        x, P = self.x[ti], self.P[ti]
        c2 = self.config.robust_chi2
        if c2 > 0:
            # Huber weight on the innovation: a measurement beyond c2 (chi^2) counts as one with a covariance
            # scaled by d2 / c2, so one gross depth error (occluded box, stereo outlier) cannot set the velocity
            yy = z - x[:, 0:2]
            d2 = np.einsum("ki,kij,kj->k", yy, _inv2(P[:, 0:2, 0:2] + R)[0], yy)
            R = R * np.maximum(d2 / c2, 1.0)[:, None, None]
        self.x[ti], self.P[ti], like_cv = _kf_update(x, P, z, R)
        if not self.config.static_model:
            return
        # the stationary filter: H = I on its position
        Ps = self.Ps[ti]
        Sinv, det = _inv2(Ps + R)
        y = z - self.xs[ti]
        K = Ps @ Sinv
        self.xs[ti] += (K @ y[:, :, None])[:, :, 0]
        Ps = Ps - K @ Ps                                                 # (I - K) P: 2x2, optimal gain
        self.Ps[ti] = 0.5 * (Ps + np.swapaxes(Ps, 1, 2))
        with np.errstate(over="ignore", invalid="ignore"):  # overflowing innovations: no evidence, below
            like_st = -0.5 * (np.einsum("ki,kij,kj->k", y, Sinv, y) + np.log(det))
            # P(stationary): prior times likelihood, normalised (odds in logs, so nothing underflows)
            mu = self.mu[ti]
            logit = np.log(mu) - np.log1p(-mu) + like_st - like_cv
        new_mu = np.clip(1.0 / (1.0 + np.exp(-np.clip(logit, -50, 50))), _MU_FLOOR, 1 - _MU_FLOOR)
        self.mu[ti] = np.where(np.isfinite(logit), new_mu, mu)  # a likelihood that cannot be computed moves nothing

    def _birth(self, jb: np.ndarray, z: np.ndarray, R: np.ndarray, cats: list[str], dscore: np.ndarray,
               dbox: np.ndarray, anc: np.ndarray, t: float) -> None:
        k = len(jb)
        x = np.zeros((k, 4))
        x[:, 0:2] = z
        P = np.zeros((k, 4, 4))
        P[:, 0:2, 0:2] = R
        bc = [cats[j] for j in jb.tolist()]
        s0 = np.array([self._speed0(cat) for cat in bc])
        P[:, 2, 2] = P[:, 3, 3] = s0 ** 2
        self.xs = np.concatenate([self.xs, z])
        self.Ps = np.concatenate([self.Ps, R])
        self.mu = np.concatenate([self.mu, np.full(k, self.config.static_prior)])
        self.x = np.concatenate([self.x, x])
        self.P = np.concatenate([self.P, P])
        self.uid = np.concatenate([self.uid, np.arange(self._next_uid, self._next_uid + k)])
        self._next_uid += k
        self.track_id = np.concatenate([self.track_id, np.full(k, -1, np.int64)])
        self.group = np.concatenate([self.group, [self._group_of(cat) for cat in bc]]).astype(np.int64)
        self.q = np.concatenate([self.q, [self._accel(cat) for cat in bc]])
        self.hits = np.concatenate([self.hits, np.ones(k, np.int64)])
        self.misses = np.concatenate([self.misses, np.zeros(k, np.int64)])
        self.hidden_misses = np.concatenate([self.hidden_misses, np.zeros(k, np.int64)])
        self.frames = np.concatenate([self.frames, np.ones(k, np.int64)])
        self.first_t = np.concatenate([self.first_t, np.full(k, t)])
        self.score = np.concatenate([self.score, dscore[jb]])
        self.score_sum = np.concatenate([self.score_sum, dscore[jb]])
        self.box = np.concatenate([self.box, dbox[jb]])
        self.anchor = np.concatenate([self.anchor, anc[jb]])
        self.votes.extend({cat: float(dscore[j])} for cat, j in zip(bc, jb.tolist()))

    def _drop(self, keep: np.ndarray) -> None:
        for name in ("x", "P", "xs", "Ps", "mu", "uid", "track_id", "group", "q", "hits", "misses", "hidden_misses", "frames", "first_t", "score",
                     "score_sum", "box", "anchor"):
            setattr(self, name, getattr(self, name)[keep])
        self.votes = [v for v, k in zip(self.votes, keep) if k]

    def _report(self, idx: np.ndarray, t: float, det: np.ndarray) -> list[Track]:
        if not len(idx):
            return []
        x_out, P_out = self.output_state(idx)
        xs, Ps, boxes = x_out.tolist(), P_out.tolist(), self.box[idx].tolist()
        anch = self.anchor[idx]
        ok = np.isfinite(anch).all(1).tolist()
        anch = anch.tolist()
        ages = (t - self.first_t[idx]).tolist()
        out = []
        for k, i in enumerate(idx.tolist()):
            votes = self.votes[i]
            cat = max(sorted(votes), key=votes.__getitem__)
            x = xs[k]
            out.append(Track(int(self.track_id[i]), cat, tuple(boxes[k]), (x[0], x[1]), (x[2], x[3]), Ps[k], ages[k],
                             int(self.hits[i]), int(self.misses[i]), float(self.score[i]), int(det[k]),
                             tuple(anch[k]) if ok[k] else None))
        return out
