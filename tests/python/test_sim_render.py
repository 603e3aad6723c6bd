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


# ---- textures and shading ---------------------------------------------------------------------------
from holoscene.sim.textures import Material, fbm3, shade, value_noise3  # noqa: E402


def test_value_noise_is_continuous_deterministic_and_spread():
    rng = np.random.default_rng(0)
    p = rng.uniform(-100, 100, (20000, 3))
    a, b = value_noise3(p, seed=3), value_noise3(p, seed=3)
    np.testing.assert_array_equal(a, b)
    assert 0.0 <= a.min() and a.max() < 1.0 and 0.12 < a.std() < 0.25
    assert np.mean(np.abs(value_noise3(p, seed=4) - a)) > 0.1  # the seed changes the field
    eps = 1e-4
    q = p + eps
    assert np.max(np.abs(value_noise3(q, seed=3) - a)) < 1e-2  # smooth (no lattice jumps)
    # Octaves below the pixel footprint fade to the mean.
    g = fbm3(p, 0, base_scale=1.0, octaves=5, footprint=np.full(len(p), 10.0))
    np.testing.assert_allclose(g, 0.5, atol=1e-6)


def test_lambert_brightness_follows_orientation_and_texture_is_not_flat():
    """Two faces of one box in the same textured material: the face turned towards the sun is brighter;
    each face carries texture (stereo needs it)."""
    s = Scene()
    T = translation(8, 0, 1.0)
    c, sn = np.cos(np.pi / 4), np.sin(np.pi / 4)
    T[:3, :3] = [[c, -sn, 0], [sn, c, 0], [0, 0, 1]]  # 45 deg: the camera sees two vertical faces
    s.add_box(T, [2, 2, 2], material=1)
    Tc = cam_pose()
    h = s.cast_camera(K, Tc, 320, 240)
    mats = {1: Material((0.6, 0.6, 0.6), "noise", scale=0.5, contrast=0.6)}
    sun = np.array([-1.0, 1.0, 0.3])  # lights the face whose normal points to -x +y
    img = shade(h, mats, K, Tc, sun=sun, ambient=0.3).astype(float).mean(axis=2)
    n = h.normal
    lit = (h.prim_id == 0) & (n[..., 1] > 0.5)
    dark = (h.prim_id == 0) & (n[..., 1] < -0.5)
    assert lit.sum() > 500 and dark.sum() > 500
    assert img[lit].mean() > 1.5 * img[dark].mean()
    assert img[lit].std() > 8.0 and img[dark].std() > 3.0
    # Sky gradient: brighter near the horizon (lower rows) than at the top.
    sky = h.prim_id < 0
    col = 5
    rows = np.nonzero(sky[:, col])[0]
    assert img[rows[0], col] < img[rows[-1], col]


def test_local_texture_moves_with_the_object():
    """A material in local coordinates looks the same after moving object and camera together."""
    mats = {1: Material((0.5, 0.4, 0.3), "noise", scale=0.4, contrast=0.7)}
    imgs = []
    for dx in (0.0, 3.7):
        s = Scene()
        s.add_box(translation(6 + dx, 0.3, 1.2), [1.5, 2.0, 1.5], material=1)
        Tc = cam_pose(x=dx)
        h = s.cast_camera(K, Tc, 160, 120)
        imgs.append(shade(h, mats, K, Tc, sun=np.array([-1.0, 0.2, 0.5])))
    assert np.abs(imgs[0].astype(int) - imgs[1].astype(int)).max() <= 1


def test_shadows_darken_the_ground_behind_a_box():
    s = Scene()
    s.add_plane([0, 0, 0], [0, 0, 1], material=0)
    s.add_box(translation(10, 0, 1.0), [1, 6, 2], material=0)
    mats = {0: Material((0.5, 0.5, 0.5), "noise", scale=1.0, contrast=0.1)}
    Tc = cam_pose(z=2.5)
    sun = np.array([1.0, 0.0, 1.0])  # sun ahead: the shadow falls towards the camera, in front of the box
    h = s.cast_camera(K, Tc, 320, 240)
    with_sh = shade(h, mats, K, Tc, scene=s, sun=sun).astype(float).mean(axis=2)
    no_sh = shade(h, mats, K, Tc, scene=None, sun=sun).astype(float).mean(axis=2)
    p = h.point
    in_shadow = (h.prim_id == 0) & (p[..., 0] > 8.0) & (p[..., 0] < 9.4) & (np.abs(p[..., 1]) < 2.5)
    far = (h.prim_id == 0) & (p[..., 0] < 7.0)
    assert in_shadow.sum() > 200
    assert with_sh[in_shadow].mean() < 0.7 * no_sh[in_shadow].mean()
    np.testing.assert_array_equal(with_sh[far], no_sh[far])


def test_shade_rejects_unknown_material():
    s = Scene()
    s.add_sphere([5, 0, 1.3], 1.0, material=9)
    h = s.cast_camera(K, cam_pose(), 320, 240)
    with pytest.raises(ValueError, match="material id 9"):
        shade(h, {}, K, cam_pose())
