"""holoscene.sim.render (ray caster) and holoscene.sim.textures (shading) against analytic geometry."""
from __future__ import annotations

import numpy as np
import pytest

from holoscene.sim.render import Scene

# Camera looking along world +x from (0, 0, 1.3), OpenCV axes: x right (-y world), y down (-z world).
R_WORLD_CAM = np.array([[0, 0, 1], [-1, 0, 0], [0, -1, 0]], dtype=float)
K = np.array([[300.0, 0, 159.5], [0, 300.0, 119.5], [0, 0, 1]])


def cam_pose(x=0.0, y=0.0, z=1.3):
    T = np.eye(4)
    T[:3, :3] = R_WORLD_CAM
    T[:3, 3] = [x, y, z]
    return T


def translation(x, y, z):
    T = np.eye(4)
    T[:3, 3] = [x, y, z]
    return T


def test_box_face_depth_and_projection():
    s = Scene()
    s.add_plane([0, 0, 0], [0, 0, 1], material=1)
    box = s.add_box(translation(10, 0, 1), [2, 3, 2], material=2, object_id=7)  # front face at x = 9
    T = cam_pose()
    h = s.cast_camera(K, T, 320, 240)
    face = (h.prim_id == box) & (np.abs(h.normal[..., 0] + 1) < 1e-6)
    assert face.sum() > 2000
    np.testing.assert_allclose(h.depth[face], 9.0, rtol=1e-6)
    assert np.all(h.object_id[h.prim_id == box] == 7)
    assert np.all(h.object_id[h.prim_id == 0] == -1)
    # Every hit projects back onto its own pixel.
    valid = h.valid
    p = h.point[valid]
    pc = (np.linalg.inv(T) @ np.c_[p, np.ones(len(p))].T)[:3]
    uv = (K @ pc / pc[2])[:2]
    vv, uu = np.nonzero(valid)
    np.testing.assert_allclose(uv[0], uu, atol=1e-6)
    np.testing.assert_allclose(uv[1], vv, atol=1e-6)
    np.testing.assert_allclose(pc[2], h.depth[valid], rtol=1e-5)
    # Sky (upper rows above the box) is a miss: inf depth, -1 ids, NaN points.
    assert h.prim_id[0, 0] == -1 and np.isinf(h.depth[0, 0]) and np.isnan(h.point[0, 0]).all()


def test_ground_depth_is_analytic():
    s = Scene()
    s.add_plane([0, 0, 0], [0, 0, 1], material=0)
    h = s.cast_camera(K, cam_pose(), 320, 240)
    # A ground pixel in row v (below the horizon at cy) has depth f * height / (v - cy).
    v = np.arange(130, 240)
    np.testing.assert_allclose(h.depth[v, 50], 300.0 * 1.3 / (v - 119.5), rtol=1e-5)
    assert np.all(h.prim_id[:119] == -1)


def test_cast_rays_cylinder_and_range():
    s = Scene()
    cyl = s.add_cylinder(translation(5, 0, 0), 0.5, 2.0, material=3)
    ang = np.linspace(-0.05, 0.05, 11)
    d = np.c_[np.cos(ang), np.sin(ang), np.zeros_like(ang)]
    dist, ids = s.cast_rays([0, 0, 1.0], d, max_range=30.0)
    assert np.all(ids == cyl)
    # Analytic ray-circle distance.
    b = 5 * np.cos(ang)
    expect = b - np.sqrt(b**2 - (25 - 0.25))
    np.testing.assert_allclose(dist, expect, rtol=1e-9)
    dist, ids = s.cast_rays(np.zeros((11, 3)) + [0, 0, 1], d, max_range=4.0)
    assert np.all(ids == -1) and np.all(np.isinf(dist))


def test_bad_input_raises_value_error():
    s = Scene()
    with pytest.raises(ValueError, match="size"):
        s.add_box(np.eye(4), [1, 1], 0)
    with pytest.raises(ValueError, match="T_world_box"):
        s.add_box(np.diag([2.0, 1, 1, 1]), [1, 1, 1], 0)
    with pytest.raises(ValueError, match="radius"):
        s.add_sphere([0, 0, 0], -1, 0)
    with pytest.raises(ValueError, match="directions"):
        s.cast_rays([0, 0, 0], np.zeros((3, 2)), 10.0)
    with pytest.raises(ValueError, match="directions"):
        s.cast_rays([0, 0, 0], np.zeros((3, 3)), 10.0)
    with pytest.raises(ValueError, match="K"):
        s.cast_camera(np.eye(2), np.eye(4), 10, 10)
