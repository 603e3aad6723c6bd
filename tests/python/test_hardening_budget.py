"""Issue 13: every allocation sized by input is checked against the memory budget before it is made; the
ValueError names the argument and the bytes it would need, and ``holoscene.set_memory_limit`` raises it."""
import struct
import zlib
from contextlib import contextmanager
from types import SimpleNamespace

import cv2
import numpy as np
import pytest

import holoscene
from holoscene._validation import check_memory


@contextmanager
def memory_limit(limit):
    before = holoscene.get_memory_limit()
    holoscene.set_memory_limit(limit)
    try:
        yield
    finally:
        holoscene.set_memory_limit(before)


def _png(w, h, bit_depth=8, colour=2):
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    ihdr = struct.pack(">IIBBBBB", w, h, bit_depth, colour, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\0" * 64)) + chunk(b"IEND", b"")


def _jpeg(w, h):
    ok, buf = cv2.imencode(".jpg", np.zeros((8, 8, 3), np.uint8))
    data = bytearray(buf.tobytes())
    i = data.index(b"\xff\xc0")  # baseline frame header: length, precision, height, width
    data[i + 5:i + 9] = struct.pack(">HH", h, w)
    return bytes(data)


def test_check_memory_names_what_and_bytes_and_follows_the_knob():
    check_memory("small", 1024)
    with pytest.raises(ValueError, match=r"^thing x = 3 would need 5000000000 bytes \(4.66 GiB\), over the memory "
                                         r"limit of 4 GiB \(raise it with holoscene.set_memory_limit"):
        check_memory("thing x = 3", 5e9)
    with pytest.raises(ValueError, match="would need nan bytes"):
        check_memory("nan", float("nan"))
    with memory_limit("8G"):
        check_memory("thing", 5e9)


@pytest.mark.parametrize("reader", ["load_rgb", "load_depth", "read_image", "scenegraph_depth"])
@pytest.mark.parametrize("kind", ["png", "jpeg"])
def test_image_headers_claiming_huge_images_are_refused_before_decoding(tmp_path, reader, kind):
    from holoscene.io.images import read_image
    from holoscene.io.tum_rgbd import load_depth, load_rgb
    from holoscene.pipelines.scenegraph_indoor import _read_depth

    p = tmp_path / f"big.{kind}"
    p.write_bytes(_png(60000, 50000) if kind == "png" else _jpeg(60000, 50000))  # 3e9 pixels x 3 channels
    fn = {"load_rgb": load_rgb, "load_depth": load_depth, "read_image": read_image,
          "scenegraph_depth": lambda q: _read_depth(q, "factor", 5000.0)}[reader]
    with pytest.raises(ValueError, match=r"big\.\w+'?: its header claims 60000 x 50000 pixels, which decoded would "
                                         r"need 18000000000 bytes"):
        fn(p)


def test_decoded_size_reads_png_and_jpeg_headers():
    from holoscene.io.images import decoded_size

    for img in (np.zeros((37, 53, 3), np.uint8), np.zeros((37, 53), np.uint16), np.zeros((37, 53), np.uint8)):
        for ext in (".png", ".jpg") if img.dtype == np.uint8 else (".png",):
            ok, buf = cv2.imencode(ext, img)
            w, h, px = decoded_size(buf.tobytes())
            decoded = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED)
            assert (w, h) == (53, 37) and px == decoded.itemsize * (decoded.shape[2] if decoded.ndim == 3 else 1)
    assert decoded_size(b"GIF89a....") is None


def test_bag_compressed_image_claiming_huge_size_is_refused():
    from holoscene.io.rosbag.messages import COMPRESSED, colour_image, depth_image

    msg = SimpleNamespace(format="jpeg", data=np.frombuffer(_jpeg(60000, 50000), np.uint8))
    with pytest.raises(ValueError, match=r"topic /cam: CompressedImage: its header claims 60000 x 50000 pixels, "
                                         r"which decoded would need 18000000000 bytes"):
        colour_image(msg, COMPRESSED, "/cam")
    depth = SimpleNamespace(format="16UC1; compressedDepth png",
                            data=np.frombuffer(b"\0" * 12 + _png(60000, 50000, 16, 0), np.uint8))
    with pytest.raises(ValueError, match=r"topic /depth: compressedDepth: its header claims 60000 x 50000 pixels, "
                                         r"which decoded would need 12000000000 bytes"):
        depth_image(depth, COMPRESSED, "/depth")


