"""The C++ kernels of the ground fit, the stereo grid and OctoMap insertion against their references (the numpy
versions in holoscene.stereo.ground_reference / holoscene.grid.stereo_reference, OctoMap's own
insertPointCloud): identical results on simulated scenes and on random maps with holes, outliers and extremes."""
import math

import numpy as np
import pytest

from holoscene import _core
from holoscene.grid import OccupancyGrid, StereoCamera, StereoGridConfig, stereo_grid
from holoscene.grid import stereo as grid_stereo
from holoscene.grid import stereo_reference
from holoscene.grid.depth_octomap import DepthOctoMapper
from holoscene.grid.octomap3d import OctoMap3D
from holoscene.stereo import ground, ground_reference
from test_ground import render_road


def _maps():
    rng = np.random.default_rng(7)
    out = [render_road(seed=s, pitch_deg=p, height=hgt)[0] for s, p, hgt in ((1, 3.0, 1.3), (2, 1.0, 1.6), (3, 6.0, 1.1))]
    r = rng.uniform(-3, 70, (97, 131)).astype(np.float32)
    r[rng.random(r.shape) < 0.2] = np.nan
    r[rng.random(r.shape) < 0.02] = np.inf
    r[0, :5] = [0.5, 1.5, 2.5, -0.5, 63.5]  # ties round to even, as np.rint
    out.append(r)
    return out


@pytest.fixture
def reference_kernels(monkeypatch):
    """Run the public functions on the numpy reference kernels."""
    def use():
        monkeypatch.setattr(ground, "_K", ground_reference)
        monkeypatch.setattr(grid_stereo, "_K", stereo_reference)
    return use


@pytest.mark.parametrize("k", [0, 1, 5])
def test_v_disparity_sums_equal_numpy(k):
    for d in _maps():
        for bins in (1, 20, 129):
            c, s = _core.stereo.v_disparity_sums(d, bins, k, 0.3, 0.15)
            rc, rs = ground_reference.v_disparity_sums(d, bins, k, 0.3, 0.15)
            assert c.dtype == np.int64 and np.array_equal(c, rc)
            assert np.array_equal(s, rs)  # same summation order: bit-identical
        assert _core.stereo.max_finite(d) == ground_reference.max_finite(d)


def test_line_scoring_inliers_and_labels_equal_numpy():
    rng = np.random.default_rng(3)
    for d in _maps():
        counts, _ = ground_reference.v_disparity_sums(d, 90)
        slopes = list(rng.uniform(-0.1, 0.5, 200)) + [0.19, 0.19]  # a tie: the first wins
        intercepts = list(rng.uniform(-60, 20, 200)) + [-40.0, -40.0]
        args = (3, 2.0, 2.0, 1e-3, 10.0, 10, 4.0)
        assert _core.stereo.best_ground_line(counts, slopes, intercepts, *args) == \
            ground_reference.best_ground_line(counts, slopes, intercepts, *args)
        for slope, icpt in ((0.2, -40.0), (0.13, -20.5)):
            hor = -icpt / slope
            assert _core.stereo.count_ground_inliers(d, slope, icpt, hor, 1.25) == \
                ground_reference.count_ground_inliers(d, slope, icpt, hor, 1.25)
            assert np.array_equal(_core.stereo.label_ground_pixels(d, slope, icpt, hor, 1.0),
                                  ground_reference.label_ground_pixels(d, slope, icpt, hor, 1.0))


def test_estimate_ground_and_labels_equal_the_numpy_version(reference_kernels):
    maps = _maps()[:3]
    fast = [ground.estimate_ground(d, 700.0, 0.12, 250.0) for d in maps]
    labels = [g.label_pixels(d, 1.0) for g, d in zip(fast, maps)]
    reference_kernels()
    assert fast == [ground.estimate_ground(d, 700.0, 0.12, 250.0) for d in maps]
    assert all(np.array_equal(a, g.label_pixels(d, 1.0)) for a, g, d in zip(labels, fast, maps))


