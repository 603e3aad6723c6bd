"""Issue 13 regressions: malformed files give ValueError/OSError naming the file and the field (no
TypeError, cv2.error, RecursionError or UnicodeDecodeError traceback), and readers/writers reject what
would be read back as something else (no silent wrong results)."""
import json
import struct
import zlib

import numpy as np
import pytest
import yaml

from holoscene.io import CarmenWriter, read_carmen, read_disparity, read_map_server, read_tum, write_map_server, write_tum
from holoscene.scenegraph import SceneGraph
from holoscene.stereo import SGM


def _png(w, h, bit_depth=16, payload=b"\0" * 64):
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    ihdr = struct.pack(">IIBBBBB", w, h, bit_depth, 0, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(payload)) + chunk(b"IEND", b"")


@pytest.mark.parametrize("size", [(100000, 100000), (2**31 - 1, 2)])
def test_png_header_claiming_huge_image(tmp_path, size):
    p = tmp_path / "d.png"
    p.write_bytes(_png(*size))
    with pytest.raises((ValueError, OSError), match="d.png"):
        read_disparity(p)


def test_png_over_opencv_pixel_limit_is_oserror(tmp_path):
    import holoscene

    p = tmp_path / "d.png"
    p.write_bytes(_png(40000, 40000))  # 1.6e9 pixels: over OpenCV's limit (cv2.error before)
    before = holoscene.get_memory_limit()
    holoscene.set_memory_limit("64G")  # let it reach OpenCV
    try:
        with pytest.raises(OSError, match="cannot decode PNG"):
            read_disparity(p)
    finally:
        holoscene.set_memory_limit(before)


@pytest.mark.parametrize("command", ["laser-map", "stereo"])
def test_malformed_yaml_given_to_config_is_a_usage_error(tmp_path, capsys, command):
    from holoscene.cli import main

    p = tmp_path / "bad.yaml"  # a yaml ScannerError traceback before
    p.write_text("odometry: [1, 2\n  mode: :\n")
    args = {"laser-map": ["laser-map", "log.carmen"], "stereo": ["stereo", "l.png", "r.png"]}[command]
    assert main([*args, "--out", str(tmp_path / "out"), "--config", str(p)]) == 2
    err = capsys.readouterr().err
    assert "bad.yaml: not valid YAML at line 2, column 7" in err and "Traceback" not in err
    assert sorted(q.name for q in tmp_path.iterdir()) == ["bad.yaml"]


def test_malformed_yaml_config_names_file_and_position(tmp_path):
    from holoscene.pipelines.laser_map import LaserMapConfig

    p = tmp_path / "bad.yaml"
    p.write_text("odometry: [1, 2\n  mode: :\n")
    with pytest.raises(ValueError, match=r"bad.yaml: not valid YAML at line"):
        LaserMapConfig.load(p)


@pytest.fixture
def mapdir(tmp_path):
    cells = np.full((4, 5), -1, np.int8)
    cells[0, 0], cells[1, 1] = 1, 0
    write_map_server(tmp_path, cells, 0.1, (0, 0, 0))
    return tmp_path


@pytest.mark.parametrize("key,value,match", [
    ("image", 5, "image must be a non-empty string"),
    ("image", "", "image must be a non-empty string"),
    ("image", None, "image must be a non-empty string"),
    ("resolution", [1], "resolution must be a number"),
    ("resolution", -1, "resolution must be > 0"),
    ("resolution", 0, "resolution must be > 0"),
    ("resolution", float("nan"), "resolution must be finite"),
    ("resolution", float("inf"), "resolution must be finite"),
    ("origin", 5, "origin must be"),
    ("origin", [1, 2], "origin must be"),
    ("origin", [1, "a", 0], "origin must be"),
    ("resolution", None, "resolution must be a number"),
    ("origin", None, "origin must be"),
    ("negate", None, "negate must be a number"),
    ("free_thresh", None, "free_thresh must be a number"),
    ("negate", 7, "negate must be 0 or 1"),
    ("occupied_thresh", float("nan"), "occupied_thresh must be finite"),
    ("free_thresh", 0.9, "thresholds must satisfy"),
])
def test_map_server_yaml_fields(mapdir, key, value, match):
    meta = yaml.safe_load((mapdir / "map.yaml").read_text())
    meta[key] = value
    (mapdir / "map.yaml").write_text(yaml.safe_dump(meta))
    with pytest.raises(ValueError, match=f"map.yaml: {match}"):
        read_map_server(mapdir / "map.yaml")


