"""ONNX detector (YOLOv5 / YOLOv8 through OpenCV DNN) on tiny hand-built models whose output is known.

Each model ignores its input up to a multiplication by zero: output = Reshape(0 * Slice(images)) + C, with C
a constant tensor of the YOLOv5 layout [1, N, 5 + nc] or the YOLOv8 layout [1, 4 + nc, N] (OpenCV 4.6 DNN
needs the output to depend on the input; 0 * x is exactly 0 for the letterboxed input in [0, 1]). So every
box, score and class after the decode is known exactly.
"""
from __future__ import annotations

import numpy as np
import pytest

onnx = pytest.importorskip("onnx")
from onnx import TensorProto, helper, numpy_helper  # noqa: E402

from holoscene.config import ConfigError  # noqa: E402
from holoscene.detect import (  # noqa: E402
    Detection,
    ONNXDetector,
    ONNXDetectorConfig,
    decode_yolo,
    letterbox,
    read_class_names,
)

S = 64  # network input side in these tests (the letterbox scale of a 200 x 100 image is 0.32)


def make_model(path, output: np.ndarray, input_size: int = S, fixed_input: bool = False):
    """An ONNX model with input images [1, 3, S, S] whose output is exactly ``output`` (float32, each axis
    after the first no longer than S). ``fixed_input``: the graph first reshapes its input to [1, 3, S, S],
    so it runs at no other input size."""
    out = np.asarray(output, np.float32)
    ends = [1] + [1] * (4 - out.ndim) + list(out.shape[1:])  # the slice [1, 1, A, B] of the input
    assert all(e <= input_size for e in ends[1:]) and len(ends) == 4
    init = [numpy_helper.from_array(np.zeros(4, np.int64), "starts"),
            numpy_helper.from_array(np.array(ends, np.int64), "ends"),
            numpy_helper.from_array(np.array(0.0, np.float32), "zero"),
            numpy_helper.from_array(np.array(out.shape, np.int64), "shape"),
            numpy_helper.from_array(out, "C")]
    first = "images"
    nodes = []
    if fixed_input:
        init.append(numpy_helper.from_array(np.array([1, 3, input_size, input_size], np.int64), "fixed"))
        nodes.append(helper.make_node("Reshape", ["images", "fixed"], ["images_fixed"]))
        first = "images_fixed"
    nodes += [helper.make_node("Slice", [first, "starts", "ends"], ["s"]),
             helper.make_node("Mul", ["s", "zero"], ["z"]),
             helper.make_node("Reshape", ["z", "shape"], ["zr"]),
             helper.make_node("Add", ["zr", "C"], ["output"])]
    graph = helper.make_graph(
        nodes, "known_output",
        [helper.make_tensor_value_info("images", TensorProto.FLOAT, [1, 3, input_size, input_size])],
        [helper.make_tensor_value_info("output", TensorProto.FLOAT, list(out.shape))], initializer=init)
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 11)], ir_version=6)
    onnx.checker.check_model(model)
    onnx.save(model, str(path))
    return str(path)


def f32(*v) -> float:
    """The float32 product of the values, as the C++ decode computes a score."""
    r = np.float32(1.0)
    for x in v:
        r = np.float32(r * np.float32(x))
    return float(r)


# A wide 200 x 100 image at S = 64: scale 0.32, resized 64 x 32, pad_x 0, pad_y 16.
# Rows: cx, cy, w, h (network-input pixels), objectness, class "cup", class "book".
V5_ROWS = np.array([
    [24, 32, 16, 16, 0.9, 0.8, 0.1],  # 0: cup 0.72, source box (50, 25, 100, 75)
    [26, 32, 16, 16, 0.8, 0.7, 0.2],  # 1: cup 0.56, IoU 0.78 with 0 -> suppressed by NMS
    [24, 32, 16, 16, 0.9, 0.1, 0.6],  # 2: book 0.54, the same box as 0 but another class -> kept
    [10, 30, 8, 8, 0.5, 0.4, 0.1],    # 3: cup 0.20 < conf 0.25 -> dropped
    [56, 20, 24, 16, 0.5, 0.5, 0.3],  # 4: cup 0.25 = conf -> kept; box (137.5, -12.5, 212.5, 37.5) clipped
    [0, 0, 0, 0, 0, 0, 0],
    [0, 0, 0, 0, 0, 0, 0],
    [0, 0, 0, 0, 0, 0, 0],
], np.float32)
V5_OUT = V5_ROWS[None]  # (1, 8, 7): 8 candidates > 7 attributes -> YOLOv5 under auto
CLASSES = ["cup", "book"]
WIDE = (200, 100)


