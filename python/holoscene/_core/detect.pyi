"""
Detection kernels (AprilTag via libapriltag).
"""
from __future__ import annotations
import collections.abc
import numpy
import numpy.typing
import typing
__all__: list[str] = ['AprilTagDetector', 'AprilTagDetectorConfig', 'BowClassifier', 'BowConfig', 'apriltag_bitmap', 'apriltag_families', 'apriltag_family_size', 'apriltag_quad_cells']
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
