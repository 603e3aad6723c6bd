"""Detection (level 1): one :class:`Detection` type and its per-frame JSON for every detector; AprilTag
fiducials (libapriltag); vehicle verification by a bag-of-visual-words classifier (:mod:`.vehicle`)."""
from .detection import Detection, detections_from_json, detections_to_json, read_detections, write_detections
from .apriltag import (
    AprilTagDetection,
    AprilTagDetector,
    AprilTagDetectorConfig,
    apriltag_bitmap,
    apriltag_families,
    apriltag_family_size,
    tag_quad_cells,
)
from .vehicle import VehicleClassifier, VehicleClassifierConfig, vehicle_crops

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
    "tag_quad_cells",
    "VehicleClassifier",
    "VehicleClassifierConfig",
    "vehicle_crops",
]
