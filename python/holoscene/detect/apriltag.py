"""AprilTag fiducials through Debian's libapriltag (C++ core, ``holoscene._core.detect``).

``apriltag_bitmap`` returns the real family bitmap of a tag (one pixel per cell, white border included);
``AprilTagDetector`` wraps ``apriltag_detector_detect`` and returns typed detections.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from .. import _core
from ..config import Config, fill_core, option
from .apriltag_depth import depth_assisted_pose, fit_tag_plane
from .apriltag_refine import pose_candidates, refine_tag
from .detection import Detection

__all__ = [
    "AprilTagDetection",
    "AprilTagDetectorConfig",
    "AprilTagDetector",
    "apriltag_bitmap",
    "apriltag_families",
    "apriltag_family_size",
    "tag_quad_cells",
]


def apriltag_families() -> list[str]:
    """Names of the families libapriltag provides (``tag36h11``, ``tag25h9``, ``tag16h5``, ...)."""
    return list(_core.detect.apriltag_families())


def apriltag_family_size(family: str = "tag36h11") -> int:
    """Number of codes (valid ids) of ``family``."""
    return int(_core.detect.apriltag_family_size(str(family)))


def apriltag_bitmap(family: str = "tag36h11", tag_id: int = 0) -> np.ndarray:
    """Bitmap of ``tag_id`` of ``family`` as an (S, S) uint8 image, one pixel per bit cell, 0 = black,
    255 = white, including the one-cell white border (tag36h11: S = 10; the black square spans cells 1..8).
    Row 0 is the top of the tag as printed. Raises ValueError for an unknown family or id."""
    if isinstance(tag_id, bool) or not isinstance(tag_id, (int, np.integer)):
        raise ValueError(f"tag_id must be an int, got {type(tag_id).__name__}")
    return np.asarray(_core.detect.apriltag_bitmap(str(family), int(tag_id)))


def tag_quad_cells(family: str = "tag36h11") -> tuple[int, int]:
    """(first, last + 1) cell index, in :func:`apriltag_bitmap`, of the quad the detector finds: its corners
    are a detection's ``corners`` and its side is the ``tag_size`` of the pose (tag36h11: the black square,
    (1, 9); tagStandard41h12: (2, 7), inside the outer data ring). Raises ValueError for an unknown family."""
    first, last = _core.detect.apriltag_quad_cells(str(family))
    return int(first), int(last)


@dataclass
class AprilTagDetection:
    """One detected tag. ``corners`` (4, 2) are pixel (x, y) of the ideal tag corners (-1, 1), (1, 1),
    (1, -1), (-1, -1) (for an upright tag: bottom-left, bottom-right, top-right, top-left)."""

    family: str
    id: int
    hamming: int
    decision_margin: float
    center: np.ndarray
    corners: np.ndarray
    homography: np.ndarray = field(repr=False)
    T_cam_tag: np.ndarray | None = None   # tag pose (x right, y down, z into the tag) when a size/K was given
    pose_error: float | None = None       # libapriltag's object-space error (without subpixel)
    reprojection_px: float | None = None  # RMS reprojection error of the grid corners (with subpixel)
    pose_source: str | None = None        # "monocular" or "depth" (depth-assisted, detect(..., depth=))
    T_cam_tag_mono: np.ndarray | None = None  # the monocular pose, kept beside a depth-assisted T_cam_tag

    def to_detection(self, category: str = "apriltag") -> Detection:
        """As the common :class:`~holoscene.detect.Detection`: the corners' bounding box, ``tag_id``,
        ``T_camera_tag`` when the pose was estimated, source "apriltag", and a score from libapriltag's decision
        margin m (the mean contrast of the decoded bits): m / (m + 25), 0.5 at 25 and 0.8 at 100."""
        lo, hi = self.corners.min(axis=0), self.corners.max(axis=0)
        m = max(float(self.decision_margin), 0.0)
        return Detection(category, m / (m + 25.0), (lo[0], lo[1], hi[0], hi[1]), source="apriltag",
                         tag_id=self.id, T_camera_tag=self.T_cam_tag)

    def to_dict(self) -> dict:
        """JSON-friendly dict (lists instead of arrays)."""
        d = asdict(self)
        for k in ("center", "corners", "homography", "T_cam_tag", "T_cam_tag_mono"):
            if d[k] is not None:
                d[k] = np.asarray(d[k]).tolist()
        return d


@dataclass
class AprilTagDetectorConfig(Config):
    """Parameters of libapriltag's detector (the C++ core checks their ranges when the detector is built)."""

    family: str = "tag36h11"
    max_hamming: int = option(1, doc="bit errors the decoder may correct (0..2)")
    nthreads: int = option(1, doc="libapriltag worker threads")
    quad_decimate: float = option(1.0, doc="quad detection on a decimated image (>= 1)")
    quad_sigma: float = option(0.0, doc="Gaussian blur in pixels before segmentation")
    refine_edges: bool = True
    decode_sharpening: float = 0.25
    subpixel: bool = option(True, doc="align the tag's bitmap to the image (OpenCV ECC) for the corners, and "
                                      "take the pose from IPPE + LM on all grid corners (detect.apriltag_refine)")