def test_kernels_reject_bad_arguments():
    d = np.zeros((10, 8), np.float32)
    with pytest.raises(ValueError, match="bins"):
        _core.stereo.v_disparity_sums(d, 0)
    with pytest.raises(ValueError, match="k must"):
        _core.stereo.v_disparity_sums(d, 5, 5)
    with pytest.raises(ValueError, match="disparity"):
        _core.stereo.label_ground_pixels(np.zeros(5, np.float32), 0.1, 0.0, 0.0, 1.0)
    with pytest.raises(ValueError, match="max_disparity"):
        ground.v_disparity(d, max_disparity=1 << 24)


def _street_frame(seed):
    """Disparity and labels of a rendered road with obstacles (render_road), labelled by its own ground fit."""
    d = render_road(seed=seed, b=0.3)[0]
    g = ground.estimate_ground(d, 700.0, 0.3, 250.0)
    cam = StereoCamera(focal=700.0, baseline=0.3, cx=320.0, cy=250.0, height=g.height, pitch=g.pitch,
                       max_range=30.0, image_width=640, x_offset=1.5)
    return d, g.label_pixels(d), cam


@pytest.mark.parametrize("seed", [11, 12])
def test_stereo_grid_equals_the_numpy_version(seed, reference_kernels):
    d, lab, cam = _street_frame(seed)
    like = OccupancyGrid(0.2, 40.0, 30.0, (-5.0, -15.0))
    cfgs = [StereoGridConfig(), StereoGridConfig(sigma_disparity=1.5, min_disparity=0.3, max_obstacle_height=1.0)]
    fast = [stereo_grid(d, lab, cam, like=like, config=c) for c in cfgs]
    assert any(np.asarray(g.log_odds()).max() > 0 for g in fast) and any(g.observed_mask().sum() > 500 for g in fast)
    reference_kernels()
    for g, c in zip(fast, cfgs):
        r = stereo_grid(d, lab, cam, like=like, config=c)
        assert np.array_equal(g.observed_mask(), r.observed_mask())
        np.testing.assert_allclose(g.log_odds(), r.log_odds(), rtol=1e-12, atol=1e-12)  # exp may differ by an ulp


def _clouds(rng, n_clouds=4):
    out = []
    for k in range(n_clouds):
        o = np.array([0.1 * k, 0.05 * k, 0.5])
        dirs = rng.normal(size=(1500, 3))
        dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
        r = np.where(rng.random(1500) < 0.2, rng.uniform(4.5, 7.0, 1500), rng.uniform(0.3, 3.9, 1500))
        out.append((o + dirs * r[:, None], o))
    return out


def _voxels(m):
    occ, free = m.occupied_centers(), m.free_centers()
    key = lambda x: x[np.lexsort(x.T)]
    return key(occ), key(free), np.sort(m.occupancy(occ)), np.sort(m.occupancy(free))


@pytest.mark.parametrize("max_range", [4.0, -1.0])
def test_octomap_insertion_equals_octomaps_own(max_range, tmp_path):
    rng = np.random.default_rng(5)
    fast, ref = OctoMap3D(0.1), OctoMap3D(0.1)
    for pts, o in _clouds(rng):
        fast.insert_cloud(pts, o, max_range)
        ref._m.insert_cloud_octomap(pts, o, max_range)
    a, b = _voxels(fast), _voxels(ref)
    assert len(a[0]) > 1000 and len(a[1]) > 10000
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    fast.insert_ray([0, 0, 0.5], [2.0, 1.0, 0.3], 4.0)  # single rays on a lazily updated tree
    ref.insert_ray([0, 0, 0.5], [2.0, 1.0, 0.3], 4.0)
    assert all(np.array_equal(x, y) for x, y in zip(_voxels(fast), _voxels(ref)))
    fast.write(tmp_path / "a.bt")
    ref.write(tmp_path / "b.bt")
    assert (tmp_path / "a.bt").read_bytes() == (tmp_path / "b.bt").read_bytes()


