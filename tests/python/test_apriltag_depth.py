"""AprilTag pose at grazing views (monocular) and the depth-assisted pose (holoscene.detect.apriltag_depth),
against renderings of known pose (holoscene.sim.tags) and a synthetic Kinect-like depth image of the tag's plane."""
import cv2
import numpy as np
import pytest

from holoscene.detect import AprilTagDetector
from holoscene.detect.apriltag_depth import fit_tag_plane
from holoscene.sim.tags import render_tag_image

K = np.array([[525.0, 0, 319.5], [0, 525.0, 239.5], [0, 0, 1]])


def _rot(v) -> np.ndarray:
    return cv2.Rodrigues(np.asarray(v, np.float64))[0]


def _errors(E: np.ndarray, T: np.ndarray) -> tuple[float, float]:
    return (float(np.linalg.norm(E[:3, 3] - T[:3, 3])),
            float(np.degrees(np.linalg.norm(cv2.Rodrigues(E[:3, :3].T @ T[:3, :3])[0]))))


def _viewed_at(view_deg: float, az: float, roll: float, t) -> np.ndarray:
    """Tag pose at ``t`` whose normal makes ``view_deg`` with the line of sight to its centre."""
    t = np.asarray(t, np.float64)
    los = t / np.linalg.norm(t)
    axis = np.cross([0.0, 0.0, 1.0], los)
    R0 = _rot(axis / np.linalg.norm(axis) * np.arccos(los[2])) if np.linalg.norm(axis) > 1e-9 else np.eye(3)
    v = np.radians(view_deg)
    T = np.eye(4)
    T[:3, :3] = R0 @ _rot([0, 0, roll]) @ _rot([v * np.cos(az), v * np.sin(az), 0])
    T[:3, 3] = t
    return T


