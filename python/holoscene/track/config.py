"""Configuration of the multi-object tracker (:class:`TrackerConfig`) and of the lifting of image detections
to the ground plane (:class:`LiftConfig`)."""
from __future__ import annotations

from dataclasses import dataclass, field

from ..config import Config, ConfigError, option

__all__ = ["TrackerConfig", "LiftConfig", "DEFAULT_CENTRE_OFFSET", "DEFAULT_CLASS_GROUPS", "DEFAULT_ACCEL_NOISE", "DEFAULT_INIT_SPEED"]

#: Classes a detector confuses are tracked together (a car seen once as a van keeps its track).
DEFAULT_CLASS_GROUPS: dict[str, str] = {"car": "vehicle", "van": "vehicle", "truck": "vehicle", "bus": "vehicle",
                                        "pedestrian": "person", "cyclist": "person"}
#: Per-class white-noise acceleration (m/s^2, one axis): how fast a class can change its velocity. Cars and vans
#: also turn with the road: a car at 8 m/s on a gentle curve (0.1 rad/s) accelerates 0.8 m/s^2 sideways, and
#: with 1.5 the constant-velocity filter lagged the turning velocity by ~0.3 m/s (docs/tracking.md).
DEFAULT_ACCEL_NOISE: dict[str, float] = {"pedestrian": 0.8, "cyclist": 1.5, "car": 2.0, "van": 2.0,
                                         "truck": 1.0, "bus": 1.0}
#: Per-class prior std of the speed of a new track (m/s, one axis).
DEFAULT_INIT_SPEED: dict[str, float] = {"pedestrian": 1.5, "cyclist": 4.0, "car": 8.0, "van": 8.0,
                                        "truck": 8.0, "bus": 8.0}


#: Per class, how far (m) behind the visible surface the object's centre lies, on average over viewing angles
#: (between half the width and half the length of the simulator's and KITTI's typical sizes).
DEFAULT_CENTRE_OFFSET: dict[str, float] = {"car": 1.2, "van": 1.4, "truck": 1.8, "bus": 2.0, "pedestrian": 0.2,
                                           "cyclist": 0.4}


@dataclass
class LiftConfig(Config):
    """How a 2D box becomes a ground-plane position with a covariance (:mod:`holoscene.track.lift`).

    The depth comes from the disparity inside the box (a high quantile of the central columns, so the object in
    front wins over the background seen around it) and from the ray through the box's bottom centre meeting the
    ground plane; the two are fused by inverse variance when they agree, and the disparity wins when they do not
    (a box whose bottom is hidden or cut by the image edge touches no ground). The tracked position is the
    object's centre: the visible surface's foot point pushed ``centre_offset`` of its class along the viewing
    direction (with half that offset as extra std along it, as the true offset depends on the viewing angle)."""

    disparity_std: float = option(0.25, gt=0, doc="std of the box's disparity (px; SGM's box medians on the "
                                                  "simulator's streets: robust std 0.09-0.24 px, see docs/tracking.md)")
    pixel_std: float = option(3.0, gt=0, doc="std of the box's bottom centre (px), for lateral and ground depth")
    disparity_quantile: float = option(0.7, ge=0, le=1, doc="quantile of the box's disparities used as its depth")
    min_disparity_pixels: int = option(6, ge=1, doc="valid disparities a box needs for a disparity depth")
    min_disparity: float = option(1.0, gt=0, doc="disparities below this (px) are too far to use")
    use_ground: bool = option(True, doc="also use the box bottom on the ground plane")
    edge_margin: float = option(2.0, ge=0, doc="a box bottom this close to the image's lower edge touches no ground")
    occlusion_strip: float = option(0.15, ge=0, le=1,
                                    doc="rows just below the box (share of its height, at least 2; 0: no check) "
                                        "whose disparity, clearly above the road's there, marks its bottom as "
                                        "hidden by something in front (the ground cue is then not used)")
    nearer_margin: float = option(2.0, ge=0, doc="another detection overlapping a box, with its bottom edge this "
                                                 "much lower (px), stands in front of it: its pixels are not the "
                                                 "box's disparity, and a box bottom inside it touches no ground "
                                                 "(0: no such check)")
    agreement_sigma: float = option(3.0, gt=0, doc="depths that differ by more sigmas than this are not fused")
    max_depth: float = option(80.0, gt=0, doc="detections farther than this (m) are not tracked")
    centre_offset: dict[str, float] = field(default_factory=lambda: dict(DEFAULT_CENTRE_OFFSET))
    default_centre_offset: float = option(0.5, ge=0, doc="centre offset (m) of classes not in centre_offset")


