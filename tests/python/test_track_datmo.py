"""Moving cells of the laser grid (holoscene.track.datmo) on a synthetic scene with a known moving object."""
import math
from types import SimpleNamespace

import numpy as np
import pytest

from holoscene.track.datmo import DatmoConfig, MovingCells

ANGLES = np.radians(np.linspace(-60, 60, 481))
MAX_RANGE = 50.0


def scan(centre, radius=0.6):
    """Ranges from a laser at the origin: a wall at x = 20, a disc (the moving object) at ``centre``."""
    r = np.full(len(ANGLES), np.inf)
    c, s = np.cos(ANGLES), np.sin(ANGLES)
    wall = 20.0 / c
    r = np.minimum(r, wall)
    if centre is not None:
        px, py = centre
        b = c * px + s * py
        disc = b * b - (px * px + py * py - radius * radius)
        hit = disc >= 0
        t = b[hit] - np.sqrt(disc[hit])
        r[hit] = np.minimum(r[hit], np.where(t > 0, t, np.inf))
    return r


def test_moving_object_is_flagged_kept_out_of_the_map_and_given_to_its_track():
    m = MovingCells(DatmoConfig(width_m=60, height_m=60, origin=(-10.0, -30.0)))
    for _ in range(5):                      # the empty scene first: the road in front becomes free
        m.update(scan(None), ANGLES, np.eye(3), MAX_RANGE)
    frames = []
    for k in range(12):
        centre = (10.0, -6.0 + 1.0 * k)
        track = SimpleNamespace(id=7, position=(centre[0] + 0.3, centre[1] - 0.2))
        decoy = SimpleNamespace(id=8, position=(18.0, 15.0))
        frames.append((centre, m.update(scan(centre), ANGLES, np.eye(3), MAX_RANGE, tracks=[decoy, track])))
    for centre, f in frames:
        assert f.appeared.any()
        ids = [c.track_id for c in f.clusters if c.appeared]
        assert 7 in ids and 8 not in ids
        near = [c for c in f.clusters if c.track_id == 7][0]
        assert math.dist(near.centroid, centre) < 1.0
    occ = m.static.occupied_mask(0.6)
    cells = m.static.world_to_cell(np.array([[10.0 - 0.5, -6.0 + k] for k in range(12)]))
    assert not occ[cells[:, 1], cells[:, 0]].any()              # the moving object never entered the map
    wall = m.static.world_to_cell(np.array([[20.05, y] for y in np.linspace(-10, 10, 21)]))
    assert occ[wall[:, 1], wall[:, 0]].mean() > 0.9             # the static wall did
    # the wall is never dynamic
    for _, f in frames:
        rows, cols = np.nonzero(f.dynamic)
        xy = m.static.cell_to_world(np.stack([cols, rows], 1))
        assert (np.abs(xy[:, 0] - 20.0) > 0.5).all()


def test_an_object_that_leaves_is_flagged_as_vanished():
    m = MovingCells(DatmoConfig(width_m=60, height_m=60, origin=(-10.0, -30.0)))
    for _ in range(6):                      # a parked object, mapped as static
        m.update(scan((10.0, 0.0)), ANGLES, np.eye(3), MAX_RANGE)
    f = m.update(scan(None), ANGLES, np.eye(3), MAX_RANGE)   # it drove away: its cells are seen through
    assert f.vanished.any() and not f.appeared.any()
    assert any(math.dist(c.centroid, (10.0, 0.0)) < 1.0 for c in f.clusters)


def test_bad_input():
    m = MovingCells()
    with pytest.raises(ValueError, match="ranges and angles"):
        m.update(np.ones(3), np.ones(4), np.eye(3), MAX_RANGE)
    with pytest.raises(ValueError, match="free_threshold"):
        DatmoConfig(free_threshold=0.6)
