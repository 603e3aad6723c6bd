"""v-disparity ground estimation against rendered flat-road scenes with known camera pitch and height."""
import dataclasses
import math

import numpy as np
import pytest

from holoscene.stereo.ground import (
    OBSTACLE,
    ROAD,
    UNKNOWN,
    GroundEstimate,
    estimate_ground,
    u_disparity,
    v_disparity,
)


def render_road(h=480, w=640, f=700.0, b=0.12, cy=250.0, pitch_deg=3.0, height=1.3, noise=0.2, doffs=0.0,
                seed=0, obstacles=True, background=1.5):
    """Disparity of a flat road seen by a camera at ``height`` tilted down by ``pitch``, with fronto-parallel
    obstacle boxes standing on it, a far wall above the horizon, Gaussian noise, holes and outliers.
    Returns (disparity, true road mask, true obstacle mask, true road-disparity per row, obstacle excess)."""
    rng = np.random.default_rng(seed)
    theta = math.radians(pitch_deg)
    v = np.arange(h, dtype=np.float64)
    geo = (b / height) * ((v - cy) * math.cos(theta) + f * math.sin(theta))  # d + doffs
    d_road = geo - doffs
    below = geo > 0
    disp = np.empty((h, w))
    disp[below] = d_road[below][:, None]
    disp[~below] = background - doffs
    road = np.repeat(below[:, None], w, axis=1)
    obstacle = ~road.copy()
    excess = np.zeros((h, w))  # true disparity above the road's (obstacles)
    if obstacles:
        for u0, u1, base, tall in [(100, 180, 400, 120), (300, 360, 330, 90), (450, 600, 300, 60),
                                   (40, 90, 270, 40)]:
            rows = slice(base - tall, base)
            disp[rows, u0:u1] = d_road[base]
            road[rows, u0:u1] = False
            obstacle[rows, u0:u1] = True
            excess[rows, u0:u1] = d_road[base] - d_road[rows][:, None]
    disp = disp + rng.normal(0.0, noise, disp.shape)
    corrupt = rng.random(disp.shape) < 0.10
    disp[corrupt] = np.nan
    outliers = rng.random(disp.shape) < 0.02
    disp[outliers] = rng.uniform(0.0, 60.0, int(outliers.sum()))
    keep = ~corrupt & ~outliers
    return disp.astype(np.float32), road & keep, obstacle & keep, d_road, excess


# ------------------------------------------------------------------------------------------ histograms
def _naive_v(d, n_bins):
    out = np.zeros((d.shape[0], n_bins), np.int64)
    for v in range(d.shape[0]):
        for x in d[v]:
            if np.isfinite(x):
                k = int(np.rint(x))
                if 0 <= k < n_bins:
                    out[v, k] += 1
    return out


def test_v_and_u_disparity_match_naive_counts():
    rng = np.random.default_rng(3)
    d = rng.uniform(-2.0, 30.0, (23, 31)).astype(np.float32)
    d[rng.random(d.shape) < 0.2] = np.nan
    d[0, 0] = np.inf
    vd = v_disparity(d, max_disparity=25)
    assert vd.shape == (23, 26) and vd.dtype == np.int64
    assert np.array_equal(vd, _naive_v(d, 26))
    ud = u_disparity(d, max_disparity=25)
    assert ud.shape == (26, 31)
    assert np.array_equal(ud, _naive_v(d.T, 26).T)
    # default range: up to the largest valid disparity
    assert v_disparity(d).shape[1] == int(np.ceil(np.nanmax(d[np.isfinite(d)]))) + 1


def test_histograms_reject_bad_input():
    with pytest.raises(ValueError, match=r"shape \(H, W\)"):
        v_disparity(np.zeros((2, 2, 2), np.float32))
    with pytest.raises(ValueError, match="empty"):
        u_disparity(np.zeros((0, 4), np.float32))
    with pytest.raises(ValueError, match="max_disparity"):
        v_disparity(np.zeros((2, 2), np.float32), max_disparity=-1)
    with pytest.raises(ValueError, match="real-valued"):
        v_disparity(np.zeros((2, 2), bool))


# --------------------------------------------------------------------------------------------- fitting
CASES = [
    dict(pitch_deg=0.0, height=1.3, f=700.0, b=0.12, cy=250.0, seed=1),
    dict(pitch_deg=3.0, height=1.65, f=720.0, b=0.54, cy=240.0, seed=2),  # KITTI-like rig
    dict(pitch_deg=6.0, height=1.1, f=650.0, b=0.2, cy=260.0, seed=3),
    dict(pitch_deg=-2.0, height=1.4, f=800.0, b=0.12, cy=230.0, seed=4),
]


