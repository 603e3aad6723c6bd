"""
Detection kernels (AprilTag via libapriltag).
"""
from __future__ import annotations
import numpy
import numpy.typing
import typing
__all__: list[str] = ['AprilTagDetector', 'AprilTagDetectorConfig', 'apriltag_bitmap', 'apriltag_families', 'apriltag_family_size', 'apriltag_quad_cells']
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