def wide_image(value: int = 90) -> np.ndarray:
    return np.full((WIDE[1], WIDE[0], 3), value, np.uint8)


def boxes(dets):
    return [tuple(round(v, 4) for v in d.box) for d in dets]


@pytest.fixture()
def v5_model(tmp_path):
    return make_model(tmp_path / "v5.onnx", V5_OUT)


# --- the decode on its own --------------------------------------------------------------------------------

def test_letterbox_geometry_and_padding():
    img = wide_image(7)
    boxed, lb = letterbox(img, S)
    assert (lb.scale, lb.resized_width, lb.resized_height, lb.pad_x, lb.pad_y) == (0.32, 64, 32, 0, 16)
    assert boxed.shape == (S, S, 3) and boxed.dtype == np.uint8
    assert (boxed[:16] == 114).all() and (boxed[48:] == 114).all() and (boxed[16:48] == 7).all()
    tall = np.zeros((200, 100, 3), np.uint8)
    boxed, lb = letterbox(tall, S)
    assert (lb.resized_width, lb.resized_height, lb.pad_x, lb.pad_y) == (32, 64, 16, 0)
    assert (boxed[:, :16] == 114).all() and (boxed[:, 48:] == 114).all() and (boxed[:, 16:48] == 0).all()


def test_decode_v5_boxes_scores_classes_nms_threshold():
    dets = decode_yolo(V5_OUT, WIDE, input_size=S, classes=CLASSES)
    assert [d.category for d in dets] == ["cup", "book", "cup"]
    assert [d.score for d in dets] == [f32(0.9, 0.8), f32(0.9, 0.6), f32(0.5, 0.5)]
    assert boxes(dets) == [(50, 25, 100, 75), (50, 25, 100, 75), (137.5, 0, 200, 37.5)]
    assert all(d.source == "onnx" and isinstance(d, Detection) for d in dets)


def test_decode_threshold_and_iou_parameters():
    # conf is inclusive: 0.25 keeps candidate 4, just above drops it; conf 0.2 keeps candidate 3 as well.
    assert len(decode_yolo(V5_OUT, WIDE, S, conf=0.2500001)) == 2
    scores = [d.score for d in decode_yolo(V5_OUT, WIDE, S, conf=0.2)]
    assert scores == [f32(0.9, 0.8), f32(0.9, 0.6), f32(0.5, 0.5), f32(0.5, 0.4)]
    # IoU 0.78 > 0.45 suppresses candidate 1; with iou = 0.8 it stays, sorted between 0.72 and 0.54.
    dets = decode_yolo(V5_OUT, WIDE, S, iou=0.8, classes=CLASSES)
    assert [d.score for d in dets] == [f32(0.9, 0.8), f32(0.8, 0.7), f32(0.9, 0.6), f32(0.5, 0.5)]
    assert boxes(dets)[1] == (56.25, 25, 106.25, 75)
    # Without class names the category is the class id.
    assert [d.category for d in decode_yolo(V5_OUT, WIDE, S)] == ["0", "1", "0"]


def test_decode_v8_layout_on_a_tall_image():
    # A tall 100 x 200 image: scale 0.32, resized 32 x 64, pad_x 16, pad_y 0. YOLOv8: [1, 4 + nc, N].
    cols = np.zeros((10, 7), np.float32)  # N = 10 candidates, nc = 3 -> output (1, 7, 10)
    cols[0] = [32, 16, 16, 16, 0.1, 0.95, 0.2]  # "b" 0.95, source box (25, 25, 75, 75)
    cols[1] = [32, 17, 16, 16, 0.1, 0.90, 0.3]  # "b" 0.90, IoU 0.88 with 0 -> suppressed
    cols[2] = [32, 17, 16, 16, 0.7, 0.10, 0.3]  # "a" 0.70, overlaps 0 but another class -> kept
    cols[3] = [20, 60, 10, 10, 0.0, 0.0, 0.24]  # "c" 0.24 < 0.25 -> dropped
    cols[4] = [46, 60, 8, 8, 0.0, 0.0, 0.30]    # "c" 0.30, box (81.25, 175, 106.25 -> 100, 200) clipped
    out = np.ascontiguousarray(cols.T[None])
    assert out.shape == (1, 7, 10)
    dets = decode_yolo(out, (100, 200), S, classes=["a", "b", "c"])
    assert [d.category for d in dets] == ["b", "a", "c"]
    assert [d.score for d in dets] == [f32(0.95), f32(0.7), f32(0.3)]
    assert boxes(dets) == [(25, 25, 75, 75), (25, 28.125, 75, 78.125), (81.25, 175, 100, 200)]