@pytest.mark.parametrize("case", CASES, ids=lambda c: f"pitch{c['pitch_deg']}_h{c['height']}")
def test_recovers_pitch_height_and_labels(case):
    disp, road, obstacle, d_road, excess = render_road(
        f=case["f"], b=case["b"], cy=case["cy"], pitch_deg=case["pitch_deg"], height=case["height"],
        seed=case["seed"])
    g = estimate_ground(disp, focal=case["f"], baseline=case["b"], cy=case["cy"])
    assert isinstance(g, GroundEstimate)
    assert abs(math.degrees(g.pitch) - case["pitch_deg"]) < 0.2
    assert abs(g.height - case["height"]) / case["height"] < 0.02
    theta = math.radians(case["pitch_deg"])
    true_horizon = case["cy"] - case["f"] * math.tan(theta)
    assert abs(g.horizon_row - true_horizon) < 3.0
    rows = np.arange(disp.shape[0])
    below = rows > true_horizon
    assert np.max(np.abs(g.expected_disparity(rows[below]) - d_road[below])) < 0.1
    assert 0.5 < g.inlier_fraction <= 1.0 and g.votes > 0

    labels = g.label_pixels(disp, tolerance=1.0)
    assert labels.dtype == np.uint8 and labels.shape == disp.shape
    assert np.mean(labels[road] == ROAD) > 0.99
    clear_obstacle = obstacle & (excess > 2.0)
    assert np.mean(labels[clear_obstacle] == OBSTACLE) > 0.99
    above = np.repeat((rows < true_horizon - 2)[:, None], disp.shape[1], axis=1)
    assert (labels[above & np.isfinite(disp)] == OBSTACLE).all()
    assert (labels[~np.isfinite(disp)] == UNKNOWN).all()


def test_middlebury_style_offset_doffs():
    doffs = 10.0  # Middlebury: d + doffs = f b / Z
    disp, road, _, _, _ = render_road(pitch_deg=4.0, height=1.2, doffs=doffs, f=700.0, b=0.3, cy=250.0,
                                      background=doffs + 1.5, seed=5)
    g = estimate_ground(disp, focal=700.0, baseline=0.3, cy=250.0, doffs=doffs)
    assert abs(math.degrees(g.pitch) - 4.0) < 0.2 and abs(g.height - 1.2) / 1.2 < 0.02
    assert g.doffs == doffs
    assert np.mean(g.label_pixels(disp)[road] == ROAD) > 0.99


def test_without_calibration_only_the_line():
    disp, _, _, d_road, _ = render_road(pitch_deg=2.0, seed=6)
    g = estimate_ground(disp)
    assert g.pitch is None and g.height is None
    assert g.slope == pytest.approx(0.12 / 1.3 * math.cos(math.radians(2.0)), rel=0.01)
    assert g.horizon_row == pytest.approx(-g.intercept / g.slope)
    with pytest.raises(dataclasses.FrozenInstanceError):
        g.slope = 1.0  # type: ignore[misc]


def test_default_cy_is_the_image_centre():
    h = 481
    disp, _, _, _, _ = render_road(h=h, cy=(h - 1) / 2, pitch_deg=1.0, seed=7)
    g = estimate_ground(disp, focal=700.0, baseline=0.12)
    assert abs(math.degrees(g.pitch) - 1.0) < 0.2


def test_obstacle_map_is_u_disparity_of_obstacle_pixels():
    disp, _, _, d_road, _ = render_road(pitch_deg=3.0, seed=8)
    g = estimate_ground(disp)
    labels = g.label_pixels(disp, tolerance=1.0)
    om = g.obstacle_map(disp, tolerance=1.0, max_disparity=60)
    assert om.shape == (61, disp.shape[1])
    ref = np.zeros_like(om)
    vs, us = np.nonzero(labels == OBSTACLE)
    for v, u in zip(vs, us):
        k = int(np.rint(disp[v, u]))
        if 0 <= k <= 60:
            ref[k, u] += 1
    assert np.array_equal(om, ref)
    # the obstacle boxes stand out as strong u-disparity cells in their columns
    k_box = int(np.rint(d_road[400]))
    assert (om[k_box, 100:180] > 60).all()  # box of 120 rows standing on row 400
    assert om[5:, 200:280].max() < 10  # between the boxes: road (and the far wall at d ~ 1.5) only


