"""Laser/stereo fusion: eq. 3.3 of the seed on hand-computed cells, and the stereo reliability mask."""
import math

import numpy as np
import pytest

from holoscene.grid import FusionConfig, OccupancyGrid, StereoCamera, fuse, fuse_probabilities, logit, reliability_mask

CAM = StereoCamera(focal=500.0, baseline=0.4, cx=320.0, cy=240.0, height=1.4, image_width=640)  # half FOV 32.6 deg


def grid_with(cells, res=0.5):
    g = OccupancyGrid(res, 40.0, 40.0, origin=(-20.0, -20.0))
    L = np.zeros(g.shape, np.float32)
    for (x, y), p in cells.items():
        ix, iy = g.world_to_cell([x, y])
        L[iy, ix] = logit(p)
    return OccupancyGrid.from_log_odds(g, L)


def test_naive_bayes_formula():
    # Hand-computed: 0.7 & 0.8 -> 0.56 / (0.56 + 0.06); 0.3 & 0.6 -> 0.18 / (0.18 + 0.28); 0.5 is neutral.
    np.testing.assert_allclose(fuse_probabilities([0.7, 0.3, 0.5, 0.9], [0.8, 0.6, 0.35, 0.5]),
                               [0.56 / 0.62, 0.18 / 0.46, 0.35, 0.9])


def test_fuse_hand_computed_cells_and_reliability():
    laser = grid_with({(5.2, 0.2): 0.7, (8.2, 1.2): 0.3, (19.5, 0.5): 0.6, (3.2, 3.1): 0.8})
    stereo = grid_with({(5.2, 0.2): 0.8, (8.2, 1.2): 0.6, (10.2, -2.2): 0.9,   # inside: fused
                        (18.0, 0.0): 0.9,                                       # beyond 15 m: ignored
                        (4.0, 3.9): 0.9,                                        # 44 deg azimuth: ignored
                        (-5.0, 0.0): 0.9})                                      # behind: ignored
    out = fuse(laser, stereo, CAM)
    P = out.probabilities()

    def p(x, y):
        ix, iy = out.world_to_cell([x, y])
        return float(P[iy, ix])

    assert p(5.2, 0.2) == pytest.approx(0.56 / 0.62, abs=1e-5)
    assert p(8.2, 1.2) == pytest.approx(0.18 / 0.46, abs=1e-5)
    assert p(10.2, -2.2) == pytest.approx(0.9, abs=1e-5)      # laser unknown: stereo alone
    assert p(19.5, 0.5) == pytest.approx(0.6, abs=1e-5)       # laser only
    assert p(3.2, 3.1) == pytest.approx(0.8, abs=1e-5)        # laser only
    for xy in ((18.0, 0.0), (4.0, 3.9), (-5.0, 0.0)):
        assert p(*xy) == 0.5                                   # unreliable stereo left out
    obs = out.observed_mask()
    assert obs.sum() == 5


def test_reliability_mask_geometry():
    g = OccupancyGrid(0.5, 40.0, 40.0, origin=(-20.0, -20.0))
    cfg = FusionConfig(stereo_max_range=15.0, azimuth_margin=math.radians(5))
    m = reliability_mask(g, CAM, cfg)
    c = g.cell_to_world(np.stack(np.meshgrid(np.arange(g.width), np.arange(g.height)), -1))
    r = np.hypot(c[..., 0], c[..., 1])
    az = np.arctan2(c[..., 1], c[..., 0])
    half = math.atan2(320.0, 500.0) - math.radians(5)
    expected = (r <= 15.0) & (np.abs(az) <= half) & (c[..., 0] > 0)
    np.testing.assert_array_equal(m, expected)
    # A vehicle placed elsewhere in the grid moves the mask with it.
    T = np.array([[0.0, -1.0, 5.0], [1.0, 0.0, -3.0], [0, 0, 1]])  # facing +y at (5, -3)
    m2 = reliability_mask(g, CAM, FusionConfig(T_grid_vehicle=T))
    ix, iy = g.world_to_cell([5.0, 5.0])
    assert m2[iy, ix] and not m2[g.world_to_cell([13.0, -3.0])[1], g.world_to_cell([13.0, -3.0])[0]]


def test_fuse_requires_same_geometry():
    a = OccupancyGrid(0.5, 40.0, 40.0, origin=(-20.0, -20.0))
    b = OccupancyGrid(0.25, 40.0, 40.0, origin=(-20.0, -20.0))
    with pytest.raises(ValueError, match=r"laser has shape \(80, 80\), resolution 0.5.*stereo has shape \(160, 160\), resolution 0.25"):
        fuse(a, b)
    c = OccupancyGrid(0.5, 40.0, 40.0, origin=(-19.0, -20.0))
    with pytest.raises(ValueError, match="share geometry"):
        fuse(a, c)


def test_configs_round_trip_through_dicts():
    import yaml

    from holoscene.grid import OctoMapConfig, SensorModel, StereoGridConfig
    for obj in (SensorModel(prob_hit=0.8), CAM, StereoGridConfig(sigma_disparity=0.3),
                FusionConfig(stereo_max_range=12.0), OctoMapConfig(clamp_max=0.95)):
        d = yaml.safe_load(yaml.safe_dump(obj.to_dict()))
        assert type(obj).from_dict(d) == obj
    with pytest.raises(ValueError, match="range: unknown key"):
        FusionConfig.from_dict({"range": 3})
