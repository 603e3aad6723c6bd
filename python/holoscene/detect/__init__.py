"""Detection (level 1): one :class:`Detection` type and its per-frame JSON for every detector; stixels and
obstacle hypotheses from disparity + ground; pedestrians with OpenCV's HOG people detector (C++ core), in the stereo mode
searched around the hypotheses and re-scored by their geometry (:mod:`.pedestrians`);
vehicle verification by a bag-of-visual-words classifier (:mod:`.vehicle`); AprilTag fiducials
(libapriltag); YOLOv5/YOLOv8 ONNX models through OpenCV DNN."""
from .detection import Detection, detections_from_json, detections_to_json, read_detections, write_detections
from .stixels import (
    HYPOTHESIS_SIZES,
    Obstacle,
    ObstacleConfig,
    ObstacleList,
    StixelConfig,
    Stixels,
    obstacles,
    stixels,
)
from .apriltag import (
    AprilTagDetection,
    AprilTagDetector,
    AprilTagDetectorConfig,
    apriltag_bitmap,
    apriltag_families,
    apriltag_family_size,
    tag_quad_cells,
)
from .onnx import ONNXDetector, ONNXDetectorConfig, decode_yolo, letterbox, read_class_names
from .hog import HOGConfig, HOGPedestrianDetector, HOGResult, hog_tight_box, hog_window_for_box, hog_window_geometry
from .pedestrians import PedestrianGeometryConfig, StereoPedestrianConfig, detect_pedestrians_stereo
from .vehicle import VehicleClassifier, VehicleClassifierConfig, vehicle_crops
from .regions import REGION_CLASSES, RegionDetector

__all__ = [
    "Detection",
    "read_detections",
    "write_detections",
    "detections_to_json",
    "detections_from_json",
    "StixelConfig",
    "Stixels",
    "stixels",
    "ObstacleConfig",
    "Obstacle",
    "ObstacleList",
    "obstacles",
    "HYPOTHESIS_SIZES",
    "AprilTagDetection",
    "AprilTagDetector",
    "AprilTagDetectorConfig",
    "apriltag_bitmap",
    "apriltag_families",
    "apriltag_family_size",
    "tag_quad_cells",
    "ONNXDetector",
    "ONNXDetectorConfig",
    "decode_yolo",
    "letterbox",
    "read_class_names",
    "HOGConfig",
    "HOGPedestrianDetector",
    "HOGResult",
    "hog_window_geometry",
    "hog_tight_box",
    "hog_window_for_box",
    "StereoPedestrianConfig",
    "PedestrianGeometryConfig",
    "detect_pedestrians_stereo",
    "VehicleClassifier",
    "VehicleClassifierConfig",
    "vehicle_crops",
    "RegionDetector",
    "REGION_CLASSES",
]