def test_decode_layout_rule_explicit_and_ambiguous():
    # Fewer candidates than attributes: auto reads (1, 5, 7) as YOLOv8 (and finds box values where the
    # scores should be), layout="v5" reads it right.
    rows = V5_ROWS[:5][None].copy()
    with pytest.raises(ValueError, match=r"score must be in \[0, 1\]"):
        decode_yolo(rows, WIDE, S)
    assert [d.score for d in decode_yolo(rows, WIDE, S, layout="v5")] == [f32(0.9, 0.8), f32(0.9, 0.6),
                                                                          f32(0.5, 0.5)]
    square = np.zeros((1, 6, 6), np.float32)
    square[0, 0] = [24, 32, 16, 16, 0.9, 0.5]
    with pytest.raises(ValueError, match="ambiguous"):
        decode_yolo(square, WIDE, S)
    assert [d.score for d in decode_yolo(square, WIDE, S, layout="v5")] == [f32(0.9, 0.5)]


@pytest.mark.parametrize("shape", [(1, 8, 5), (1, 4, 10), (2, 8, 7), (8, 7), (1, 2, 8, 7)])
def test_decode_rejects_outputs_of_neither_layout(shape):
    with pytest.raises(ValueError, match="output"):
        decode_yolo(np.zeros(shape, np.float32), WIDE, S)


def test_decode_rejects_bad_values_and_arguments():
    with pytest.raises(ValueError, match="output must have dtype float32"):
        decode_yolo(V5_OUT.astype(np.float64), WIDE, S)
    logits = V5_OUT.copy()
    logits[0, 0, 4] = 3.0
    with pytest.raises(ValueError, match=r"objectness must be in \[0, 1\]"):
        decode_yolo(logits, WIDE, S)
    nan_box = V5_OUT.copy()
    nan_box[0, 0, 0] = np.nan
    with pytest.raises(ValueError, match="box"):
        decode_yolo(nan_box, WIDE, S)
    with pytest.raises(ConfigError, match="conf"):
        decode_yolo(V5_OUT, WIDE, S, conf=1.5)
    with pytest.raises(ConfigError, match="layout"):
        decode_yolo(V5_OUT, WIDE, S, layout="v7")
    with pytest.raises(ValueError, match="class id 1 has no name"):
        decode_yolo(V5_OUT, WIDE, S, classes=["cup"])


# --- the detector on a model --------------------------------------------------------------------------

def test_detector_v5_model_end_to_end(v5_model, tmp_path):
    names = tmp_path / "classes.txt"
    names.write_text("cup\nbook\n")
    det = ONNXDetector(v5_model, classes=names, config=ONNXDetectorConfig(input_size=S))
    assert (det.layout, det.num_classes, det.classes) == ("v5", 2, CLASSES)
    np.testing.assert_array_equal(det.forward(wide_image()), V5_OUT)
    dets = det.detect(wide_image())
    assert [d.category for d in dets] == ["cup", "book", "cup"]
    assert [d.score for d in dets] == [f32(0.9, 0.8), f32(0.9, 0.6), f32(0.5, 0.5)]
    assert boxes(dets) == [(50, 25, 100, 75), (50, 25, 100, 75), (137.5, 0, 200, 37.5)]
    assert all(d.source == "onnx" for d in dets)
    # A grey image runs too (replicated to RGB); the output does not depend on it.
    assert boxes(det.detect(np.zeros((100, 200), np.uint8))) == boxes(dets)
    # Thresholds from the config.
    strict = ONNXDetector(v5_model, CLASSES, ONNXDetectorConfig(input_size=S, conf=0.6, iou=0.8))
    assert [(d.category, d.score) for d in strict.detect(wide_image())] == [("cup", f32(0.9, 0.8))]