def _kinect_depth(T: np.ndarray, seed: int) -> np.ndarray:
    """Depth of the tag's (infinite) plane at every pixel, with the indoor simulator's Kinect-like noise
    (sigma 1.425e-3 z^2, disparity quantised to 1/8 px at a 7.5 cm baseline)."""
    n, d = T[:3, 2], T[:3, 2] @ T[:3, 3]
    u, v = np.meshgrid(np.arange(640.0), np.arange(480.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        z = d / (np.stack([u, v, np.ones_like(u)], -1) @ np.linalg.inv(K).T @ n)
        z = z + np.random.default_rng(seed).normal(0, 1, z.shape) * 1.425e-3 * z ** 2
        fb = K[0, 0] * 0.075
        z = fb / (np.round(fb / z / 0.125) * 0.125)
    return np.where(np.isfinite(z) & (z > 0.4) & (z < 8.0), z, np.nan).astype(np.float32)  # the sensor's range


@pytest.mark.parametrize("az,roll", [(0.3, 0.5), (1.9, -2.0), (3.6, 1.2), (5.2, -0.4)])
def test_monocular_pose_at_75_deg_within_the_bound(az, roll):
    """Issue 9's bound (2 cm / 2 deg at 2 m) at a 75 deg viewing angle, where the 0.192 m quad is ~12 px
    across its foreshortened axis, on a blurred, noisy rendering (sigma 0.7 px, noise 2 grey levels). Before
    the template carried the background beyond the white border, such tags came out too far (by 1-4 cm)."""
    T = _viewed_at(75.0, az, roll, [0.2, -0.1, 2.0])
    img = render_tag_image("tag36h11", 7, 0.192, T, K, background=90)
    img = np.clip(cv2.GaussianBlur(img, (0, 0), 0.7) + np.random.default_rng(2).normal(0, 2, img.shape), 0, 255)
    dets = AprilTagDetector("tag36h11").detect(img.astype(np.uint8), tag_size=0.192, K=K)
    assert [d.id for d in dets] == [7]
    assert dets[0].pose_source == "monocular" and dets[0].T_cam_tag_mono is None
    t_err, r_err = _errors(dets[0].T_cam_tag, T)
    assert t_err < 0.02 and r_err < 2.0, (t_err, r_err)


def test_depth_assisted_pose_resolves_mirrored_cases():
    """Far, small tags (0.16 m at 5.5-6.5 m, 13-15 px, tilted 15-24 deg) on blurred, noisy images, drawn as
    by a search for monocular flips: there IPPE's mirrored solution reprojects as well as the true one, and the
    monocular pose takes it. The depth plane picks the other one and gives the range."""
    det = AprilTagDetector("tag36h11")
    flipped = 0
    for seed in (18, 47, 78):
        rng = np.random.default_rng(seed)
        tilt, az = np.radians(rng.uniform(5, 30)), rng.uniform(0, 2 * np.pi)
        T = np.eye(4)
        T[:3, :3] = _rot([tilt * np.cos(az), tilt * np.sin(az), 0])
        T[:3, 3] = [rng.uniform(-0.3, 0.3), rng.uniform(-0.2, 0.2), rng.uniform(5.0, 6.5)]
        img = render_tag_image("tag36h11", 3, 0.16, T, K, background=110)
        img = np.clip(cv2.GaussianBlur(img, (0, 0), 0.8) + rng.normal(0, 4, img.shape), 0, 255).astype(np.uint8)
        (mono,) = det.detect(img, tag_size=0.16, K=K)
        flipped += _errors(mono.T_cam_tag, T)[1] > 20
        (d,) = det.detect(img, tag_size=0.16, K=K, depth=_kinect_depth(T, seed=1))
        assert d.pose_source == "depth"
        np.testing.assert_allclose(d.T_cam_tag_mono, mono.T_cam_tag)  # the monocular pose is kept beside it
        t_err, r_err = _errors(d.T_cam_tag, T)
        assert r_err < 2.0 and t_err < 0.03, (seed, t_err, r_err)
    assert flipped >= 2, "these views should make the monocular pose take the mirrored solution"


def test_depth_plane_picks_the_true_one_of_two_mirrored_candidates():
    """Whichever of IPPE's two poses reprojects better, the one whose face normal agrees with the depth plane
    is kept, and its centre lies on the depth plane."""
    from holoscene.detect.apriltag_depth import depth_assisted_pose
    from holoscene.detect.apriltag_refine import pose_candidates

    T = _viewed_at(20.0, 2.0, 0.4, [0.3, 0.1, 3.0])
    img = render_tag_image("tag36h11", 4, 0.16, T, K)
    (d,) = AprilTagDetector("tag36h11").detect(img)
    cands = pose_candidates(d.homography, (1, 9), 0.16, K)
    assert len(cands) == 2 and _errors(cands[1][0], T)[1] > 20  # the second is the mirrored one
    plane = fit_tag_plane(_kinect_depth(T, seed=5), K, d.corners)
    for order in (cands, cands[::-1]):
        E, k = depth_assisted_pose(order, plane, d.homography, K)
        t_err, r_err = _errors(E, T)
        assert r_err < 1.0 and t_err < 0.02 and order[k] is order[[c[0] is cands[0][0] for c in order].index(True)]
        assert abs(plane.normal @ E[:3, 3] - plane.d) < 0.005  # the centre on the depth plane


def test_depth_assisted_pose_at_75_deg_and_its_range_needs_no_tag_size():
    """At 2 m and 75 deg the depth-assisted pose is within 1 cm; its translation comes from depth, so a wrong
    tag size (here 20 % off, which puts the monocular pose 40 cm off) leaves it within the bound."""
    T = _viewed_at(75.0, 1.0, 0.3, [-0.15, 0.1, 2.0])
    img = render_tag_image("tag36h11", 2, 0.192, T, K, background=150)
    depth = _kinect_depth(T, seed=3)
    (d,) = AprilTagDetector("tag36h11").detect(img, tag_size=0.192, K=K, depth=depth)
    assert d.pose_source == "depth"
    t_err, r_err = _errors(d.T_cam_tag, T)
    assert t_err < 0.01 and r_err < 2.0, (t_err, r_err)
    (w,) = AprilTagDetector("tag36h11").detect(img, tag_size=0.192 * 1.2, K=K, depth=depth)
    assert _errors(w.T_cam_tag_mono, T)[0] > 0.3
    assert _errors(w.T_cam_tag, T)[0] < 0.02


def test_plane_fit_drops_outliers_and_needs_depth():
    """The plane of the pixels inside the quad, robust to pixels that see past the tag; no plane (and the
    monocular pose) where the quad holds no valid depth."""
    T = _viewed_at(40.0, 0.7, 0.0, [0.0, 0.0, 1.5])
    depth = _kinect_depth(T, seed=4)
    corners = np.array([[300.0, 260.0], [340.0, 262.0], [338.0, 220.0], [302.0, 222.0]])
    depth[230:236, 310:330] = 4.0  # a wall seen through a hole
    plane = fit_tag_plane(depth, K, corners)
    assert plane is not None and plane.points > 500
    assert np.degrees(np.arccos(np.clip(plane.normal @ T[:3, 2], -1, 1))) < 1.0
    assert abs(plane.d - T[:3, 2] @ T[:3, 3]) < 0.005
    assert fit_tag_plane(np.full((480, 640), np.nan, np.float32), K, corners) is None
    img = render_tag_image("tag36h11", 2, 0.192, T, K)
    (d,) = AprilTagDetector("tag36h11").detect(img, tag_size=0.192, K=K,
                                               depth=np.zeros((480, 640), np.float32))
    assert d.pose_source == "monocular" and d.T_cam_tag_mono is None


def test_depth_argument_is_checked():
    det = AprilTagDetector("tag36h11")
    img = np.full((60, 80), 255, np.uint8)
    with pytest.raises(ValueError, match="depth needs tag_size"):
        det.detect(img, depth=np.ones((60, 80), np.float32))
    with pytest.raises(ValueError, match="depth must be"):
        det.detect(img, tag_size=0.1, K=K, depth=np.ones((60, 80), np.uint16))
    with pytest.raises(ValueError, match="depth must have"):
        det.detect(img, tag_size=0.1, K=K, depth=np.ones((61, 80), np.float32))


def test_depth_plane_normal_matches_its_covariance():
    """The inverse-depth plane fit on Kinect-like depth (2.5 m, tilted 25-60 deg): the normal errs about as its
    own covariance says (an orthogonal fit erred 2-3x its predicted sigma here), and under 1.5 deg."""
    errs, sigmas = [], []
    for seed in range(12):
        T = _viewed_at(25.0 + 3 * seed, 0.5 * seed, 0.0, [0.1, -0.1, 2.5])
        corners = (np.c_[np.array([[-1, 1], [1, 1], [1, -1], [-1, -1]]) * 0.096, np.zeros(4), np.ones(4)]
                   @ T[:3].T) @ K.T
        plane = fit_tag_plane(_kinect_depth(T, seed), K, corners[:, :2] / corners[:, 2:])
        errs.append(np.degrees(np.arccos(min(1.0, abs(plane.normal @ T[:3, 2])))))
        sigmas.append(np.degrees(np.sqrt(np.trace(plane.normal_cov))))
    ratio = np.sqrt(np.mean(np.square(errs))) / np.sqrt(np.mean(np.square(sigmas)))
    assert 0.6 < ratio < 1.6 and max(errs) < 1.5, (ratio, errs)


def test_fuse_normals_weighs_by_covariance():
    from holoscene.detect.apriltag_depth import fuse_normals

    a = np.array([0.0, 0.0, 1.0])
    b = _rot([np.radians(2.0), 0, 0]) @ a
    small, large = np.diag([1e-6, 1e-6, 0.0]), np.diag([1e-2, 1e-2, 0.0])
    half = fuse_normals(a, small, b, small)
    assert abs(np.degrees(np.arccos(half @ a)) - 1.0) < 0.01 and abs(np.degrees(np.arccos(half @ b)) - 1.0) < 0.01
    assert np.degrees(np.arccos(min(1.0, fuse_normals(a, large, b, small) @ b))) < 0.01  # depth wins
    assert np.degrees(np.arccos(min(1.0, fuse_normals(a, small, -b, large) @ a))) < 0.01  # image wins; sign free


def test_depth_fixes_the_weak_tilt_of_near_frontal_tags():
    """Near-frontal views (2-10 deg) at 2-2.5 m of a 0.15 m tag, point-sampled as the indoor simulator's
    ray-caster renders: the image's tilt is weak there (its first-order effect on the quad vanishes at 0 deg)
    and one monocular pose errs over 2 deg; with depth every pose is within 1.5 deg."""
    det = AprilTagDetector("tag36h11")
    mono, fused = [], []
    for seed in range(8):
        rng = np.random.default_rng(seed)
        T = _viewed_at(rng.uniform(2, 10), rng.uniform(0, 6.28), rng.uniform(-3, 3),
                       [rng.uniform(-0.3, 0.3), rng.uniform(-0.2, 0.2), rng.uniform(2.0, 2.5)])
        img = render_tag_image("tag36h11", 5, 0.15, T, K, background=100, area_samples=1)
        img = np.clip(img + rng.normal(0, 2, img.shape), 0, 255).astype(np.uint8)
        (d,) = det.detect(img, tag_size=0.15, K=K, depth=_kinect_depth(T, seed=seed))
        assert d.pose_source == "depth"
        mono.append(_errors(d.T_cam_tag_mono, T)[1])
        fused.append(_errors(d.T_cam_tag, T))
    assert max(mono) > 2.0, "these views should leave one monocular tilt over the bound"
    assert max(r for _, r in fused) < 1.5 and max(t for t, _ in fused) < 0.01, fused


def test_fit_tag_plane_arguments_are_checked():
    depth, quad = np.ones((60, 80)), np.array([[10, 10], [30, 10], [30, 30], [10, 30.]])
    assert fit_tag_plane(depth, K, quad) is not None  # a frontal plane at 1 m: the valid call
    for bad in (np.full((4, 2), np.nan), np.zeros((3, 2)), quad * 1e300):
        with pytest.raises(ValueError, match="corners must be"):
            fit_tag_plane(depth, K, bad)
    for bad in (np.zeros((3, 3)), np.full((3, 3), np.inf), np.eye(2)):
        with pytest.raises(ValueError, match="K must be"):
            fit_tag_plane(depth, bad, quad)
    with pytest.raises(ValueError, match="depth must be"):
        fit_tag_plane(np.ones((60, 80, 3)), K, quad)
    assert fit_tag_plane(np.full((60, 80), np.nan), K, quad) is None  # no valid depth: no plane


@pytest.mark.parametrize("tag_size", [float("nan"), float("inf"), 0.0, -0.16, "0.16"])
def test_depth_assisted_pose_bad_tag_size_raises_value_error_naming_it(tag_size):
    """A NaN/inf/non-positive/non-number tag_size raised LinAlgError (SVD did not converge) or a numpy
    ufunc error, or (negative) gave a pose."""
    from holoscene.detect.apriltag_depth import depth_assisted_pose
    from holoscene.detect.apriltag_refine import pose_candidates

    T = _viewed_at(20.0, 2.0, 0.4, [0.3, 0.1, 3.0])
    (d,) = AprilTagDetector("tag36h11").detect(render_tag_image("tag36h11", 4, 0.16, T, K))
    cands = pose_candidates(d.homography, (1, 9), 0.16, K)
    plane = fit_tag_plane(_kinect_depth(T, seed=5), K, d.corners)
    with pytest.raises(ValueError, match="tag_size"):
        depth_assisted_pose(cands, plane, d.homography, K, tag_size)


@pytest.mark.parametrize("arg, value", [
    ("homography", np.full((3, 3), np.nan)), ("homography", np.eye(2)),
    ("quad", (9, 1)), ("quad", (1, 1)), ("quad", (0, 10**5)), ("quad", (1.5, 9)), ("quad", "ab"),
    ("tag_size", float("nan")), ("tag_size", 0.0), ("tag_size", -0.16), ("tag_size", "0.16"),
    ("K", np.eye(2)), ("K", np.full((3, 3), np.nan))])
def test_pose_candidates_arguments_are_checked(arg, value):
    """Were: OpenCV assertion errors, a 75 GiB allocation (a huge quad), NaN poses (NaN homography, K or size)
    or poses from a negative size."""
    from holoscene.detect.apriltag_refine import pose_candidates

    args = {"homography": np.array([[20.0, 0, 300], [0, 20.0, 200], [0, 0, 1]]), "quad": (1, 9), "tag_size": 0.16,
            "K": K}
    assert len(pose_candidates(**args)) == 2
    args[arg] = value
    with pytest.raises(ValueError, match=arg):
        pose_candidates(**args)
