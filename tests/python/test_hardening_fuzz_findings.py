"""Issue 13: what the fuzzers found (each input is also replayed from fuzz/regressions/ by the smoke test)."""
import numpy as np
import pytest

from holoscene.detect import HOGPedestrianDetector
from holoscene.sim.render import Scene


def _T(x):
    T = np.eye(4)
    T[0, 3] = x
    return T


@pytest.mark.parametrize("x", [1e308, 1e15])
def test_raycast_primitive_far_away_is_rejected_not_a_crash_in_build(x):
    s = Scene()
    s.add_box(np.eye(4), [1.0, 1.0, 1.0], 0)
    with pytest.raises(ValueError, match="within 1e12 m of the origin"):
        s.add_quad(_T(x), 3.5, 4.9, 5)  # its bounds overflowed the BVH's float boxes: segfault in build()
    with pytest.raises(ValueError, match="within 1e12 m"):
        s.add_sphere([x, 0.0, 0.0], 1.0, 0)
    assert len(s) == 1
    s.build()
    t, _ = s.cast_rays(np.array([[-5.0, 0.0, 0.0]]), np.array([[1.0, 0.0, 0.0]]), 100.0)
    assert np.isclose(np.asarray(t)[0], 4.5)


def test_hog_box_far_outside_the_image_is_valueerror():
    img = np.zeros((42, 6, 3), np.uint8)
    det = HOGPedestrianDetector()
    with pytest.raises(ValueError, match=r"boxes\[0\] must lie within 1e9 px"):
        det.detect_windows(img, np.array([[59.0, 43.7, 77.2, 1e15]]))  # RuntimeError (cv assertion) before
    with pytest.raises(ValueError, match=r"HOG crop of boxes\[0\] would need .* bytes"):
        det.detect_windows(img, np.array([[-9e8, 0.0, -8.99e8, 1e6]]))  # a crop spanning 9e8 x 1e6 px
    assert det.detect_windows(img, np.array([[-50.0, 0.0, 5.0, 40.0]])) == []  # outside: scored, not found


def test_hog_detect_around_tiny_region_is_skipped_not_cv2_error():
    det = HOGPedestrianDetector()
    img = np.zeros((500, 2, 3), np.uint8)  # a 2 px wide region resampled by 107 / 480 px: 0 px wide
    assert det.detect_around(img, np.array([[0.0, 0.0, 1.0, 480.0]])) == []  # cv2.error: !dsize.empty() before


@pytest.mark.parametrize("res", [1e308, 1e7, 5e-324, 1e-7])
def test_octomap_resolution_outside_what_octomap_represents_is_valueerror(res):
    from holoscene.grid import OctoMap3D

    # found by fuzz_octomap_insert: a 1e308 m voxel was accepted and every voxel centre came out infinite
    with pytest.raises(ValueError, match=r"resolution must be in \[1e-06, 1000000\] m"):
        OctoMap3D(res)


@pytest.mark.parametrize("res", [1e-6, 1e6])
def test_octomap_extreme_resolutions_give_finite_centres(res):
    from holoscene.grid import OctoMap3D

    m = OctoMap3D(res)
    m.insert_cloud(np.array([[1000 * res, 0.0, 0.0]]), np.zeros(3))
    for c in (m.occupied_centers(), m.free_centers()):
        assert len(c) and np.isfinite(c).all()
    np.testing.assert_allclose(m.occupied_centers()[0], [1000.5 * res, 0.5 * res, 0.5 * res], rtol=1e-5)


def test_octomap_file_with_a_resolution_outside_the_range_is_oserror(tmp_path):
    from holoscene.grid import OctoMap3D

    m = OctoMap3D(0.1)
    m.insert_cloud(np.array([[1.0, 0.0, 0.0]]), np.zeros(3))
    m.write(tmp_path / "ok.bt")
    data = (tmp_path / "ok.bt").read_bytes()
    assert b"\nres 0.1\n" in data
    (tmp_path / "huge.bt").write_bytes(data.replace(b"\nres 0.1\n", b"\nres 1e308\n"))
    with pytest.raises(OSError, match=r"huge.bt.*resolution 1e\+308 m is outside"):
        OctoMap3D.load(tmp_path / "huge.bt")


def test_octomap_insert_ray_checks_like_insert_cloud():
    from holoscene.grid import OctoMap3D

    m = OctoMap3D(0.1)  # NaN max_range meant "no limit" here but is an error for insert_cloud
    with pytest.raises(ValueError, match="max_range must not be NaN"):
        m.insert_ray(np.zeros(3), np.ones(3), float("nan"))
    with pytest.raises(ValueError, match="end must lie within"):  # OctoMap dropped the ray without a word
        m.insert_ray(np.zeros(3), np.array([5000.0, 0, 0]), -1.0)
    with pytest.raises(ValueError, match="origin must lie within"):
        m.insert_ray(np.array([0, 0, -4000.0]), np.zeros(3), -1.0)
    assert m.size == 0
    m.insert_ray(np.zeros(3), np.array([5000.0, 0, 0]), 2.0)  # cut at 2 m: only the reached part counts
    np.testing.assert_allclose(np.sort(m.free_centers()[:, 0]), 0.05 + 0.1 * np.arange(19))  # up to the 2 m voxel
    assert len(m.occupied_centers()) == 0


def test_octomap_ray_longer_than_octomaps_ray_buffer_is_valueerror():
    from holoscene.grid import OctoMap3D

    # found by fuzz_octomap_insert: OctoMap's KeyRay holds 100000 keys and only asserts; a longer ray wrote past
    # it (heap corruption, a segfault later), in OctoMap's own insertPointCloud as in ours
    a, b = np.full(3, -1600.0), np.full(3, 1600.0)
    m = OctoMap3D(0.05)  # 3 x 64,000 key steps
    for insert in (lambda: m.insert_cloud(b[None], a), lambda: m._m.insert_cloud_octomap(b[None], a, -1.0),
                   lambda: m.insert_ray(a, b)):
        with pytest.raises(ValueError, match=r"crosses 192000 voxels of 0.05 m; OctoMap casts at most 99997 a ray"):
            insert()
    assert m.size == 0
    m.insert_cloud(b[None], a, max_range=2000.0)  # cut: 3 x 23,094 steps
    coarse = OctoMap3D(0.1)  # the same ray at 0.1 m: 96,000 steps, within the buffer
    coarse.insert_cloud(b[None], a)
    coarse.insert_ray(a, b)
    assert len(coarse.occupied_centers()) == 1 and len(coarse.free_centers()) > 32000