def test_detector_v8_model_at_the_default_input_size(tmp_path):
    # 640 x 480 image at 640: scale 1, pad_y 80. YOLOv8 (1, 4 + 2, 20).
    cols = np.zeros((20, 6), np.float32)
    cols[0] = [100, 180, 40, 20, 0.3, 0.8]   # "person" 0.8, box (80, 90, 120, 110)
    cols[1] = [300, 280, 60, 40, 0.6, 0.1]   # "car" 0.6, box (270, 180, 330, 220)
    path = make_model(tmp_path / "v8.onnx", np.ascontiguousarray(cols.T[None]), input_size=640)
    det = ONNXDetector(path, classes=["car", "person"])
    assert det.config == ONNXDetectorConfig() and det.config.input_size == 640 and det.layout == "v8"
    dets = det.detect(np.zeros((480, 640, 3), np.uint8))
    assert [(d.category, d.score) for d in dets] == [("person", f32(0.8)), ("car", f32(0.6))]
    assert boxes(dets) == [(80, 90, 120, 110), (270, 180, 330, 220)]


def test_explicit_layout_in_the_config(tmp_path):
    path = make_model(tmp_path / "few.onnx", V5_ROWS[:5][None])  # (1, 5, 7): auto reads YOLOv8, 1 class
    auto = ONNXDetector(path, ["a"], ONNXDetectorConfig(input_size=S))
    assert (auto.layout, auto.num_classes) == ("v8", 1)
    v5 = ONNXDetector(path, CLASSES, ONNXDetectorConfig(input_size=S, layout="v5"))
    assert (v5.layout, v5.num_classes) == ("v5", 2)
    assert [d.category for d in v5.detect(wide_image())] == ["cup", "book", "cup"]


def test_missing_and_garbage_model_files(tmp_path):
    missing = tmp_path / "nope.onnx"
    with pytest.raises(OSError, match="nope.onnx"):
        ONNXDetector(missing, CLASSES)
    garbage = tmp_path / "garbage.onnx"
    garbage.write_bytes(b"this is not a protobuf \x00\xff\x10" * 10)
    with pytest.raises(ValueError, match="garbage.onnx"):
        ONNXDetector(garbage, CLASSES)
    empty = tmp_path / "empty.onnx"
    empty.write_bytes(b"")
    with pytest.raises(ValueError, match="empty.onnx"):
        ONNXDetector(empty, CLASSES)


@pytest.mark.parametrize("shape", [(1, 2, 8, 7), (1, 8, 4), (1, 4, 9), (1, 6, 6)])
def test_model_whose_output_is_neither_layout(tmp_path, shape):
    path = make_model(tmp_path / "odd.onnx", np.zeros(shape, np.float32))
    with pytest.raises(ValueError, match="odd.onnx"):
        ONNXDetector(path, CLASSES, ONNXDetectorConfig(input_size=S))


def test_class_names_must_match_the_model(v5_model, tmp_path):
    with pytest.raises(ValueError, match="classes: the model .* has 2 classes, got 3 names"):
        ONNXDetector(v5_model, ["a", "b", "c"], ONNXDetectorConfig(input_size=S))
    with pytest.raises(ValueError, match="classes"):
        ONNXDetector(v5_model, [], ONNXDetectorConfig(input_size=S))
    with pytest.raises(OSError, match="missing.txt"):
        ONNXDetector(v5_model, tmp_path / "missing.txt", ONNXDetectorConfig(input_size=S))
    gap = tmp_path / "gap.txt"
    gap.write_text("cup\n\nbook\n")
    with pytest.raises(ValueError, match="line 2 is empty"):
        read_class_names(gap)


@pytest.mark.parametrize("image, message", [
    (np.zeros((100, 200, 3), np.float32), "image must have dtype uint8, got float32"),
    (np.zeros((100, 200, 4), np.uint8), r"image must have shape \(H, W\) or \(H, W, 3\), got \(100, 200, 4\)"),
    (np.zeros((100,), np.uint8), "image must have shape"),
    (np.zeros((0, 200, 3), np.uint8), "image must not be empty"),
    (np.zeros((200, 100, 3), np.uint8).transpose(1, 0, 2), "image must be C-contiguous"),
    ([[1, 2, 3]], "image must be a numpy array"),
])
def test_detect_rejects_bad_images(v5_model, image, message):
    det = ONNXDetector(v5_model, CLASSES, ONNXDetectorConfig(input_size=S))
    with pytest.raises(ValueError, match=message):
        det.detect(image)


