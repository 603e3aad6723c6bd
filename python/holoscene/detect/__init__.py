"""Detection (level 1): one :class:`Detection` type and its per-frame JSON for every detector; AprilTag
fiducials (libapriltag); pedestrians with OpenCV's HOG people detector (C++ core)."""
from .detection import Detection, detections_from_json, detections_to_json, read_detections, write_detections
from .apriltag import (
    AprilTagDetection,
    AprilTagDetector,
    AprilTagDetectorConfig,
    apriltag_bitmap,
    apriltag_families,
    apriltag_family_size,
    tag_black_border_cells,
)
from .hog import HOGConfig, HOGPedestrianDetector, HOGResult, hog_tight_box, hog_window_for_box, hog_window_geometry

__all__ = [
    "Detection",
    "read_detections",
    "write_detections",
    "detections_to_json",
    "detections_from_json",
    "AprilTagDetection",
    "AprilTagDetector",
    "AprilTagDetectorConfig",
    "apriltag_bitmap",
    "apriltag_families",
    "apriltag_family_size",
    "tag_black_border_cells",
    "HOGConfig",
    "HOGPedestrianDetector",
    "HOGResult",
    "hog_window_geometry",
    "hog_tight_box",
    "hog_window_for_box",
]