@dataclass
class TrackerConfig(Config):
    """Kalman filter per track (constant velocity in the world ground plane), Mahalanobis gate + Hungarian
    assignment, birth after ``birth_hits`` of ``birth_window`` frames, death after ``max_misses`` misses."""

    gate_chi2: float = option(13.8, gt=0, doc="Mahalanobis gate (chi^2, 2 dof; 13.8 = 99.9 %)")
    robust_chi2: float = option(5.99, ge=0, doc="innovations beyond this (chi^2, 2 dof) are down-weighted "
                                              "(Huber: the measurement covariance scaled by d2 / robust_chi2; 5.99 = 95 %; 0: off)")
    birth_hits: int = option(3, ge=1, doc="M: hits a new track needs to be confirmed ...")
    birth_window: int = option(4, ge=1, doc="N: ... within its first N frames")
    birth_score: float = option(1.2, gt=0, doc="... or once the scores of its detections add up to this "
                                               "(score-weighted birth: two confident detections suffice, so a "
                                               "real object is not missed for M frames; <= 1: one detection "
                                               "this confident confirms at once; > M: off)")
    max_misses: int = option(6, ge=1, doc="K: a confirmed track is deleted after K frames without a detection")
    occluded_max_misses: int = option(15, ge=1, doc="a confirmed track hidden behind a nearer detection (its "
                                                   "predicted box covered by it) is kept up to this many misses: "
                                                   "those misses do not count towards max_misses")
    occlusion_cover: float = option(0.5, gt=0, doc="share of a track's predicted box a nearer detection must "
                                                 "cover to hide it (> 1: off)")
    occlusion_margin: float = option(1.0, ge=0, doc="how much nearer (m of depth) than the track's last "
                                                  "measurement that detection must be")
    min_score: float = option(0.0, ge=0, le=1, doc="detections scoring less are ignored")
    score_alpha: float = option(0.3, gt=0, le=1, doc="weight of the new frame in the track score (misses count 0)")
    tentative_penalty: float = option(2.0, ge=0, doc="cost added to pairs with a tentative track (confirmed first)")
    birth_suppression_chi2: float = option(4.0, ge=0,
                                           doc="no new track from a detection this close (chi^2) to a matched one")
    box_weight: float = option(4.0, ge=0, doc="weight of 1 - IoU of the predicted and detected boxes in the cost "
                                              "(when a box predictor is given)")
    box_gate: float = option(0.1, ge=0, le=1, doc="pairs whose predicted and detected boxes overlap less are "
                                                  "forbidden (when a box predictor is given)")
    report_misses: int = option(1, ge=0, doc="also report confirmed tracks coasting up to this many frames "
                                            "(with the box their prediction projects to, in the street pipeline)")
    static_model: bool = option(True, doc="a stationary filter beside each track's constant-velocity one (IMM, mixed "
                                          "one way): the reported velocity is their mixture, so a parked car or a "
                                          "standing person reports ~0 instead of its depth noise turned into speed; "
                                          "association is unchanged")
    static_prior: float = option(0.5, gt=0, lt=1, doc="probability that a new track is stationary")
    static_switch_rate: float = option(0.05, gt=0, doc="rate (1/s) at which a track switches between moving and "
                                                      "stationary (mean 1 / rate s in one mode)")
    static_drift: float = option(0.3, ge=0, doc="a stationary track's position random walk (m per sqrt(s)): "
                                               "the visible surface of a parked car slides as the view changes")
    default_accel_noise: float = option(1.5, gt=0, doc="acceleration noise of classes not in accel_noise")
    default_init_speed: float = option(5.0, gt=0, doc="initial speed std of classes not in init_speed")
    accel_noise: dict[str, float] = field(default_factory=lambda: dict(DEFAULT_ACCEL_NOISE))
    init_speed: dict[str, float] = field(default_factory=lambda: dict(DEFAULT_INIT_SPEED))
    class_groups: dict[str, str] = field(default_factory=lambda: dict(DEFAULT_CLASS_GROUPS))
    categories: list[str] = option(default_factory=lambda: ["car", "van", "truck", "pedestrian"],
                                   doc="classes tracked (empty: all)")

    def check(self) -> None:
        if self.birth_hits > self.birth_window:
            raise ConfigError("birth_hits", f"must be <= birth_window ({self.birth_window}), got {self.birth_hits}")
        for name, table in (("accel_noise", self.accel_noise), ("init_speed", self.init_speed)):
            for k, v in table.items():
                if not v > 0:
                    raise ConfigError(f"{name}.{k}", f"must be > 0, got {v}")
