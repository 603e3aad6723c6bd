"""Stereo grid (depth-dependent inverse sensor model) and DEM road propagation on synthetic scenes."""
import math

import numpy as np
import pytest

from holoscene.grid import (LABEL_OBSTACLE, LABEL_ROAD, OccupancyGrid, StereoCamera, StereoGridConfig,
                            elevation_map, grow_road, points_from_disparity, road_from_points, stereo_grid)

CAM = StereoCamera(focal=700.0, baseline=0.5, cx=320.0, cy=240.0, height=1.5, pitch=0.0, max_range=40.0,
                   image_width=640)
H, W = 480, 640


def project(points, cam):
    """Independent forward model: vehicle-frame points -> (u, v, disparity)."""
    th = cam.pitch
    # Rotation vehicle -> camera: camera z = forward pitched down, x = right (-y vehicle), y = down.
    R_vc = np.array([[math.cos(th), 0, -math.sin(th)],  # optical axis in vehicle coordinates (rows: cam axes)
                     [0, -1, 0],
                     [-math.sin(th), 0, -math.cos(th)]])
    R_cv = np.stack([R_vc[1], R_vc[2], R_vc[0]])  # rows: x_c, y_c, z_c expressed in vehicle frame
    p = (np.asarray(points) - np.array([cam.x_offset, 0, cam.height])) @ R_cv.T
    u = cam.focal * p[:, 0] / p[:, 2] + cam.cx
    v = cam.focal * p[:, 1] / p[:, 2] + cam.cy
    return u, v, cam.focal * cam.baseline / p[:, 2]


def scene(Z, cam=CAM, wall_cols=(300, 341), wall_rows=(150, 250), road=True):
    """Road plane below the horizon and a fronto-parallel wall at depth Z."""
    d = np.full((H, W), np.nan, np.float32)
    lab = np.zeros((H, W), np.uint8)
    if road:
        v = np.arange(H)
        rows = v > cam.cy + 2
        dr = cam.baseline * (v[rows] - cam.cy) / cam.height
        d[rows, :] = dr[:, None]
        lab[rows, :] = LABEL_ROAD
    r0, r1 = wall_rows
    c0, c1 = wall_cols
    # The wall hides the road behind it: its rows reach down to where it meets the road.
    r1 = max(r1, int(cam.cy + cam.focal * cam.height / Z))
    d[r0:r1, c0:c1] = cam.focal * cam.baseline / Z
    lab[r0:r1, c0:c1] = LABEL_OBSTACLE
    return d, lab


def test_points_from_disparity_inverts_the_projection_with_pitch():
    cam = StereoCamera(focal=650.0, baseline=0.3, cx=300.0, cy=200.0, height=1.3, pitch=0.08, x_offset=1.1)
    rng = np.random.default_rng(0)
    pts = np.c_[rng.uniform(4, 30, 200), rng.uniform(-5, 5, 200), rng.uniform(0, 2, 200)]
    u, v, disp = project(pts, cam)
    ok = (u >= 0) & (u < 600) & (v >= 0) & (v < 400)
    # Place the exact subpixel projection on integer pixels by shifting cx, cy per point.
    for p, uu, vv, dd in zip(pts[ok], u[ok], v[ok], disp[ok]):
        c = StereoCamera(cam.focal, cam.baseline, cam.cx - (uu - round(uu)), cam.cy - (vv - round(vv)),
                         cam.height, cam.pitch, x_offset=cam.x_offset)
        img = np.full((400, 600), np.nan, np.float32)
        img[int(round(vv)), int(round(uu))] = dd
        back, z, _, _ = points_from_disparity(img, c)
        np.testing.assert_allclose(back[0], p, atol=2e-4 * p[0])


def test_obstacle_lands_in_the_right_cell():
    Z = 12.03
    d, lab = scene(Z)
    g = stereo_grid(d, lab, CAM, resolution=0.1, width_m=40, height_m=20, origin=(0.0, -10.0))
    P = g.probabilities()
    # Column of the centre pixel: y = 0 -> row 100; the peak along x is the cell containing Z.
    row = P[100]
    assert int(np.argmax(row)) == int(Z / 0.1)
    assert row.max() == pytest.approx(StereoGridConfig().prob_occupied, abs=1e-3)
    # Lateral extent: pixels 300..340 -> y in [-(340-320) Z/f, (320-300) Z/f].
    occ_rows = np.nonzero(P[:, int(Z / 0.1)] > 0.6)[0]
    y = g.cell_to_world(np.c_[np.full(occ_rows.size, 0), occ_rows])[:, 1]
    assert y.min() == pytest.approx(-20 * Z / 700, abs=0.15) and y.max() == pytest.approx(20 * Z / 700, abs=0.15)
    # Road in front of it is free, behind the wall unknown (it hides the road).
    front = P[100, 50:int((Z - 1.0) / 0.1)]  # 5 m .. Z - 1 m (road rows sample depth coarsely far away)
    assert np.all(front <= 0.5) and (front < 0.5).mean() > 0.6
    assert np.all(P[100, int(Z / 0.1) + 30:] == 0.5)


