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
