"""
Occupancy grids (2D log-odds, OctoMap 3D)
"""
from __future__ import annotations
import numpy
import numpy.typing
import typing
__all__: list[str] = ['OccupancyGrid', 'OctoMap3D', 'OctoMapConfig', 'SensorModel', 'SensorProbabilities', 'grow_region', 'stereo_grid_masses']
class SensorProbabilities:
    def __init__(self) -> None:
        ...
    def validate(self) -> None:
        """
        Raise ValueError naming the field unless the values are valid.
        """
    @property
    def clamp_max(self) -> float:
        ...
    @clamp_max.setter
    def clamp_max(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def clamp_min(self) -> float:
        ...
    @clamp_min.setter
    def clamp_min(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def prob_hit(self) -> float:
        ...
    @prob_hit.setter
    def prob_hit(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def prob_miss(self) -> float:
        ...
    @prob_miss.setter
    def prob_miss(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
class SensorModel(SensorProbabilities):
    clear_no_return: bool
    def __init__(self) -> None:
        ...
    def validate(self) -> None:
        """
        Raise ValueError naming the field unless the model is valid.
        """
    @property
    def min_range(self) -> float:
        ...
    @min_range.setter
    def min_range(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
class OccupancyGrid:
    def __init__(self, resolution: typing.SupportsFloat | typing.SupportsIndex, width_m: typing.SupportsFloat | typing.SupportsIndex, height_m: typing.SupportsFloat | typing.SupportsIndex, origin: typing.Annotated[numpy.typing.ArrayLike, numpy.float64, "[2, 1]"], model: SensorModel) -> None:
        ...
    def add_log_odds(self, delta: typing.Annotated[numpy.typing.ArrayLike, numpy.float32]) -> None:
        ...
    def assign(self, log_odds: typing.Annotated[numpy.typing.ArrayLike, numpy.float32], observed: typing.Annotated[numpy.typing.ArrayLike, numpy.uint8]) -> None:
        ...
    def clear(self) -> None:
        ...
    def insert_points(self, points: typing.Any) -> None:
        ...
    def insert_scan(self, ranges: typing.Any, angles: typing.Any, T_world_sensor: typing.Any, max_range: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    def insert_scans(self, ranges: typing.Any, angles: typing.Any, T_world_sensor: typing.Any, max_range: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    def log_odds(self) -> numpy.ndarray:
        """
        Read-only (H, W) float32 view of the log-odds cells (keeps the grid alive).
        """
    def move(self, T_new_old: typing.Any) -> None:
        ...
    def observed(self) -> numpy.ndarray:
        """
        Read-only (H, W) uint8 view: 1 where a cell was updated at least once.
        """
    def set_parallel_min_cells(self, cells: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def height(self) -> int:
        ...
    @property
    def origin(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[2, 1]"]:
        ...
    @property
    def resolution(self) -> float:
        ...
    @property
    def update_count(self) -> int:
        ...
    @property
    def width(self) -> int:
        ...
class OctoMapConfig(SensorProbabilities):
    def __init__(self) -> None:
        ...
    def validate(self) -> None:
        """
        Raise ValueError naming the field unless the config is valid.
        """
    @property
    def occupancy_threshold(self) -> float:
        ...
    @occupancy_threshold.setter
    def occupancy_threshold(self, arg0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
class OctoMap3D:
    @staticmethod
    def load(path: str) -> OctoMap3D:
        ...
    def __init__(self, resolution: typing.SupportsFloat | typing.SupportsIndex, config: OctoMapConfig) -> None:
        ...
    def bounds(self) -> tuple[typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"], typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]]:
        ...
    def check_insert(self, points: typing.Any, sensor_origin: typing.Any, max_range: typing.SupportsFloat | typing.SupportsIndex) -> None:
        """
        Raise what insert_cloud would raise for this cloud (ValueError: bad input, or the voxels and tree nodes it can add over the memory budget) without inserting it.
        """
    def free_centers(self) -> numpy.typing.NDArray[numpy.float64]:
        ...
    def insert_cloud(self, points: typing.Any, sensor_origin: typing.Any, max_range: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    def insert_cloud_octomap(self, points: typing.Any, sensor_origin: typing.Any, max_range: typing.SupportsFloat | typing.SupportsIndex) -> None:
        """
        insert_cloud through OctoMap's own OcTree::insertPointCloud (the reference: same voxels and values).
        """
    def insert_ray(self, origin: typing.Any, end: typing.Any, max_range: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    def occupancy(self, points: typing.Any) -> numpy.typing.NDArray[numpy.float64]:
        ...
    def occupied_centers(self) -> numpy.typing.NDArray[numpy.float64]:
        ...
    def read(self, path: str) -> None:
        ...
    def write(self, path: str) -> None:
        ...
    @property
    def config(self) -> OctoMapConfig:
        ...
    @property
    def num_leaves(self) -> int:
        ...
    @property
    def occupancy_threshold(self) -> float:
        ...
    @property
    def resolution(self) -> float:
        ...
    @property
    def size(self) -> int:
        ...
def grow_region(heights: typing.Annotated[numpy.typing.ArrayLike, numpy.float32], seeds: typing.Annotated[numpy.typing.ArrayLike, numpy.uint8], max_step: typing.SupportsFloat | typing.SupportsIndex) -> numpy.typing.NDArray[numpy.uint8]:
    ...
def stereo_grid_masses(disparity: typing.Annotated[numpy.typing.ArrayLike, numpy.float32], labels: typing.Annotated[numpy.typing.ArrayLike, numpy.uint8], camera: dict, model: dict, geometry: dict) -> tuple[numpy.typing.NDArray[numpy.float64], numpy.typing.NDArray[numpy.uint8]]:
    """
    (occ_w float64 (Hg, Wg), road uint8 (Hg, Wg)) of one frame's stereo grid (holoscene.grid.stereo_grid).
    """
