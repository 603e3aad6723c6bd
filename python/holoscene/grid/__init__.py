"""Level 1 occupancy: 2D log-odds grids (laser, stereo), their fusion, and 3D OctoMap maps.

- :class:`OccupancyGrid` -- log-odds grid with exact beam traversal and a rolling (vehicle-centred) mode.
- :func:`stereo_grid` -- stereo inverse sensor model with depth-dependent uncertainty;
  :func:`elevation_map` / :func:`grow_road` -- the simplified DEM road propagation.
- :func:`fuse` -- naive-Bayes fusion of laser and stereo grids where the stereo grid is reliable.
- :class:`OctoMap3D` -- 3D occupancy (OctoMap), `.bt` read/write.
- :func:`probabilities_to_trinary` -- occupied / free / unknown cells for map writers and evaluation.
"""
from .fusion import FusionConfig, fuse, fuse_probabilities, reliability_mask
from .occupancy import OccupancyGrid, SensorModel, logit, probability
from .octomap3d import OctoMap3D, OctoMapConfig
from .trinary import probabilities_to_trinary
from .stereo import (LABEL_OBSTACLE, LABEL_ROAD, LABEL_UNKNOWN, StereoCamera, StereoGridConfig, elevation_map,
                     grow_road, points_from_disparity, road_from_points, stereo_grid)

__all__ = [
    "OccupancyGrid", "SensorModel", "logit", "probability",
    "StereoCamera", "StereoGridConfig", "stereo_grid", "points_from_disparity",
    "elevation_map", "grow_road", "road_from_points", "LABEL_UNKNOWN", "LABEL_ROAD", "LABEL_OBSTACLE",
    "FusionConfig", "fuse", "fuse_probabilities", "reliability_mask",
    "OctoMap3D", "OctoMapConfig", "probabilities_to_trinary",
]
