"""AprilTag bitmaps and detector (libapriltag) against a cv2-warped rendering of the real bitmap."""
import cv2
import numpy as np
import pytest

from holoscene.detect import (AprilTagDetector, apriltag_bitmap, apriltag_families, apriltag_family_size,
                              tag_quad_cells)


def test_bitmap_shape_border_and_uniqueness():
    assert "tag36h11" in apriltag_families()
    assert apriltag_family_size("tag36h11") == 587
    b = apriltag_bitmap("tag36h11", 3)
    assert b.shape == (10, 10) and b.dtype == np.uint8
    ring = np.concatenate([b[0], b[-1], b[:, 0], b[:, -1]])
    assert np.all(ring == 255)
    inner = np.concatenate([b[1, 1:9], b[8, 1:9], b[1:9, 1], b[1:9, 8]])
    assert np.all(inner == 0)
    bitmaps = {apriltag_bitmap("tag36h11", i).tobytes() for i in range(50)}
    assert len(bitmaps) == 50
    assert apriltag_bitmap("tag16h5", 0).shape == (8, 8)


def test_bitmap_rejects_bad_arguments():
    with pytest.raises(ValueError, match="family"):
        apriltag_bitmap("tag99h9", 0)
    with pytest.raises(ValueError, match="tag_id"):
        apriltag_bitmap("tag36h11", 10_000)
    with pytest.raises(ValueError, match="tag_id"):
        apriltag_bitmap("tag36h11", 1.5)


@pytest.mark.parametrize("tag_id,angle", [(0, 0.0), (17, 25.0), (586, -60.0)])
def test_detector_finds_warped_tag(tag_id, angle):
    s = 14
    big = cv2.resize(apriltag_bitmap("tag36h11", tag_id), None, fx=s, fy=s, interpolation=cv2.INTER_NEAREST)
    n = big.shape[0]
    # Source square -> a rotated, perspective-distorted quad in a 480x640 image.
    src = np.array([[0, 0], [n, 0], [n, n], [0, n]], np.float32) - 0.5
    a = np.deg2rad(angle)
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    dst = (src - n / 2) @ R.T * np.array([1.0, 0.8]) + np.array([320, 240])
    dst[1] += [10, -8]  # perspective
    H = cv2.getPerspectiveTransform(src, dst.astype(np.float32))
    img = np.full((480, 640), 90, np.uint8)
    cv2.warpPerspective(big, H, (640, 480), dst=img, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_TRANSPARENT)
    dets = AprilTagDetector("tag36h11").detect(img)
    assert len(dets) == 1
    d = dets[0]
    assert d.id == tag_id and d.hamming == 0 and d.family == "tag36h11"
    lo, hi = s - 0.5, 9 * s - 0.5
    ideal = np.array([[lo, hi], [hi, hi], [hi, lo], [lo, lo]], np.float64)  # BL, BR, TR, TL of the tag
    expected = cv2.perspectiveTransform(ideal[None], H)[0]
    assert d.corners.shape == (4, 2)
    np.testing.assert_allclose(d.corners, expected, atol=1.0)
    np.testing.assert_allclose(d.center, cv2.perspectiveTransform(np.array([[[(lo + hi) / 2] * 2]]), H)[0, 0],
                               atol=1.0)


def test_detector_validates_input():
    det = AprilTagDetector()
    assert det.detect(np.full((100, 100), 255, np.uint8)) == []
    with pytest.raises(ValueError, match="dtype"):
        det.detect(np.zeros((100, 100), np.float32))
    with pytest.raises(ValueError, match="contiguous"):
        det.detect(np.zeros((100, 200), np.uint8)[:, ::2])
    with pytest.raises(ValueError, match="shape"):
        det.detect(np.zeros((100, 100, 4), np.uint8))
    with pytest.raises(ValueError):
        AprilTagDetector("nope")
    with pytest.raises(ValueError, match="max_hamming"):
        AprilTagDetector(max_hamming=7)
    img = np.full((100, 100), 255, np.uint8)
    with pytest.raises(ValueError, match="both"):
        det.detect(img, tag_size=0.1)
    with pytest.raises(ValueError, match="K"):
        det.detect(img, tag_size=0.1, K=np.eye(2))
    with pytest.raises(ValueError, match="tag_size"):
        det.detect(img, tag_size=-1.0, K=np.eye(3))