def test_uncertainty_grows_with_depth_like_z_squared():
    cfg = StereoGridConfig(sigma_disparity=0.5)
    spreads = []
    for Z in (6.03, 12.03, 24.03):
        d, lab = scene(Z, road=False)
        g = stereo_grid(d, lab, CAM, resolution=0.05, width_m=40, height_m=10, origin=(0.0, -5.0), config=cfg)
        p = g.probabilities()[100].astype(np.float64)
        w = np.clip(p - 0.5, 0, None)
        x = g.cell_to_world(np.c_[np.arange(g.width), np.zeros(g.width)])[:, 0]
        mean = (w * x).sum() / w.sum()
        std = math.sqrt((w * (x - mean) ** 2).sum() / w.sum())
        assert mean == pytest.approx(Z, abs=0.1)
        spreads.append(std)
        sigma = Z * Z / (CAM.focal * CAM.baseline) * cfg.sigma_disparity
        if sigma > 0.1:  # well above the cell size: the spread is the model's Gaussian (max-combined)
            assert std == pytest.approx(sigma, rel=0.3)
    assert spreads[0] < spreads[1] < spreads[2]
    assert spreads[2] > 3 * spreads[1]  # ~ z^2: doubling the depth quadruples sigma


def test_stereo_grid_validates_input():
    d, lab = scene(10.0)
    with pytest.raises(ValueError, match="disparity must have dtype float32"):
        stereo_grid(d.astype(np.float64), lab, CAM)
    with pytest.raises(ValueError, match="labels must have the shape"):
        stereo_grid(d, lab[:10], CAM)
    with pytest.raises(ValueError, match="labels must have dtype uint8"):
        stereo_grid(d, lab.astype(np.int32), CAM)
    with pytest.raises(ValueError, match="focal"):
        stereo_grid(d, lab, StereoCamera(0.0, 0.5, 320, 240, 1.5))
    with pytest.raises(ValueError, match="resolution"):
        stereo_grid(d, lab, CAM, resolution=-1.0)
    like = OccupancyGrid(0.2, 30, 30, origin=(0, -15))
    g = stereo_grid(d, lab, CAM, like=like)
    assert g.same_geometry(like)


def make_road_points(rng, curb=0.15, half_width=3.0):
    x = rng.uniform(0.0, 30.0, 200_000)
    y = rng.uniform(-8.0, 8.0, x.size)
    z = 0.01 * x + 0.004 * y + rng.normal(0, 0.005, x.size)  # gentle slopes + noise
    z = z + np.where(np.abs(y) >= half_width, curb, 0.0)      # sidewalks behind a curb
    return np.c_[x, y, z]


def test_dem_cells_hold_the_height_of_their_points():
    g = OccupancyGrid(0.5, 10, 10, origin=(0, -5))
    pts = np.array([[0.1, -4.9, 1.0], [0.2, -4.8, 3.0], [9.9, 4.9, -2.0]])
    dem = elevation_map(pts, g)
    assert dem[0, 0] == pytest.approx(2.0) and dem[19, 19] == pytest.approx(-2.0)
    assert np.isnan(dem).sum() == 400 - 2
    assert elevation_map(pts, g, "max")[0, 0] == pytest.approx(3.0)
    assert elevation_map(pts, g, "min")[0, 0] == pytest.approx(1.0)


def test_road_growing_stops_at_the_curb():
    rng = np.random.default_rng(4)
    pts = make_road_points(rng)
    g = OccupancyGrid(0.2, 30, 16, origin=(0.0, -8.0))
    road, dem = road_from_points(pts, g, seed_x=(2.0, 5.0), seed_half_width=1.0, max_step=0.05)
    centres = g.cell_to_world(np.stack(np.meshgrid(np.arange(g.width), np.arange(g.height)), -1))
    truth = np.abs(centres[..., 1]) < 3.0
    known = np.isfinite(dem)
    assert (road & ~truth).sum() == 0, "road leaked over the curb"
    assert (road[truth & known]).mean() > 0.98
    # Without a curb the whole surface is reachable.
    flat = make_road_points(np.random.default_rng(5), curb=0.0)
    road_flat, dem_flat = road_from_points(flat, g, max_step=0.05)
    assert road_flat[np.isfinite(dem_flat)].mean() > 0.98


def test_grow_road_seed_forms_and_errors():
    dem = np.zeros((5, 5), np.float32)
    dem[:, 3:] = 1.0
    m = grow_road(dem, np.array([[0, 0]]), 0.1)
    assert m[:, :3].all() and not m[:, 3:].any()
    seeds = np.zeros((5, 5), bool)
    seeds[0, 4] = True
    assert grow_road(dem, seeds, 0.1)[:, 3:].all()
    with pytest.raises(ValueError, match="max_step"):
        grow_road(dem, seeds, 0.0)
    with pytest.raises(ValueError, match="seeds"):
        grow_road(dem, np.zeros((3,), int), 0.1)