@pytest.mark.parametrize("key", ["image", "resolution", "origin"])
def test_map_server_yaml_missing_field(mapdir, key):
    meta = yaml.safe_load((mapdir / "map.yaml").read_text())
    del meta[key]
    (mapdir / "map.yaml").write_text(yaml.safe_dump(meta))
    with pytest.raises(ValueError, match=f"map.yaml: missing field '{key}'"):
        read_map_server(mapdir / "map.yaml")


def test_map_server_yaml_syntax_error(mapdir):
    (mapdir / "map.yaml").write_text("image: [map.pgm\n")
    with pytest.raises(ValueError, match="map.yaml: not valid YAML"):
        read_map_server(mapdir / "map.yaml")


@pytest.mark.parametrize("header", [b"P5\n-1 10\n255\n", b"P5\n0 0\n255\n", b"P5\n5 0\n255\n"])
def test_pgm_non_positive_size(mapdir, header):
    (mapdir / "map.pgm").write_bytes(header + b"\0" * 40)
    with pytest.raises(ValueError, match="width and height must be positive"):
        read_map_server(mapdir / "map.yaml")


def _graph_doc(yaw=0.0, n_chain=0, cycle=False):
    objects = [{"id": f"o{i}", "category": "box", "box": {"center": [0, 0, 0.5 + i], "size": [1, 1, 1], "yaw": yaw}}
               for i in range(max(1, n_chain))]
    rels = [{"source": f"o{i + 1}", "target": f"o{i}", "type": "support"} for i in range(n_chain - 1)]
    if cycle:
        rels.append({"source": "o0", "target": f"o{n_chain - 1}", "type": "support"})
    return {"format": "holoscene.scene_graph", "version": 1, "rooms": [], "objects": objects, "relations": rels}


@pytest.mark.parametrize("yaw", [None, [1.0], {"a": 1}, "1.5", True])
def test_scene_graph_bad_yaw(yaw):
    with pytest.raises(ValueError, match=r"objects\[0\].box.yaw: expected a number"):
        SceneGraph.from_dict(_graph_doc(yaw))


@pytest.mark.parametrize("text", [5, None, 1.5])
def test_scene_graph_from_json_non_text(text):
    with pytest.raises(ValueError, match="text must be JSON"):
        SceneGraph.from_json(text)


def test_scene_graph_json_nested_5000_deep():
    with pytest.raises(ValueError, match="nested too deeply"):
        SceneGraph.from_json("[" * 5000 + "]" * 5000)


def test_scene_graph_long_support_chain_validates_iteratively():
    g = SceneGraph.from_json(json.dumps(_graph_doc(n_chain=1200)))  # RecursionError before
    assert len(g.relations) == 1199
    with pytest.raises(ValueError, match="support relations form a cycle: .*o0 -> o1199"):
        SceneGraph.from_dict(_graph_doc(n_chain=1200, cycle=True))


def test_octomap_non_utf8_header_is_oserror_with_path(tmp_path):
    from holoscene.grid import OctoMap3D

    m = OctoMap3D(0.1)
    m.insert_cloud(np.array([[1.0, 0.0, 0.0]]), np.zeros(3))
    m.write(tmp_path / "ok.bt")
    head, data = (tmp_path / "ok.bt").read_bytes().split(b"data\n", 1)
    (tmp_path / "bad.bt").write_bytes(head.replace(b"res", b"r\xffes") + b"data\n" + data)
    with pytest.raises(OSError, match="bad.bt"):
        OctoMap3D.load(tmp_path / "bad.bt")


_SCAN = "FLASER 3 1 1 1 0 0 0 0 0 0 1.0 host 1.0\n"


@pytest.mark.parametrize("param,value", [
    ("robot_front_laser_fov", "nan"), ("robot_front_laser_fov", "-90"), ("robot_front_laser_fov", "inf"),
    ("robot_front_laser_max", "0"), ("robot_front_laser_max", "nan"), ("robot_front_laser_max", "-3"),
])
def test_carmen_bad_params_name_the_param(tmp_path, param, value):
    p = tmp_path / "c.log"
    p.write_text(f"PARAM {param} {value}\n" + _SCAN)
    with pytest.raises(ValueError, match=f"c.log.*PARAM {param} must be"):
        read_carmen(p)


