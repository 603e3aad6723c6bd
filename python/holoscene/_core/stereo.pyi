"""
Level-0 stereo kernels (Semi-Global Matching).
"""
from __future__ import annotations
import numpy
import numpy.typing
import typing
__all__: list[str] = ['SGM', 'SGMParams', 'sgm_compute']
class SGMParams:
    """
    Parameters of Semi-Global Matching (see holoscene/stereo/sgm.hpp).
    """
    fill: bool
    subpixel: bool
    @staticmethod
    def fields() -> list[tuple[str, typing.Any]]:
        """
        The C++ fields in declaration order as (name, default) pairs (the Python SGMConfig is checked against it).
        """
    def __init__(self) -> None:
        ...
    def validate(self, width: typing.SupportsInt | typing.SupportsIndex = 0) -> None:
        """
        Raise ValueError if a parameter is out of range (width <= 0 skips the image-size checks).
        """
    @property
    def census_height(self) -> int:
        ...
    @census_height.setter
    def census_height(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def census_width(self) -> int:
        ...
    @census_width.setter
    def census_width(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def lr_max_diff(self) -> int:
        ...
    @lr_max_diff.setter
    def lr_max_diff(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def max_disparity(self) -> int:
        ...
    @max_disparity.setter
    def max_disparity(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def median(self) -> int:
        ...
    @median.setter
    def median(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def min_disparity(self) -> int:
        ...
    @min_disparity.setter
    def min_disparity(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def p1(self) -> int:
        ...
    @p1.setter
    def p1(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def p2(self) -> int:
        ...
    @p2.setter
    def p2(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def p2_gamma(self) -> float:
        ...
    @p2_gamma.setter
    def p2_gamma(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def paths(self) -> int:
        ...
    @paths.setter
    def paths(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def speckle_range(self) -> float:
        ...
    @speckle_range.setter
    def speckle_range(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def speckle_size(self) -> int:
        ...
    @speckle_size.setter
    def speckle_size(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def uniqueness(self) -> int:
        ...
    @uniqueness.setter
    def uniqueness(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
class SGM:
    """
    Semi-Global Matching matcher (keeps its buffers between calls).
    """
    def __init__(self, params: SGMParams) -> None:
        ...
    def compute(self, left: numpy.ndarray, right: numpy.ndarray) -> numpy.typing.NDArray[numpy.float32]:
        """
        Disparity (float32 (H, W), NaN = invalid) of left against right, (H, W) or (H, W, 3) uint8 images.
        """
    @property
    def params(self) -> SGMParams:
        ...
def sgm_compute(left: numpy.ndarray, right: numpy.ndarray, params: SGMParams) -> numpy.typing.NDArray[numpy.float32]:
    """
    Disparity (float32 (H, W), NaN = invalid) of left against right, (H, W) or (H, W, 3) uint8 images.
    """