def test_cast_camera_width_height_budget():
    from holoscene.sim.render import HIT_BYTES, Scene

    s = Scene()
    s.add_sphere((0, 0, 5), 1.0, 0)
    K = np.array([[100.0, 0, 50], [0, 100, 50], [0, 0, 1]])
    assert s.cast_camera(K, np.eye(4), 100, 100).shape == (100, 100)
    with pytest.raises(ValueError, match=rf"cast_camera width x height = 300000 x 200000 .* would need "
                                         rf"{300000 * 200000 * HIT_BYTES} bytes"):
        s.cast_camera(K, np.eye(4), 300000, 200000)
    with memory_limit(100 * 100 * HIT_BYTES - 1), pytest.raises(ValueError, match="100 x 100"):
        s.cast_camera(K, np.eye(4), 100, 100)


def test_sim_street_huge_image_is_a_usage_error_naming_width_and_height(tmp_path, capsys):
    from holoscene.cli import main

    out = tmp_path / "street"
    assert main(["sim", "street", "--out", str(out), "--frames", "1", "--no-progress", "--width", "300000",
                 "--height", "200000"]) == 2
    assert "300000 x 200000" in capsys.readouterr().err and list(tmp_path.iterdir()) == []


def test_context_particles_votes_budget():
    from holoscene.context import ContextConfig, ContextModel, LabelledScene, SceneObject
    from holoscene.detect.detection import Detection

    scenes = [LabelledScene(str(k), (640, 360), [SceneObject("sky", (0, 0, 640, 150 + k)),
                                                 SceneObject("road", (0, 200 + k, 640, 360))]) for k in range(20)]
    model = ContextModel.fit(scenes)
    dets = [Detection("sky", 0.8, (0, 0, 640, 160)), Detection("road", 0.8, (0, 210, 640, 360))]
    assert len(model.infer(dets).detections) == 2
    big = ContextModel(model.potentials, model.tree, ContextConfig(votes=10**8), model.image_size)
    with pytest.raises(ValueError, match=r"context NBP \(particles=100, votes=100000000, .*\): the pair product of "
                                         r"'\w+' x '\w+' \(1 x 1 particles\) would need \d+ bytes"):
        big.infer(dets)


def test_tracking_metrics_id_matrices_budget():
    from holoscene.track.metrics import FrameBoxes, hota, identity

    n = 300
    boxes = np.c_[np.arange(n) * 10.0, np.zeros(n), np.arange(n) * 10.0 + 5, np.full(n, 5.0)]
    gt, hyp = [FrameBoxes(np.arange(n), boxes)], [FrameBoxes(np.arange(n) + 1000, boxes)]
    assert identity(gt, hyp)["idf1"] == 1.0 and hota(gt, hyp)["hota"] > 0.99
    with memory_limit("1M"):  # 300 x 300 float64 = 720 KB a matrix
        with pytest.raises(ValueError, match=r"identity: 3 matrices of gt ids x hyp ids = 300 x 300 \(float64\) "
                                             r"would need 2160000 bytes"):
            identity(gt, hyp)
        with pytest.raises(ValueError, match=r"hota: 23 matrices of gt ids x hyp ids = 300 x 300 .* would need "
                                             r"16560000 bytes"):
            hota(gt, hyp)


def test_street_laser_resolution_and_occupancy_resolution_budgets():
    from holoscene.sim.street.config import LaserConfig, StreetConfig
    from holoscene.sim.street.labels import occupancy_gt
    from holoscene.sim.street.world import build_world

    assert len(LaserConfig(resolution_deg=0.5).angles()) == 361
    with pytest.raises(ValueError, match=r"laser.resolution_deg = 1e-09: 180000000001 beams over 180.0 deg would "
                                         r"need 23040000000128 bytes"):
        LaserConfig(resolution_deg=1e-9).angles()
    world = build_world(StreetConfig(frames=2))
    gt = occupancy_gt(world, [0.0, 0.1], 0.5)
    assert gt["frames"].shape[0] == 2 and gt["static"].shape == gt["frames"].shape[1:]
    with pytest.raises(ValueError, match=r"occupancy_resolution = 0.0001: ground-truth occupancy of \d+ x \d+ cells "
                                         r"x 3 grids would need \d+ bytes"):
        occupancy_gt(world, [0.0, 0.1], 1e-4)