@pytest.mark.parametrize("kw,match", [
    ({"host": "a b"}, "host must be"), ({"host": ""}, "host must be"),
    ({"laser_pose": (float("nan"), 0, 0)}, "laser_pose must be finite"),
    ({"odom_pose": (0, float("inf"), 0)}, "odom_pose must be finite"),
    ({"timestamp": float("inf")}, "timestamp must be finite"),
    ({"logger_timestamp": float("nan")}, "logger_timestamp must be finite"),
])
def test_carmen_writer_rejects_what_its_reader_rejects(kw, match):
    args = {"ranges": [1.0, 2.0], "laser_pose": (0, 0, 0), "odom_pose": (0, 0, 0), "timestamp": 1.0, **kw}
    w = CarmenWriter()
    with pytest.raises(ValueError, match=match):
        w.flaser(**args)
    assert w.text() == ""


def test_tum_huge_quaternion_is_normalised_not_identity(tmp_path):
    p = tmp_path / "q.tum"
    p.write_text("0 0 0 0 1e200 0 0 1e200\n")
    _, T = read_tum(p)
    c = np.sqrt(0.5)  # 90 degrees about x
    np.testing.assert_allclose(T[0, :3, :3], [[1, 0, 0], [0, 0, -1], [0, 1, 0]], atol=1e-12)
    assert c > 0


@pytest.mark.parametrize("scale", [2.0, -1.0])
def test_write_tum_rejects_non_rigid(tmp_path, scale):
    T = np.eye(4)
    T[0, 0] = scale
    with pytest.raises(ValueError, match="pose must be rigid"):
        write_tum(tmp_path / "w.tum", [0.0], [T])
    assert not (tmp_path / "w.tum").exists()


def test_sgm_median_one_rejected():
    with pytest.raises(ValueError, match="median: must be 0, 3 or 5, got 1"):
        SGM(median=1)


def test_pfm_of_one_row_with_invalid_pixels_reads(tmp_path):
    from holoscene.io import write_disparity

    d = np.array([[1.5, np.nan, 3.0]], np.float32)  # found by the property test: "destination is read-only"
    write_disparity(tmp_path / "d.pfm", d)
    np.testing.assert_array_equal(read_disparity(tmp_path / "d.pfm"), d)


@pytest.mark.parametrize("reader", ["disparity", "image"])
def test_png_chunk_claiming_4gb_is_rejected_before_opencv(tmp_path, reader):
    from holoscene.io import read_image

    p = tmp_path / "d.png"  # found by fuzz/fuzz_kitti_png.py: OpenCV took a minute and 4 GB on these 20 bytes
    p.write_bytes(b"\x89PNG\r\n\x1a\n\xff\xff=\x00IEND\xaeD.")
    with pytest.raises(OSError, match="d.png.*torn"):
        read_disparity(p) if reader == "disparity" else read_image(p)


def test_png_chunk_longer_than_the_file(tmp_path):
    p = tmp_path / "d.png"
    p.write_bytes(_png(4, 4)[:33] + b"\xff\xff=\x00IDAT" + b"\0" * 16)
    with pytest.raises(OSError, match="chunk b'IDAT' at byte 33 claims 4294917376 bytes"):
        read_disparity(p)


def test_octomap_truncated_anywhere_in_the_data_is_oserror(tmp_path):
    from holoscene.grid import OctoMap3D

    m = OctoMap3D(0.1)  # found under ASan: a truncated file could load when uninitialised bytes looked valid
    m.insert_cloud(np.random.default_rng(5).uniform(-2, 2, (200, 3)), np.zeros(3))
    m.write(tmp_path / "ok.bt")
    data = (tmp_path / "ok.bt").read_bytes()
    start = data.index(b"data\n") + 5
    for cut in range(start + 1, len(data), max(1, (len(data) - start) // 40)):
        (tmp_path / "cut.bt").write_bytes(data[:cut])
        with pytest.raises(OSError, match="truncated or corrupt"):
            OctoMap3D.load(tmp_path / "cut.bt")