def test_bitmaps_decode_to_the_same_ids_with_opencv_aruco():
    """Independent peer: OpenCV's own AprilTag 36h11 dictionary reads our bitmaps as the same ids, and both
    detectors agree on the four corners (as a set; the two libraries start the corner list differently)."""
    aruco = cv2.aruco
    peer = aruco.ArucoDetector(aruco.getPredefinedDictionary(aruco.DICT_APRILTAG_36h11), aruco.DetectorParameters())
    ours = AprilTagDetector("tag36h11")
    for tag_id in (0, 5, 123, 400, 586):
        img = np.full((360, 360), 255, np.uint8)
        img[80:280, 80:280] = cv2.resize(apriltag_bitmap("tag36h11", tag_id), (200, 200),
                                         interpolation=cv2.INTER_NEAREST)
        corners, ids, _ = peer.detectMarkers(img)
        assert ids is not None and ids.ravel().tolist() == [tag_id]
        d = ours.detect(img)
        assert [x.id for x in d] == [tag_id]
        dist = np.linalg.norm(d[0].corners[:, None, :] - corners[0][0][None, :, :], axis=2)
        assert np.sort(dist.min(axis=1)).max() <= 1.0 and sorted(dist.argmin(axis=1)) == [0, 1, 2, 3]


def test_indoor_tags_pipeline_on_a_tum_sequence_without_ground_truth(tmp_path):
    """holoscene.pipelines.indoor_tags on a plain TUM RGB-D directory (no gt/): one tags/<t>.json per frame
    with the detections, object_id null, no evaluation."""
    import json

    from holoscene.io.tum_rgbd import Intrinsics, TumRgbdWriter
    from holoscene.pipelines import run_indoor_tags

    big = cv2.resize(apriltag_bitmap("tag36h11", 42), None, fx=12, fy=12, interpolation=cv2.INTER_NEAREST)
    seq = tmp_path / "seq"
    with TumRgbdWriter(seq, Intrinsics(width=320, height=240)) as w:
        for k, x0 in enumerate((40, 150)):
            grey = np.full((240, 320), 120, np.uint8)
            grey[60:180, x0:x0 + 120] = big
            w.add_frame(10.0 + k, np.repeat(grey[:, :, None], 3, axis=2), np.ones((240, 320), np.float32), None)
        w.add_frame(12.0, np.full((240, 320, 3), 120, np.uint8), np.ones((240, 320), np.float32), None)
    res = run_indoor_tags(seq, tmp_path / "out")
    assert res.family == "tag36h11" and res.evaluation is None
    assert res.timestamps == ["10.000000", "11.000000", "12.000000"]
    assert [[d.id for d in f] for f in res.detections] == [[42], [42], []]
    for name, x0 in zip(res.timestamps, (40, 150)):
        (rec,) = json.loads((tmp_path / "out" / "tags" / f"{name}.json").read_text())
        assert rec["id"] == 42 and rec["object_id"] is None and rec["hamming"] == 0
        np.testing.assert_allclose(rec["center"], [x0 + 59.5, 119.5], atol=1.0)
        assert len(rec["corners"]) == 4
    assert json.loads((tmp_path / "out" / "tags" / "12.000000.json").read_text()) == []
    summary = json.loads((tmp_path / "out" / "tags" / "summary.json").read_text())
    assert summary == {"family": "tag36h11", "frames": 3, "detections": 2, "evaluation": None}
    assert not (seq / "tags").exists()  # out_dir given: nothing written into the sequence


