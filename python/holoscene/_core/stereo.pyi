"""
Level-0 stereo kernels (Semi-Global Matching).
"""
from __future__ import annotations
import collections.abc
import numpy
import numpy.typing
import typing
__all__: list[str] = ['SGM', 'SGMParams', 'best_ground_line', 'count_ground_inliers', 'label_ground_pixels', 'max_finite', 'sgm_compute', 'v_disparity_sums']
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
    def lr_support(self) -> int:
        ...
    @lr_support.setter
    def lr_support(self, arg0: typing.SupportsInt | typing.SupportsIndex) -> None:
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
def best_ground_line(counts: typing.Annotated[numpy.typing.ArrayLike, numpy.int64], slopes: collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex], intercepts: collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex], min_cell: typing.SupportsInt | typing.SupportsIndex, band: typing.SupportsFloat | typing.SupportsIndex, violation_weight: typing.SupportsFloat | typing.SupportsIndex, min_slope: typing.SupportsFloat | typing.SupportsIndex, max_slope: typing.SupportsFloat | typing.SupportsIndex, min_support_rows: typing.SupportsInt | typing.SupportsIndex, min_span: typing.SupportsFloat | typing.SupportsIndex) -> int:
    """
    Index of the best-scoring ground line candidate, -1 if none qualifies.
    """
def count_ground_inliers(disparity: typing.Annotated[numpy.typing.ArrayLike, numpy.float32], slope: typing.SupportsFloat | typing.SupportsIndex, intercept: typing.SupportsFloat | typing.SupportsIndex, horizon: typing.SupportsFloat | typing.SupportsIndex, band: typing.SupportsFloat | typing.SupportsIndex) -> tuple[int, int]:
    """
    (valid pixels at or below the horizon, those within band of the line).
    """
def label_ground_pixels(disparity: typing.Annotated[numpy.typing.ArrayLike, numpy.float32], slope: typing.SupportsFloat | typing.SupportsIndex, intercept: typing.SupportsFloat | typing.SupportsIndex, horizon: typing.SupportsFloat | typing.SupportsIndex, tolerance: typing.SupportsFloat | typing.SupportsIndex) -> numpy.typing.NDArray[numpy.uint8]:
    """
    uint8 (H, W) labels: 0 unknown/invalid, 1 road, 2 obstacle.
    """
def max_finite(disparity: typing.Annotated[numpy.typing.ArrayLike, numpy.float32]) -> float:
    """
    Largest finite value of the map (-inf if none).
    """
def sgm_compute(left: numpy.ndarray, right: numpy.ndarray, params: SGMParams) -> numpy.typing.NDArray[numpy.float32]:
    """
    Disparity (float32 (H, W), NaN = invalid) of left against right, (H, W) or (H, W, 3) uint8 images.
    """
def v_disparity_sums(disparity: typing.Annotated[numpy.typing.ArrayLike, numpy.float32], bins: typing.SupportsInt | typing.SupportsIndex, k: typing.SupportsInt | typing.SupportsIndex = 0, slope: typing.SupportsFloat | typing.SupportsIndex = 0.0, half_slope: typing.SupportsFloat | typing.SupportsIndex = 0.0) -> tuple[numpy.typing.NDArray[numpy.int64], numpy.typing.NDArray[numpy.float64]]:
    """
    (counts int64 (H, bins), sums float64 (H, bins)) of the v-disparity image; k > 0 keeps only the pixels whose disparity changes over 2k rows like slope (|g - slope| < half_slope, float32).
    """
