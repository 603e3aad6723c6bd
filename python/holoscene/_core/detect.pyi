"""
Detection kernels (AprilTag via libapriltag).
"""
from __future__ import annotations
import collections.abc
import numpy
import numpy.typing
import typing
__all__: list[str] = ['AprilTagDetector', 'AprilTagDetectorConfig', 'BowClassifier', 'BowConfig', 'HOGConfig', 'HOGPedestrianDetector', 'Letterbox', 'ONNXDetector', 'ONNXDetectorConfig', 'apply_letterbox', 'apriltag_bitmap', 'apriltag_families', 'apriltag_family_size', 'apriltag_quad_cells', 'decode_yolo', 'hog_opencv_detect_multiscale', 'hog_tight_box', 'hog_window_for_box', 'hog_window_geometry', 'make_letterbox', 'yolo_output_info']
class AprilTagDetectorConfig:
    family: str
    refine_edges: bool
    def __init__(self) -> None:
        ...
    @property
    def decode_sharpening(self) -> float:
        ...
    @decode_sharpening.setter
    def decode_sharpening(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def max_hamming(self) -> int:
        ...
    @max_hamming.setter
    def max_hamming(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def nthreads(self) -> int:
        ...
    @nthreads.setter
    def nthreads(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def quad_decimate(self) -> float:
        ...
    @quad_decimate.setter
    def quad_decimate(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def quad_sigma(self) -> float:
        ...
    @quad_sigma.setter
    def quad_sigma(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
class AprilTagDetector:
    def __init__(self, config: AprilTagDetectorConfig) -> None:
        ...
    def detect(self, image: numpy.ndarray) -> list:
        """
        Detect tags in an (H, W) uint8 grey image; list of dicts.
        """
    def detect_with_pose(self, image: numpy.ndarray, tag_size: typing.SupportsFloat | typing.SupportsIndex, fx: typing.SupportsFloat | typing.SupportsIndex, fy: typing.SupportsFloat | typing.SupportsIndex, cx: typing.SupportsFloat | typing.SupportsIndex, cy: typing.SupportsFloat | typing.SupportsIndex) -> list:
        """
        Detect tags and estimate their poses (T_cam_tag, pose_error) for a black-square side tag_size (m).
        """
class Letterbox:
    """
    Geometry of a letterbox (aspect kept, centred, pad 114).
    """
    @property
    def input_size(self) -> int:
        ...
    @property
    def pad_x(self) -> int:
        ...
    @property
    def pad_y(self) -> int:
        ...
    @property
    def resized_height(self) -> int:
        ...
    @property
    def resized_width(self) -> int:
        ...
    @property
    def scale(self) -> float:
        ...
    @property
    def src_height(self) -> int:
        ...
    @property
    def src_width(self) -> int:
        ...
class ONNXDetectorConfig:
    layout: str
    def __init__(self) -> None:
        ...
    def validate(self) -> None:
        ...
    @property
    def conf(self) -> float:
        ...
    @conf.setter
    def conf(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def input_size(self) -> int:
        ...
    @input_size.setter
    def input_size(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def iou(self) -> float:
        ...
    @iou.setter
    def iou(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
class ONNXDetector:
    def __init__(self, model_path: str, config: ONNXDetectorConfig) -> None:
        ...
    def detect(self, image: numpy.ndarray) -> list:
        """
        Detect in an (H, W, 3) RGB or (H, W) grey uint8 image: list of (class_id, score, box).
        """
    def forward(self, image: numpy.ndarray) -> tuple[numpy.typing.NDArray[numpy.float32], Letterbox]:
        """
        (raw output, letterbox) of one forward pass.
        """
    @property
    def layout(self) -> str:
        ...
    @property
    def model_path(self) -> str:
        ...
    @property
    def num_candidates(self) -> int:
        ...
    @property
    def num_classes(self) -> int:
        ...
class HOGConfig:
    def __init__(self) -> None:
        ...
    def validate(self) -> None:
        """
        Raise ValueError naming the first field out of its range.
        """
    @property
    def border(self) -> int:
        ...
    @border.setter
    def border(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def calibration_offset(self) -> float:
        ...
    @calibration_offset.setter
    def calibration_offset(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def calibration_slope(self) -> float:
        ...
    @calibration_slope.setter
    def calibration_slope(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def hit_threshold(self) -> float:
        ...
    @hit_threshold.setter
    def hit_threshold(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def max_height(self) -> float:
        ...
    @max_height.setter
    def max_height(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def min_height(self) -> float:
        ...
    @min_height.setter
    def min_height(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def nms_iou(self) -> float:
        ...
    @nms_iou.setter
    def nms_iou(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def scale_step(self) -> float:
        ...
    @scale_step.setter
    def scale_step(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def stride(self) -> int:
        ...
    @stride.setter
    def stride(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def upscale(self) -> float:
        ...
    @upscale.setter
    def upscale(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
class HOGPedestrianDetector:
    def __init__(self, config: HOGConfig) -> None:
        ...
    def detect(self, image: numpy.ndarray) -> dict:
        """
        Full-image multi-scale search; dict of boxes (N, 4), windows (N, 4), svm_scores (N,), scores (N,).
        """
    def detect_windows(self, image: numpy.ndarray, boxes: numpy.ndarray) -> dict:
        """
        Score candidate boxes, then the hit threshold and NMS.
        """
    def score_windows(self, image: numpy.ndarray, boxes: numpy.ndarray) -> dict:
        """
        Score every candidate box (input order, no threshold, no NMS).
        """
class BowConfig:
    """
    Parameters of BowClassifier (see bow_classifier.hpp).
    """
    descriptor: str
    svm_auto: bool
    svm_kernel: str
    def __init__(self) -> None:
        ...
    def validate(self) -> None:
        """
        Raise ValueError naming the first out-of-range field.
        """
    @property
    def crop_size(self) -> int:
        ...
    @crop_size.setter
    def crop_size(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def grid_step(self) -> int:
        ...
    @grid_step.setter
    def grid_step(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def kmeans_attempts(self) -> int:
        ...
    @kmeans_attempts.setter
    def kmeans_attempts(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def kmeans_iterations(self) -> int:
        ...
    @kmeans_iterations.setter
    def kmeans_iterations(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def max_kmeans_descriptors(self) -> int:
        ...
    @max_kmeans_descriptors.setter
    def max_kmeans_descriptors(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def patch_size(self) -> int:
        ...
    @patch_size.setter
    def patch_size(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def pyramid_levels(self) -> int:
        ...
    @pyramid_levels.setter
    def pyramid_levels(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def score_scale(self) -> float:
        ...
    @score_scale.setter
    def score_scale(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def seed(self) -> int:
        ...
    @seed.setter
    def seed(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def svm_c(self) -> float:
        ...
    @svm_c.setter
    def svm_c(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def svm_gamma(self) -> float:
        ...
    @svm_gamma.setter
    def svm_gamma(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def vocabulary_size(self) -> int:
        ...
    @vocabulary_size.setter
    def vocabulary_size(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
class BowClassifier:
    """
    Bag-of-visual-words crop classifier: dense SIFT/ORB, k-means vocabulary, SVM.
    """
    @staticmethod
    def load(path: str) -> BowClassifier:
        """
        Load a model file (OSError if unreadable, ValueError if not a BoW model).
        """
    @staticmethod
    def train(crops: collections.abc.Sequence, labels: numpy.ndarray, config: BowConfig) -> BowClassifier:
        """
        Train on uint8 crops (grey or RGB) with int32 labels 0/1 (releases the GIL).
        """
    def decision(self, crops: collections.abc.Sequence) -> numpy.typing.NDArray[numpy.float64]:
        """
        (N,) signed SVM decision values, > 0 = positive (releases the GIL).
        """
    def histograms(self, crops: collections.abc.Sequence) -> numpy.typing.NDArray[numpy.float32]:
        """
        (N, feature_size) float32 normalised word histograms (releases the GIL).
        """
    def save(self, path: str) -> None:
        """
        Write the model (vocabulary + SVM + config) to one FileStorage YAML file.
        """
    def score(self, crops: collections.abc.Sequence) -> numpy.typing.NDArray[numpy.float64]:
        """
        (N,) sigmoid(score_scale * decision) in (0, 1) (releases the GIL).
        """
    def score_boxes(self, image: numpy.ndarray, boxes: numpy.ndarray) -> numpy.typing.NDArray[numpy.float64]:
        """
        (N,) scores of (N, 4) float64 boxes [x0, y0, x1, y1] of one uint8 image (releases the GIL).
        """
    @property
    def config(self) -> BowConfig:
        ...
    @property
    def feature_size(self) -> int:
        ...
    @property
    def support_vector_count(self) -> int:
        ...
    @property
    def vocabulary(self) -> numpy.typing.NDArray[numpy.float32]:
        """
        (K, D) float32 visual words
        """
    @property
    def vocabulary_size(self) -> int:
        ...
def apply_letterbox(image: numpy.ndarray, letterbox: Letterbox) -> numpy.typing.NDArray[numpy.uint8]:
    """
    The letterboxed (S, S, 3) uint8 image.
    """
def apriltag_bitmap(family: str, tag_id: typing.SupportsInt | typing.SupportsIndex) -> numpy.typing.NDArray[numpy.uint8]:
    """
    Tag bitmap (S, S) uint8, one pixel per cell, including the white border (0 black, 255 white).
    """
def apriltag_families() -> list[str]:
    """
    Names of the AprilTag families libapriltag provides.
    """
def apriltag_family_size(family: str) -> int:
    """
    Number of codes of a family.
    """
def apriltag_quad_cells(family: str) -> tuple[int, int]:
    """
    (first, last + 1) bitmap cell of the quad the detector finds (its side is the pose's tag_size).
    """
def decode_yolo(output: numpy.ndarray, letterbox: Letterbox, conf: typing.SupportsFloat | typing.SupportsIndex, iou: typing.SupportsFloat | typing.SupportsIndex, layout: str) -> list:
    """
    Decode a raw (1, A, B) float32 detector output: list of (class_id, score, (x0, y0, x1, y1)).
    """
def hog_opencv_detect_multiscale(image: numpy.ndarray, upscale: typing.SupportsFloat | typing.SupportsIndex = 1.0, hit_threshold: typing.SupportsFloat | typing.SupportsIndex = 0.0) -> dict:
    """
    Reference: OpenCV's detectMultiScale (default people SVM, grouped windows) on the upscaled image.
    """
def hog_tight_box(windows: numpy.ndarray) -> numpy.typing.NDArray[numpy.float64]:
    """
    Tight person boxes (N, 4) of detection windows (N, 4).
    """
def hog_window_for_box(boxes: numpy.ndarray) -> numpy.typing.NDArray[numpy.float64]:
    """
    Detection windows (N, 4) whose tight boxes have the heights and centres of boxes (N, 4).
    """
def hog_window_geometry() -> dict:
    """
    Where the person sits in the 64x128 window of the default people model (fractions of the window).
    """
def make_letterbox(src_width: typing.SupportsInt | typing.SupportsIndex, src_height: typing.SupportsInt | typing.SupportsIndex, input_size: typing.SupportsInt | typing.SupportsIndex) -> Letterbox:
    """
    Letterbox of a src_width x src_height image into an input_size square.
    """
def yolo_output_info(output: numpy.ndarray, layout: str) -> tuple[str, int, int]:
    """
    (layout, num_candidates, num_classes) of a detector output.
    """