def test_tags_command_writes_detections_and_the_config_used(tmp_path, capsys):
    """``holoscene tags SEQ`` on a simulated sequence: detections per frame, recall against the GT, the
    detector config next to the outputs (and it loads back); a bad config value exits 2 naming the key."""
    import json

    from holoscene.cli import main
    from holoscene.detect.apriltag import AprilTagDetectorConfig

    seq = tmp_path / "seq"
    assert main(["sim", "indoor", "--frames", "4", "--seed", "3", "--out", str(seq), "--no-progress"]) == 0
    capsys.readouterr()
    assert main(["tags", str(seq), "--out", str(tmp_path / "o"), "--max-hamming", "0"]) == 0
    out = capsys.readouterr().out
    summary = json.loads((tmp_path / "o" / "tags" / "summary.json").read_text())
    assert summary["frames"] == 4 and summary["evaluation"] is not None
    assert f"recall {summary['evaluation']['recall']:.3f}" in out
    used = AprilTagDetectorConfig.load(tmp_path / "o" / "tags" / "detector_config.yaml")
    assert used == AprilTagDetectorConfig(max_hamming=0)
    bad = tmp_path / "bad.yaml"
    bad.write_text("quad_decimate: fast\n")
    assert main(["tags", str(seq), "--config", str(bad)]) == 2
    assert "bad.yaml: quad_decimate: expected a number, got 'fast'" in capsys.readouterr().err


def _rot(rx: float, ry: float, rz: float) -> np.ndarray:
    R, _ = cv2.Rodrigues(np.array([rx, ry, rz], np.float64))
    return R


@pytest.mark.parametrize("family", ["tag36h11", "tagStandard41h12"])
@pytest.mark.parametrize("angles", [(0.35, -0.25, 0.6), (-0.5, 0.4, -1.2), (0.0, 0.0, 0.0), (0.08, -0.1, 2.5)])
def test_pose_of_a_rendered_tag_at_2m(family, angles):
    """Issue 9's target: the tag pose within 2 cm / 2 deg at 2 m (tag 0.2 m, 525 px focal length), also facing
    the camera squarely, where four corners leave the tilt ill-conditioned (0.2 px of corner error is ~4 deg at
    52 px): the sub-pixel refinement fits the whole bitmap and all grid corners."""
    from holoscene.sim.tags import render_tag_image

    K = np.array([[525.0, 0, 319.5], [0, 525.0, 239.5], [0, 0, 1]])
    T = np.eye(4)
    T[:3, :3] = _rot(*angles)
    T[:3, 3] = [0.15, -0.1, 2.0]
    img = render_tag_image(family, 5, 0.2, T, K)
    img = np.clip(cv2.GaussianBlur(img, (0, 0), 0.7) + np.random.default_rng(1).normal(0, 2, img.shape), 0, 255)
    dets = AprilTagDetector(family).detect(img.astype(np.uint8), tag_size=0.2, K=K)
    assert [d.id for d in dets] == [5]
    est = dets[0].T_cam_tag
    t_err = np.linalg.norm(est[:3, 3] - T[:3, 3])
    r_err = np.degrees(np.linalg.norm(cv2.Rodrigues(est[:3, :3].T @ T[:3, :3])[0]))
    assert t_err < 0.02 and r_err < 2.0, (t_err, r_err)
    assert dets[0].reprojection_px is not None and dets[0].reprojection_px < 0.5


@pytest.mark.parametrize("family", ["tag36h11", "tagStandard41h12"])
def test_corners_sit_on_the_true_projection(family):
    """Corners in OpenCV's pixel convention (pixel centres at integers, as K): libapriltag's own fit within
    0.5 px with no systematic offset (it reports +0.5 px, shifted in the core), the sub-pixel alignment within
    0.1 px."""
    from holoscene.sim.tags import render_tag_image

    K = np.array([[525.0, 0, 319.5], [0, 525.0, 239.5], [0, 0, 1]])
    errs = {False: [], True: []}
    for k, angles in enumerate([(0.3, 0.2, 0.4), (-0.6, 0.1, -2.0), (0.1, -0.5, 1.0), (0.0, 0.0, 0.3)]):
        T = np.eye(4)
        T[:3, :3] = _rot(*angles)
        T[:3, 3] = [0.1 * k - 0.15, 0.05, 1.2 + 0.3 * k]
        img = render_tag_image(family, 3, 0.2, T, K)
        s = 0.1
        obj = np.array([[-s, s, 0], [s, s, 0], [s, -s, 0], [-s, -s, 0]])  # ideal corners (-1, 1), (1, 1), ...
        uv = (obj @ T[:3, :3].T + T[:3, 3]) @ K.T
        truth = uv[:, :2] / uv[:, 2:]
        for sub in (False, True):
            (d,) = AprilTagDetector(family, subpixel=sub).detect(img)
            errs[sub].append(d.corners - truth)
    raw, fine = np.array(errs[False]).reshape(-1, 2), np.array(errs[True]).reshape(-1, 2)
    assert np.abs(raw).max() < 0.5 and np.linalg.norm(raw.mean(axis=0)) < 0.15, raw
    assert np.abs(fine).max() < 0.1, fine