def test_hog_pyramid_budget_names_upscale_and_min_height():
    from holoscene.detect.hog import HOGConfig, HOGPedestrianDetector

    img = np.zeros((128, 64, 3), np.uint8)
    assert HOGPedestrianDetector().detect(img) == []
    det = HOGPedestrianDetector(HOGConfig(upscale=4000.0, min_height=0.01))
    with pytest.raises(ValueError, match=r"HOG detect \(upscale=4000, min_height=0.01\): the largest pyramid level "
                                         r"of 256000 x 512000 px would need 2490368000000 bytes"):
        det.detect(img)


def _octomap_bound(m, points, origin, max_range):
    """(voxels, bytes) of the budget check of this insertion, read from its error at a 1-byte limit."""
    import re

    with memory_limit(1), pytest.raises(ValueError) as e:
        m.check_insert_cloud(points, origin, max_range)
    got = re.search(r"insert_cloud of \d+ points from sensor_origin \(up to (\d+) voxels .* would need (\d+) bytes",
                    str(e.value))
    return int(got.group(1)), int(got.group(2))


def test_octomap_insert_of_far_points_is_refused_before_inserting():
    from holoscene.grid import OctoMap3D

    m = OctoMap3D(0.1)  # 20,000 rays up to 3 km long: this aborted the process in std::bad_alloc
    far = np.random.default_rng(0).uniform(-3000, 3000, (20000, 3))
    with pytest.raises(ValueError, match=r"OctoMap3D.insert_cloud of 20000 points from sensor_origin .* voxels of "
                                         r"0.1 m .* would need \d+ bytes .* over the memory limit of 4 GiB"):
        m.insert_cloud(far, np.zeros(3))
    assert m.size == 0
    with pytest.raises(ValueError, match="would need"):
        m.check_insert_cloud(far, np.zeros(3))
    m.insert_cloud(far, np.zeros(3), max_range=2.0)  # the same cloud truncated at 2 m is small
    assert m.size > 0


@pytest.mark.parametrize("case", ["frame", "sparse", "truncated"])
def test_octomap_insert_bound_covers_what_the_tree_gets_and_follows_the_knob(case):
    from holoscene.grid import OctoMap3D

    rng = np.random.default_rng(len(case))
    origin = rng.uniform(-1, 1, 3)
    if case == "frame":  # a depth frame: rays of a 48 x 36 pinhole fan, 0.5 to 4 m deep
        v, u = np.mgrid[0:36, 0:48]
        z = rng.uniform(0.5, 4.0, u.size)
        pts = np.stack([(u.ravel() - 24) / 40 * z, (v.ravel() - 18) / 40 * z, z], 1) + origin
        max_range = 5.0
    else:
        pts, max_range = rng.uniform(-30, 30, (40, 3)), (-1.0 if case == "sparse" else 3.0)
    m = OctoMap3D(0.1)
    voxels, nbytes = _octomap_bound(m, pts, origin, max_range)
    assert m.size == 0  # a check only
    with memory_limit(nbytes - 1), pytest.raises(ValueError, match=f"would need {nbytes} bytes"):
        m.insert_cloud(pts, origin, max_range)
    assert m.size == 0
    with memory_limit(nbytes):
        m.insert_cloud(pts, origin, max_range)
    touched = len(m.free_centers()) + len(m.occupied_centers())  # finest voxels (pruned leaves expanded)
    ref = OctoMap3D(0.1)
    ref._m.insert_cloud_octomap(pts, origin, float(max_range))  # OctoMap's own insertion (the core's reference)
    assert len(ref.free_centers()) + len(ref.occupied_centers()) == touched
    assert 0 < touched <= voxels and 32 * ref.size <= nbytes  # the bound covers the voxels and the tree's nodes


def test_depth_octomapper_budget_is_checked_before_the_first_frame(tmp_path, capsys):
    from holoscene.grid.depth_octomap import DepthOctoMapper

    K = np.array([[262.0, 0, 160], [0, 262.0, 120], [0, 0, 1]])
    DepthOctoMapper(K, 320, 240, 0.05, 8, 4.0)  # the indoor pipeline's defaults
    with pytest.raises(ValueError, match=r"DepthOctoMapper \(width x height = 320 x 240, pixel_step=1, "
                                         r"max_range=40, resolution=0.002\): one frame's OctoMap3D.insert_cloud "
                                         r"of 76800 points .* would need \d+ bytes"):
        DepthOctoMapper(K, 320, 240, 0.002, 1, 40.0)
    with memory_limit("64G"):
        DepthOctoMapper(K, 320, 240, 0.01, 1, 4.0)  # the knob
