"""Detection (level 1): AprilTag fiducials (libapriltag). Learned/simulated object detectors produce the
DESIGN's per-frame detection JSON (category, score, box [x0, y0, x1, y1])."""
from .apriltag import (
    AprilTagDetection,
    AprilTagDetector,
    AprilTagDetectorConfig,
    apriltag_bitmap,
    apriltag_families,
    apriltag_family_size,
    tag_black_border_cells,
)

__all__ = [
    "AprilTagDetection",
    "AprilTagDetector",
    "AprilTagDetectorConfig",
    "apriltag_bitmap",
    "apriltag_families",
    "apriltag_family_size",
    "tag_black_border_cells",
]