def test_config_ranges_and_load(tmp_path):
    assert ONNXDetectorConfig().to_dict() == {"input_size": 640, "conf": 0.25, "iou": 0.45, "layout": "auto"}
    with pytest.raises(ConfigError, match="input_size: must be in \\[32, 8192\\], got 8"):
        ONNXDetectorConfig(input_size=8)
    with pytest.raises(ConfigError, match="iou"):
        ONNXDetectorConfig(iou=-0.1)
    with pytest.raises(ConfigError, match="layout"):
        ONNXDetectorConfig.from_dict({"layout": "v7"})
    p = ONNXDetectorConfig(input_size=320, conf=0.5, layout="v8").dump(tmp_path / "onnx.yaml")
    assert ONNXDetectorConfig.load(p) == ONNXDetectorConfig(input_size=320, conf=0.5, layout="v8")
    with pytest.raises(ValueError, match="config must be an ONNXDetectorConfig"):
        ONNXDetector("x.onnx", CLASSES, config={"input_size": 64})


def test_config_mirrors_the_core_struct():
    """ONNXDetectorConfig lists the C++ fields with the C++ defaults (the struct owns them)."""
    import dataclasses

    from holoscene import _core

    core = _core.detect.ONNXDetectorConfig()
    core_fields = {n for n in dir(core) if not n.startswith("_") and not callable(getattr(core, n))}
    assert {f.name for f in dataclasses.fields(ONNXDetectorConfig)} == core_fields
    py = ONNXDetectorConfig()
    for name in core_fields:
        value = getattr(py, name)
        expected = getattr(core, name)
        assert (np.float32(value) == np.float32(expected)) if isinstance(value, float) else value == expected, name


def test_model_that_does_not_run_at_input_size(tmp_path):
    path = make_model(tmp_path / "fixed.onnx", V5_OUT, fixed_input=True)
    assert ONNXDetector(path, CLASSES, ONNXDetectorConfig(input_size=S)).layout == "v5"
    with pytest.raises(ValueError, match="fixed.onnx' cannot run at input_size 96"):
        ONNXDetector(path, CLASSES, ONNXDetectorConfig(input_size=96))


def test_one_detector_shared_between_threads(v5_model):
    from concurrent.futures import ThreadPoolExecutor

    det = ONNXDetector(v5_model, CLASSES, ONNXDetectorConfig(input_size=S))
    expected = det.detect(wide_image())
    with ThreadPoolExecutor(4) as pool:
        results = list(pool.map(lambda v: det.detect(wide_image(v)), range(0, 256, 16)))
    assert all(r == expected for r in results)


def test_detect_command_with_an_onnx_model(tmp_path, capsys):
    """``holoscene detect IMG --detector onnx --model M --classes C``: the decoded box in the JSON, mapped back
    to the image; a missing --model exits 2 naming it."""
    import cv2

    from holoscene.cli import main
    from holoscene.detect import read_detections

    out = np.zeros((1, 8, 5 + 2), np.float32)  # YOLOv5: 8 candidates, 2 classes; one real box
    out[0, 0] = [32, 32, 16, 8, 0.9, 0.0, 1.0]  # class 1 ("cat"), score 0.9 x 1.0
    model = make_model(tmp_path / "m.onnx", out)
    (tmp_path / "names.txt").write_text("dog\ncat\n")
    img = tmp_path / "img.png"
    cv2.imwrite(str(img), np.full((64, 128, 3), 50, np.uint8))  # wide: letterbox scale 0.5, pad 16 rows
    dst = tmp_path / "det.json"
    assert main(["detect", str(img), "--detector", "onnx", "--model", model, "--classes",
                 str(tmp_path / "names.txt"), "--input-size", "64", "--out", str(dst)]) == 0
    (d,) = read_detections(dst)
    assert d.category == "cat" and d.source == "onnx" and d.score == pytest.approx(0.9, abs=1e-6)
    # network box centre (32, 32), 16 x 8 -> image: x (32 - 0) / 0.5 = 64, y (32 - 16) / 0.5 = 32, 32 x 16
    np.testing.assert_allclose(d.box, [48, 24, 80, 40], atol=1e-3)
    capsys.readouterr()
    assert main(["detect", str(img), "--detector", "onnx", "--out", str(tmp_path / "x.json")]) == 2
    assert "model" in capsys.readouterr().err