def test_refinement_keeps_libapriltags_fit_when_the_alignment_fails():
    """ECC on an image that holds no tag at the given place cannot align: the input homography is kept
    (aligned False), and a pose still comes from it."""
    from holoscene.detect.apriltag_refine import refine_tag

    rng = np.random.default_rng(0)
    img = rng.integers(0, 256, (240, 320), dtype=np.uint8)
    H = np.array([[30.0, 0, 160], [0, 30.0, 120], [0, 0, 1]])
    K = np.array([[300.0, 0, 159.5], [0, 300.0, 119.5], [0, 0, 1]])
    r = refine_tag(img, apriltag_bitmap("tag36h11", 0), tag_quad_cells("tag36h11"), H, 0.2, K)
    assert not r.aligned
    np.testing.assert_allclose(r.corners, [[130, 150], [190, 150], [190, 90], [130, 90]])
    assert r.T_cam_tag is not None and abs(r.T_cam_tag[2, 3] - 1.0) < 1e-6  # 60 px quad of 0.2 m at f 300


def test_quad_cells_match_the_families_geometry():
    assert tag_quad_cells("tag36h11") == (1, 9)
    assert tag_quad_cells("tagStandard41h12") == (2, 7)
    with pytest.raises(ValueError, match="family"):
        tag_quad_cells("tag99h9")


def test_detect_command_on_a_tag_image(tmp_path, capsys):
    """``holoscene detect IMG --detector apriltag``: JSON of the common Detection type (tag id, pose), an
    overlay PNG and the config beside it; bad arguments exit 2 naming them."""
    from holoscene.cli import main
    from holoscene.detect import read_detections
    from holoscene.sim.tags import render_tag_image

    K = np.array([[525.0, 0, 319.5], [0, 525.0, 239.5], [0, 0, 1]])
    T = np.eye(4)
    T[:3, :3] = _rot(0.4, -0.3, 0.2)
    T[:3, 3] = [0.1, 0.05, 2.0]
    img = tmp_path / "tag.png"
    cv2.imwrite(str(img), render_tag_image("tag36h11", 9, 0.2, T, K))
    out = tmp_path / "det.json"
    assert main(["detect", str(img), "--detector", "apriltag", "--out", str(out), "--tag-size", "0.2",
                 "--focal", "525"]) == 0
    (d,) = read_detections(out)
    assert d.category == "apriltag" and d.tag_id == 9 and d.source == "apriltag" and 0.5 < d.score <= 1.0
    assert np.linalg.norm(d.T_camera_tag[:3, 3] - T[:3, 3]) < 0.02
    assert cv2.imread(str(tmp_path / "det.png")).shape == (480, 640, 3)
    assert (tmp_path / "det.config.yaml").is_file()
    capsys.readouterr()
    assert main(["detect", str(img), "--out", str(tmp_path / "x.json"), "--tag-size", "0.2"]) == 2
    assert "tag_size" in capsys.readouterr().err
    assert main(["detect", str(tmp_path / "nope.png"), "--out", str(tmp_path / "x.json")]) == 2
    assert "cannot read image" in capsys.readouterr().err
    assert main(["detect", str(img), "--out", str(tmp_path / "x.txt")]) == 2
    assert "out must be a .json" in capsys.readouterr().err