def test_depth_mapper_in_the_background_builds_the_same_map():
    rng = np.random.default_rng(9)
    K = np.array([[300.0, 0, 80], [0, 300.0, 60], [0, 0, 1]])
    frames = []
    for k in range(5):
        depth = rng.uniform(0.5, 4.0, (120, 160)).astype(np.float32)
        depth[rng.random(depth.shape) < 0.1] = np.nan
        T = np.eye(4)
        T[:3, 3] = [0.1 * k, 0.0, 0.0]
        frames.append((depth, T))
    maps = []
    for background in (False, True):
        m = DepthOctoMapper(K, 160, 120, 0.05, 4, 3.0, background=background)
        for depth, T in frames:
            m.add(depth, T)
            T[:3, 3] += 5.0  # the caller reuses its arrays: the mapper has its own copies
        for _, T in frames:
            T[:3, 3] -= 5.0
        maps.append(_voxels(m.finish()))
    assert len(maps[0][0]) > 100
    assert all(np.array_equal(x, y) for x, y in zip(*maps))


def test_depth_mapper_rejects_bad_frames():
    m = DepthOctoMapper(np.eye(3), 16, 12, 0.05, 4, 3.0, background=True)
    with pytest.raises(ValueError, match="depth"):
        m.add(np.zeros((5, 5)), np.eye(4))
    with pytest.raises(ValueError, match="T_world_cam"):
        m.add(np.zeros((12, 16)), np.eye(3))
    m.finish()
    with pytest.raises(ValueError, match="pixel_step"):
        DepthOctoMapper(np.eye(3), 16, 12, 0.05, 0, 3.0)
    with pytest.raises(ValueError, match="max_range"):
        DepthOctoMapper(np.eye(3), 16, 12, 0.05, 4, "far")
    with pytest.raises(ValueError, match="K must"):
        DepthOctoMapper(np.eye(2), 16, 12, 0.05, 4, 3.0)
    with pytest.raises(ValueError, match="K must be finite"):  # fx = 0: every ray at infinity
        DepthOctoMapper(np.diag([0.0, 1.0, 1.0]), 16, 12, 0.05, 4, 3.0)
    T = np.eye(4)
    T[0, 3] = np.nan
    m = DepthOctoMapper(np.eye(3), 16, 12, 0.05, 4, 3.0, background=True)
    with pytest.raises(ValueError, match="T_world_cam must be finite"):  # here, not later on the worker
        m.add(np.ones((12, 16)), T)
    m.finish()


def test_stixel_blob_median_equals_numpys():
    from holoscene.detect.stixels import _median

    rng = np.random.default_rng(1)
    for i in range(3000):
        a = rng.uniform(0.1, 80.0, int(rng.integers(1, 30))).astype(np.float32 if i % 2 else np.float64)
        if i % 5 == 0:
            a[: a.size // 2] = a[0]  # ties
        if i % 11 == 0:
            a[0] = np.nan
        got, want = _median(a), float(np.median(a))
        assert got == want or (math.isnan(got) and math.isnan(want))


def test_background_writer_writes_in_order_and_reraises(tmp_path):
    from holoscene.io.background import BackgroundWriter

    order = []
    with BackgroundWriter() as w:
        for i in range(20):
            w.submit(order.append, i)
            w.submit((tmp_path / f"{i}.txt").write_text, str(i))
    assert order == list(range(20)) and all((tmp_path / f"{i}.txt").read_text() == str(i) for i in range(20))
    w = BackgroundWriter()
    w.submit((tmp_path / "missing" / "x.txt").write_text, "x")
    with pytest.raises(OSError):
        w.close()
    with pytest.raises(ValueError, match="after close"):
        w.submit(print)