class AprilTagDetector:
    """AprilTag detector (libapriltag). ``AprilTagDetector("tag36h11")`` or with keyword parameters of
    :class:`AprilTagDetectorConfig`; ``detect(grey)`` takes an (H, W) uint8 C-contiguous image (an (H, W, 3)
    RGB image is converted to grey first) and releases the GIL while detecting."""

    def __init__(self, family: str = "tag36h11", config: AprilTagDetectorConfig | None = None, **kwargs) -> None:
        if config is None:
            config = AprilTagDetectorConfig(family=family, **kwargs)
        elif kwargs:
            raise ValueError("pass either config or keyword parameters, not both")
        if not isinstance(config, AprilTagDetectorConfig):
            raise ValueError(f"config must be an AprilTagDetectorConfig, got {type(config).__name__}")
        self.config = config.validate()
        c = fill_core(_core.detect.AprilTagDetectorConfig(),
                      ((k, v) for k, v in config.to_dict().items() if k != "subpixel"))
        self._det = _core.detect.AprilTagDetector(c)

    def detect(self, image: np.ndarray, tag_size: float | None = None,
               K: np.ndarray | None = None, depth: np.ndarray | None = None) -> list[AprilTagDetection]:
        """Detect tags; raises ValueError unless ``image`` is uint8 (H, W) (or (H, W, 3) RGB), C-contiguous.

        With ``tag_size`` (side of the detected quad in metres, see :func:`tag_quad_cells`; tag36h11: the black
        square, 8/10 of the printed bitmap) and ``K``
        (3x3 intrinsics), each detection also carries ``T_cam_tag`` (camera frame as OpenCV, tag frame x right,
        y down, z into the tag): with ``subpixel`` (default) from :func:`~holoscene.detect.apriltag_refine.
        refine_tag` with ``reprojection_px``, else libapriltag's estimate_tag_pose with ``pose_error``.
        Pixel coordinates put pixel centres at integers (OpenCV's convention, as ``K``).

        ``depth`` (optional, needs ``tag_size`` and ``K``): an (H, W) float depth image in metres registered to
        ``image`` (NaN or <= 0 = no measurement). A tag with enough depth pixels inside its quad then gets the
        depth-assisted pose (:mod:`~holoscene.detect.apriltag_depth`: the plane picks IPPE's solution, fixes
        the range, and corrects the tilt where its normal is precise) as ``T_cam_tag`` with ``pose_source`` "depth", the monocular one in ``T_cam_tag_mono``;
        the others keep the monocular pose ("monocular"). A depth-assisted translation comes from depth, so it
        does not scale with ``tag_size`` (its rotation never does): a wrong or unknown size (pass any) only
        affects ``T_cam_tag_mono``."""
        if (tag_size is None) != (K is None):
            raise ValueError("pose estimation needs both tag_size and K (or neither)")
        if depth is not None:
            depth = self._check_depth(depth, image, tag_size)
        if not isinstance(image, np.ndarray):
            raise ValueError(f"image must be a numpy array, got {type(image).__name__}")
        if image.ndim == 3 and image.shape[2] == 3 and image.dtype == np.uint8:
            w = np.array([0.299, 0.587, 0.114])
            image = np.ascontiguousarray(np.clip(image @ w + 0.5, 0, 255).astype(np.uint8))
        if tag_size is None:
            raw = self._det.detect(image)
        else:
            K = np.asarray(K, dtype=np.float64)
            if K.shape != (3, 3) or not np.all(np.isfinite(K)):
                raise ValueError(f"K must be a finite (3, 3) matrix, got shape {K.shape}")
            raw = self._det.detect_with_pose(image, float(tag_size), K[0, 0], K[1, 1], K[0, 2], K[1, 2])
        out = []
        for d in raw:
            det = AprilTagDetection(family=d["family"], id=int(d["id"]), hamming=int(d["hamming"]),
                                    decision_margin=float(d["decision_margin"]),
                                    center=np.asarray(d["center"]), corners=np.asarray(d["corners"]),
                                    homography=np.asarray(d["homography"]),
                                    T_cam_tag=np.asarray(d["T_cam_tag"]) if "T_cam_tag" in d else None,
                                    pose_error=float(d["pose_error"]) if "pose_error" in d else None)
            if self.config.subpixel:
                self._refine(image, det, tag_size, K)
            if det.T_cam_tag is not None:
                det.pose_source = "monocular"
                if depth is not None:
                    self._depth_pose(det, depth, tag_size, K)
            out.append(det)
        return out

    @staticmethod
    def _check_depth(depth, image: np.ndarray, tag_size) -> np.ndarray:
        if tag_size is None:
            raise ValueError("depth needs tag_size and K (the depth-assisted pose)")
        if not isinstance(depth, np.ndarray) or depth.ndim != 2 or depth.dtype.kind != "f":
            raise ValueError("depth must be an (H, W) float array in metres, got "
                             f"{getattr(depth, 'shape', type(depth).__name__)} {getattr(depth, 'dtype', '')}")
        if depth.shape != image.shape[:2]:
            raise ValueError(f"depth must have the image's shape {image.shape[:2]}, got {depth.shape}")
        return depth

    @staticmethod
    def _depth_pose(det: AprilTagDetection, depth: np.ndarray, tag_size: float, K: np.ndarray) -> None:
        plane = fit_tag_plane(depth, K, det.corners)
        if plane is None:
            return
        cands = pose_candidates(det.homography, tag_quad_cells(det.family), tag_size, K)
        if not cands:
            return
        det.T_cam_tag_mono = det.T_cam_tag
        det.T_cam_tag, _ = depth_assisted_pose(cands, plane, det.homography, K, tag_size)
        det.pose_source = "depth"

    @staticmethod
    def _refine(image: np.ndarray, det: AprilTagDetection, tag_size, K) -> None:
        r = refine_tag(image, apriltag_bitmap(det.family, det.id), tag_quad_cells(det.family), det.homography,
                       tag_size, K)
        det.homography, det.corners = r.homography, r.corners
        c = r.homography @ np.array([0.0, 0.0, 1.0])
        det.center = c[:2] / c[2]
        if r.T_cam_tag is not None:
            det.T_cam_tag, det.reprojection_px, det.pose_error = r.T_cam_tag, r.reprojection_px, None