def test_label_tolerance_matters():
    disp, road, _, _, _ = render_road(pitch_deg=3.0, noise=0.5, seed=9)
    g = estimate_ground(disp)
    loose = np.mean(g.label_pixels(disp, tolerance=2.0)[road] == ROAD)
    tight = np.mean(g.label_pixels(disp, tolerance=0.2)[road] == ROAD)
    assert loose > 0.99 and tight < 0.5
    with pytest.raises(ValueError, match="tolerance"):
        g.label_pixels(disp, tolerance=-1.0)


# ---------------------------------------------------------------------------------------------- failure
def test_no_valid_pixels():
    with pytest.raises(ValueError, match="no valid"):
        estimate_ground(np.full((50, 60), np.nan, np.float32))


def test_fronto_parallel_wall_has_no_ground():
    rng = np.random.default_rng(10)
    wall = (20.0 + rng.normal(0, 0.2, (200, 300))).astype(np.float32)
    with pytest.raises(ValueError, match="no ground line"):
        estimate_ground(wall)


def test_ceiling_is_not_a_ground_plane():
    disp, _, _, _, _ = render_road(pitch_deg=0.0, obstacles=False, seed=11)
    with pytest.raises(ValueError, match="no ground line"):
        estimate_ground(disp[::-1].copy())  # disparity shrinking toward the bottom rows: a ceiling


def test_bad_arguments():
    disp, _, _, _, _ = render_road(seed=12, obstacles=False)
    with pytest.raises(ValueError, match="together"):
        estimate_ground(disp, focal=700.0)
    with pytest.raises(ValueError, match="baseline"):
        estimate_ground(disp, focal=700.0, baseline=-1.0)
    with pytest.raises(ValueError, match="cy"):
        estimate_ground(disp, focal=700.0, baseline=0.1, cy=float("nan"))
    with pytest.raises(ValueError, match=r"shape \(H, W\)"):
        estimate_ground(disp[None])


def test_motorcycle_floor_matches_a_direct_fit_on_floor_pixels():
    skdata = pytest.importorskip("skimage.data")
    from holoscene.data import stereo_motorcycle

    pair = stereo_motorcycle()
    g = estimate_ground(pair.disparity, pair.focal, pair.baseline, pair.cy, doffs=pair.doffs)
    # independent peer: least squares on per-row medians of a patch that is floor only
    rows = np.arange(450, 500)
    med = np.nanmedian(pair.disparity[450:500, 200:500], axis=1)
    slope, intercept = np.polyfit(rows, med, 1)
    assert g.slope == pytest.approx(slope, rel=0.05)
    assert np.max(np.abs(g.expected_disparity(rows) - (slope * rows + intercept))) < 0.5
    assert 0.0 < g.pitch < math.radians(40) and 0.5 < g.height < 2.0
    assert skdata is not None


def test_short_road_below_a_large_background_is_still_found():
    # only ~57 road rows with 0..7 px of disparity (Middlebury-like offset) under 200 rows of far wall: the
    # wall's near-vertical Hough lines must not crowd out the road's
    disp, road, _, _, _ = render_road(pitch_deg=4.0, height=1.2, doffs=30.0, f=700.0, b=0.16, cy=250.0,
                                      background=31.5, seed=5, obstacles=False, noise=0.0)
    g = estimate_ground(disp, focal=700.0, baseline=0.16, cy=250.0, doffs=30.0)
    assert abs(math.degrees(g.pitch) - 4.0) < 0.2 and abs(g.height - 1.2) / 1.2 < 0.02


def test_config_validation_and_use():
    from holoscene.stereo.ground import GroundConfig

    for kwargs, name in [({"band": 0.0}, "band"), ({"cell_fraction": 1.5}, "cell_fraction"),
                         ({"min_slope": 2.0, "max_slope": 1.0}, "min_slope"), ({"max_candidates": 0}, "max_candidates"),
                         ({"max_disparity": -3}, "max_disparity")]:
        with pytest.raises(ValueError, match=f"^{name}: must be"):
            GroundConfig(**kwargs)
    disp, _, _, _, _ = render_road(pitch_deg=3.0, seed=13)
    # a slope window that excludes the true slope (~0.092 px per row) finds no ground
    with pytest.raises(ValueError, match="no ground line"):
        estimate_ground(disp, config=GroundConfig(min_slope=0.2, max_slope=1.0))
    g = estimate_ground(disp, config=GroundConfig(max_disparity=40))
    assert g.slope == pytest.approx(0.12 / 1.3 * math.cos(math.radians(3.0)), rel=0.01)
