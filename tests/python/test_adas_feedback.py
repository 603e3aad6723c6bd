"""The ADAS free-space feedback's footprint rule (pipelines/adas_feedback.py) on a hand-made grid."""
from __future__ import annotations

import numpy as np
import pytest

from holoscene.detect.detection import Detection
from holoscene.grid import OccupancyGrid
from holoscene.pipelines.adas_feedback import box_depth, contact_free, current_hits, footprint_free
from holoscene.stereo.ground import GroundEstimate

CAL = {"focal": 200.0, "baseline": 0.5, "cx": 160.0, "cy": 90.0, "x_cam": 1.6}
RES = 0.2
GRID = OccupancyGrid(RES, 50.0, 40.0, (-10.0, -20.0))
# a flat road seen from 1.25 m: row v has disparity 0.5 (v - 90) (horizon at row 90)
GROUND = GroundEstimate(slope=0.5, intercept=-45.0, horizon_row=90.0, inlier_fraction=1.0, votes=1)
KW = dict(radius=1, extent=0.5, sigma_disparity=0.5, n_sigma=2.0)


def _scene(z_person: float, foot_row: float):
    """A pedestrian box at the image centre whose pixels have the disparity of depth ``z_person`` (the
    background NaN), its bottom at ``foot_row``; the cell of the person (x = x_cam + z) and its row."""
    disp = np.full((180, 320), np.nan, np.float32)
    box = (150.0, foot_row - 60.0, 170.0, foot_row)
    disp[int(box[1]):int(box[3]), 150:170] = CAL["focal"] * CAL["baseline"] / z_person
    ix, iy = (int(np.floor(c)) for c in GRID.world_to_cell(np.array([[CAL["x_cam"] + z_person, 0.0]]))[0])
    return Detection("pedestrian", 0.9, box), disp, ix, iy


def test_depth_from_the_box_not_the_ground_line():
    """On a raised sidewalk the box bottom's row meets the road plane beyond the person; the box's own
    disparity gives the person's depth (the ground line only without disparities)."""
    det, disp, _, _ = _scene(8.0, 110.0)  # the ground line puts row 109.5 at 100 / 9.75 = 10.26 m
    assert box_depth(det, disp, GROUND, CAL) == pytest.approx(8.0, rel=1e-5)
    assert box_depth(det, None, GROUND, CAL) == pytest.approx(10.256, abs=1e-3)
    assert box_depth(det, np.full_like(disp, np.nan), GROUND, CAL) == pytest.approx(10.256, abs=1e-3)
    assert box_depth(det, None, None, CAL) is None


def test_pedestrian_on_occupied_or_unobserved_cells_keeps_its_score():
    det, disp, ix, iy = _scene(8.0, 110.0)
    free = np.ones(GRID.shape, bool)  # everything observed free ...
    free[iy, ix] = False  # ... but the person's own cell: occupied (laser / stereo hit)
    assert not footprint_free(det, disp, GROUND, CAL, GRID, free, **KW)
    free[iy, ix] = True
    free[iy + 1, ix - 2] = False  # unobserved, e.g. behind the person, inside the depth error
    assert not footprint_free(det, disp, GROUND, CAL, GRID, free, **KW)
    # the old contact rule on the same grid: the ground line puts the foot 2.3 m behind the person, in free cells
    assert contact_free(det, GROUND, CAL, GRID, free, 1)


def test_pedestrian_on_confidently_free_cells_is_suppressed():
    det, disp, ix, iy = _scene(8.0, 110.0)
    free = np.zeros(GRID.shape, bool)
    # free exactly where the footprint is: depth 8 m +- (0.5 + 2 sigma_z), sigma_z = 64 / 100 * 0.5 = 0.32 m
    dz = 0.5 + 2 * 0.32
    x0, x1 = (int(np.floor((CAL["x_cam"] + z + 10.0) / RES)) for z in (8.0 - dz, 8.0 + dz))
    half = int(np.ceil(10.0 * (8.0 + dz) / 200.0 / RES))  # the box's half width (10 px) at the far end
    free[iy - half - 1:iy + half + 2, x0 - 1:x1 + 2] = True
    assert footprint_free(det, disp, GROUND, CAL, GRID, free, **KW)
    # one cell on the far edge of the depth error not free: the sensors did not confirm the footprint
    free[iy, x1 + 1] = False
    assert not footprint_free(det, disp, GROUND, CAL, GRID, free, **KW)
    assert footprint_free(det, disp, GROUND, CAL, GRID, free, **{**KW, "radius": 0})


def test_footprint_outside_the_grid_is_not_suppressed():
    det, disp, _, _ = _scene(60.0, 110.0)  # beyond the grid's 40 m ahead
    assert not footprint_free(det, disp, GROUND, CAL, GRID, np.ones(GRID.shape, bool), **KW)
    assert not footprint_free(det, None, None, CAL, GRID, np.ones(GRID.shape, bool), **KW)


def test_current_hits_mark_this_frames_returns():
    """A return of this scan (laser 2 m ahead of the vehicle origin, turned 90 deg) marks its cell; a beam
    at max range marks nothing; an occupied stereo cell marks its cell."""
    c, s = np.cos(np.pi / 2), np.sin(np.pi / 2)
    T = np.array([[c, -s, 2.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    hits = current_hits(GRID, [3.0, 30.0], [0.0, 0.0], T, 30.0)
    ix, iy = (int(np.floor(v)) for v in GRID.world_to_cell(np.array([[2.0, 3.0]]))[0])
    assert hits[iy, ix] and hits.sum() == 1
    assert not current_hits(GRID, [30.0], [0.0], T, 30.0).any()
    occ = np.zeros(GRID.shape)
    occ[10, 20] = 2.0  # log-odds: p = 0.88
    obs = occ != 0
    stereo = OccupancyGrid.from_log_odds(GRID, occ, obs)
    assert np.array_equal(np.argwhere(current_hits(GRID, [], [], T, 30.0, stereo)), [[10, 20]])


def test_a_return_now_keeps_a_free_looking_pedestrian():
    """Free evidence accumulated before a moving pedestrian arrived: one laser return of this frame in its
    footprint keeps its score."""
    det, disp, ix, iy = _scene(8.0, 110.0)
    free = np.ones(GRID.shape, bool)
    assert footprint_free(det, disp, GROUND, CAL, GRID, free, **KW)
    x, y = GRID.cell_to_world(np.array([[ix, iy]]))[0]
    free &= ~current_hits(GRID, [np.hypot(x, y)], [np.arctan2(y, x)], np.eye(3), 30.0)
    assert not footprint_free(det, disp, GROUND, CAL, GRID, free, **KW)


def test_current_hits_bad_scan_or_transform_raise_value_error_naming_them():
    """Were: IndexError for ranges and angles of different lengths; a 2x2 transform taken silently."""
    for r, a in (([1.0, 2.0, 3.0], [0.0, 1.0]), ([[1.0]], [[0.0]])):
        with pytest.raises(ValueError, match="ranges and angles"):
            current_hits(GRID, r, a, np.eye(3), 30.0)
    for T in (np.eye(2), np.full((3, 3), np.nan), np.eye(5)):
        with pytest.raises(ValueError, match="T_base_laser"):
            current_hits(GRID, [1.0], [0.0], T, 30.0)
    assert current_hits(GRID, [1.0], [0.0], np.eye(4), 30.0).sum() == 1
