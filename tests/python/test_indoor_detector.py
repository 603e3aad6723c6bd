"""``holoscene indoor --model M.onnx``: an ONNX detector as the indoor pipeline's detection source. The model is
built in the test (test_onnx_detector.make_model: its output is a known constant), so the boxes it puts on the
frame are two GT objects of a static simulated view; the graph must hold exactly those objects."""
from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from test_onnx_detector import make_model, onnx  # noqa: F401  (onnx: the test dependency, checked there)

from holoscene.cli import main
from holoscene.pipelines.eval_scenegraph import restrict_graph
from holoscene.pipelines.indoor_detector import IndoorDetectorConfig, build_detector, model_class_names
from holoscene.scenegraph.evaluate import evaluate_graph
from holoscene.scenegraph.model import SceneGraph
from holoscene.sim.indoor import generate_indoor

S = 64  # network input: a 640 x 480 frame is letterboxed at scale 0.1, 64 x 48, pad_y 8
FRAMES = 6


@pytest.fixture(scope="module")
def static_seq(tmp_path_factory):
    """An office seen FRAMES times from the first pose (the model's output does not depend on the image), no
    detections/ folder, and the two GT objects the model will report."""
    root = tmp_path_factory.mktemp("indoordet")
    generate_indoor(root / "sim", ["office"], FRAMES, seed=23, progress=False)
    seq = root / "seq"
    shutil.copytree(root / "sim", seq)
    shutil.rmtree(seq / "detections")
    rgb, depth = sorted((seq / "rgb").glob("*.png")), sorted((seq / "depth").glob("*.png"))
    for r, d in zip(rgb[1:], depth[1:]):
        shutil.copy(rgb[0], r)
        shutil.copy(depth[0], d)
    lines = (seq / "groundtruth.txt").read_text().splitlines()
    head, rows = [ln for ln in lines if ln.startswith("#")], [ln.split() for ln in lines if not ln.startswith("#")]
    (seq / "groundtruth.txt").write_text("\n".join(head + [" ".join([r[0]] + rows[0][1:]) for r in rows]) + "\n")
    gt2d = json.loads((seq / "gt" / "boxes2d" / f"{rgb[0].stem}.json").read_text())
    clear = [g for g in gt2d if g["occlusion"] < 0.2 and g["truncation"] < 0.1 and g["visible_pixels"] > 4000]
    picked = list({g["category"]: g for g in sorted(clear, key=lambda g: -g["visible_pixels"])}.values())[:2]
    assert len(picked) == 2, gt2d
    return seq, picked


def _model(path, picked):
    """YOLOv5 rows [cx, cy, w, h, objectness, class scores] in network pixels: the picked GT boxes as classes
    0 and 1 (score 0.9 x 0.9), a 'person' (class 2) on the first box, 6 empty rows."""
    rows = np.zeros((9, 8), np.float32)
    for k, g in enumerate(picked + [picked[0]]):
        x0, y0, x1, y1 = (np.asarray(g["box"], float) * 0.1) + [0, 8, 0, 8]
        rows[k, :5] = [(x0 + x1) / 2, (y0 + y1) / 2, x1 - x0, y1 - y0, 0.9]
        rows[k, 5 + k] = 0.9
    return make_model(path, rows[None], input_size=S)


def test_indoor_model_puts_the_known_objects_in_the_graph(static_seq, tmp_path, capsys):
    seq, picked = static_seq
    model = _model(tmp_path / "m.onnx", picked)
    # model vocabulary: title case with spaces ("Coffee Table"), mapped back by canonical_category
    names = [g["category"].replace("_", " ").title() for g in picked] + ["person"]
    (tmp_path / "names.txt").write_text("\n".join(names) + "\n")
    (tmp_path / "cfg.yaml").write_text("detector:\n  class_map: {person: ''}\n")  # people are no scene object
    out = tmp_path / "out"
    assert main(["indoor", str(seq), "--out", str(out), "--model", model, "--class-names",
                 str(tmp_path / "names.txt"), "--input-size", str(S), "--config", str(tmp_path / "cfg.yaml"),
                 "--no-progress"]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["detector"]["detections"] == {g["category"]: FRAMES for g in picked}
    assert s["detector"]["layout"] == "v5" and "detector" in s["timing_s"]
    graph = SceneGraph.load(out / "graph.json")
    gt = restrict_graph(SceneGraph.load(seq / "gt_graph.json"), {g["gt_id"] for g in picked})
    m = evaluate_graph(graph, gt)["object"]
    assert (m["tp"], m["predicted"], m["gt"]) == (2, 2, 2), (m, [(o.category, o.box) for o in graph.objects.values()])


def test_class_names_from_the_model_metadata(static_seq, tmp_path):
    _, picked = static_seq
    path = _model(tmp_path / "m.onnx", picked)
    m = onnx.load(path)
    m.metadata_props.add(key="names", value="{0: 'couch', 1: 'dining table', 2: 'person'}")  # Ultralytics style
    onnx.save(m, path)
    assert model_class_names(path) == ["couch", "dining table", "person"]
    det, cats = build_detector(IndoorDetectorConfig(model=path, class_map={"person": ""}).updated(
        {"onnx.input_size": S}))
    assert det.classes == ["couch", "dining table", "person"] and cats == ["sofa", "table", ""]
    bare = _model(tmp_path / "bare.onnx", picked)
    with pytest.raises(ValueError, match="--model .*no 'names' metadata"):
        model_class_names(bare)
    (tmp_path / "empty.onnx").write_bytes(b"")
    with pytest.raises(ValueError, match="--model .*not a readable ONNX model"):
        model_class_names(tmp_path / "empty.onnx")


def test_missing_or_corrupt_model_exits_2_naming_model(static_seq, tmp_path, capsys):
    seq, _ = static_seq
    (tmp_path / "names.txt").write_text("a\nb\n")
    corrupt = tmp_path / "corrupt.onnx"
    corrupt.write_bytes(b"\x08\x07 this is no onnx model" * 20)
    for extra in ([str(tmp_path / "missing.onnx")], [str(corrupt)],
                  [str(corrupt), "--class-names", str(tmp_path / "names.txt")]):
        assert main(["indoor", str(seq), "--out", str(tmp_path / "o"), "--model", *extra, "--no-progress"]) == 2
        err = capsys.readouterr().err
        assert "--model" in err and "Traceback" not in err, err
    assert not (tmp_path / "o").exists()
