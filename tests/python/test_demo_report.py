"""`holoscene demo` end to end on a reduced setting (few frames, small images): the report holds every section,
every image is an embedded PNG that decodes, and its metric tables are the pipelines' real evaluation."""
import base64
import json
import os
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

import holoscene
from holoscene.cli import main
from holoscene.pipelines.demo import DemoConfig
from holoscene.scenegraph.evaluate import evaluate_graph
from holoscene.scenegraph.model import SceneGraph

SECTIONS = ["overview", "stereo", "street", "indoor", "queries", "timing", "config"]
TABLES = ["overview-metrics", "stereo-metrics", "street-grid", "street-ap", "street-disparity", "street-tracking",
          "indoor-graph",
          "indoor-rooms", "query-answers", "demo-wall"]
REDUCED = {"street_frames": 3, "street_width": 320, "street_height": 180, "indoor_frames": 8,
           "indoor_width": 320, "indoor_height": 240, "stereo": {"repeats": 1}, "adas": {"sgm": {"max_disparity": 64}}}


class _Page(HTMLParser):
    """Section ids, table-of-contents links, images, and the tables (rows of (text, data-value)) by id."""

    def __init__(self):
        super().__init__()
        self.sections, self.links, self.images, self.external = [], [], [], []
        self.tables: dict[str, list[list[tuple[str, float | None]]]] = {}
        self._table = self._cell = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "section":
            self.sections.append(a.get("id"))
        elif tag == "a" and "href" in a:
            self.links.append(a["href"])
        elif tag == "img":
            self.images.append(a["src"])
        elif tag in ("link", "script", "iframe"):
            self.external.append(tag)
        elif tag == "table":
            self._table = self.tables.setdefault(a.get("id") or f"_{len(self.tables)}", [])
        elif tag == "tr" and self._table is not None:
            self._table.append([])
        elif tag in ("td", "th") and self._table is not None:
            v = a.get("data-value")
            self._cell = ["", float(v) if v is not None else None]

    def handle_data(self, data):
        if self._cell is not None:
            self._cell[0] += data

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None:
            self._table[-1].append(tuple(self._cell))
            self._cell = None
        elif tag == "table":
            self._table = None


def _rows(page, table_id):
    """{first cell text: [data-values of the other cells]} of a table (header row left out)."""
    return {r[0][0]: [v for _, v in r[1:]] for r in page.tables[table_id][1:]}


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    base = tmp_path_factory.mktemp("demo")
    cfg = base / "reduced.yaml"
    cfg.write_text(yaml.safe_dump(REDUCED))
    out = base / "out"
    env = dict(os.environ, PYTHONPATH=str(Path(holoscene.__file__).resolve().parents[1]))
    proc = subprocess.run([sys.executable, "-m", "holoscene", "--threads", "2", "demo", "--out", str(out),
                           "--config", str(cfg), "--no-progress"], capture_output=True, text=True, env=env,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr
    page = _Page()
    page.feed((out / "report.html").read_text(encoding="utf-8"))
    return out, proc, page


def test_prints_the_report_path_and_stages(demo):
    out, proc, _ = demo
    assert proc.stdout.strip().splitlines()[-1] == f"report: {out / 'report.html'}"
    stages = [line for line in proc.stderr.splitlines() if line.startswith("[demo ")]
    assert [s.split("]")[0] for s in stages] == [f"[demo {k}/8" for k in range(1, 9)]
    assert "ADAS pipeline" in proc.stderr and "indoor pipeline" in proc.stderr


def test_report_holds_every_section_and_links_them(demo):
    _, _, page = demo
    assert page.sections == SECTIONS
    assert [f"#{s}" for s in SECTIONS] == [h for h in page.links if h.startswith("#")]
    assert page.external == []  # self-contained: no script, style sheet or frame to fetch
    assert set(TABLES) <= set(page.tables)


def test_every_image_is_an_embedded_png_that_decodes(demo):
    _, _, page = demo
    assert len(page.images) >= 20
    for src in page.images:
        head, _, b64 = src.partition(",")
        assert head == "data:image/png;base64"
        data = base64.b64decode(b64, validate=True)
        assert data[:8] == b"\x89PNG\r\n\x1a\n"
        img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
        assert img is not None and img.shape[0] >= 20 and img.shape[1] >= 20 and img.std() > 0


def test_metric_tables_hold_numbers_in_range(demo):
    _, _, page = demo
    grid = {k: v[0] for k, v in _rows(page, "street-grid").items()}
    assert grid.pop("decided cells (all frames)") > 0
    aps = [v for r in _rows(page, "street-ap").values() for v in r[:2]]
    graph = [v for r in _rows(page, "indoor-graph").values() for v in r]
    for name, rates in (("street-grid", list(grid.values())), ("street-ap", aps), ("indoor-graph", graph)):
        assert rates and all(v is not None and 0.0 <= v <= 1.0 for v in rates), (name, rates)
    stereo = _rows(page, "stereo-metrics")
    for method, (ms, density, bad_valid, bad_dense, mae) in stereo.items():
        assert ms > 0 and 0 < density <= 100 and 0 <= bad_valid <= bad_dense <= 100 and mae >= 0, method


def test_street_metrics_are_the_adas_pipelines_evaluation(demo):
    out, _, page = demo
    summary = json.loads((out / "street" / "adas" / "summary.json").read_text())
    grid, det = summary["metrics"]["grid"], summary["metrics"]["detection"]
    g = _rows(page, "street-grid")
    assert g["agreement with GT occupancy"][0] == grid["agreement"]
    assert g["free accuracy"][0] == grid["free_accuracy"]
    assert grid["agreement"] > 0.8  # sanity floor: the fused grid is mostly right
    ap = _rows(page, "street-ap")
    assert set(ap) == set(det["ap_raw"]) | {"mean"}
    for c in det["ap_raw"]:
        assert ap[c][:2] == [det["ap_raw"][c], det["ap_final"][c]], c
    assert ap["mean"][:2] == [det["mean_ap_raw"], det["mean_ap_final"]]
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["street"]["detection"] == det and metrics["street"]["grid"] == grid


def test_tracking_table_is_the_metrics_of_the_written_tracks(demo):
    from holoscene.io.jsonfile import read_json
    from holoscene.pipelines.eval_track import EvalTrackConfig, street_gt_tracks
    from holoscene.track.io import read_tracks
    from holoscene.track.metrics import FrameBoxes, tracking_metrics

    out, _, page = demo
    seq, adas = out / "street" / "sequence", out / "street" / "adas"
    cfg = EvalTrackConfig()
    gt, ignored, hyp = [], [], []
    for p in sorted((adas / "tracks").glob("*.json")):
        g, ig = street_gt_tracks(read_json(seq / "labels" / p.name, "labels"), cfg)
        tracks = read_tracks(p)[2]
        gt.append(g)
        ignored.append(ig)
        hyp.append(FrameBoxes(np.array([t.id for t in tracks], np.int64),
                              np.array([t.box for t in tracks], float).reshape(-1, 4)))
    assert len(hyp) == 3
    ref = tracking_metrics(gt, ignored=ignored, hyp=hyp, iou=cfg.iou)
    row = [v for _, v in page.tables["street-tracking"][1]]
    keys = ("mota", "motp", "idf1", "hota", "id_switches", "num_misses", "num_false_positives", "num_objects")
    for k, v in zip(keys, row):  # a rate without any match (NaN) is shown as a dash, without a value
        assert (v is None and not np.isfinite(ref[k])) or v == pytest.approx(ref[k], abs=5e-5), k
    assert ref["num_objects"] > 0 and ref["mota"] <= 1 and 0 <= ref["idf1"] <= 1


def test_curves_recomputed_from_the_frames_give_the_pipelines_ap(demo):
    from holoscene.pipelines.demo_eval import street_detection_curves

    out, _, _ = demo
    summary = json.loads((out / "street" / "adas" / "summary.json").read_text())
    names = [f["frame"] for f in summary["per_frame"]]
    curves = street_detection_curves(out / "street" / "sequence", out / "street" / "adas", names, 0.5)
    for c, v in curves.items():  # frames/*.json round scores to 6 decimals: AP equal to the 4 of summary
        assert v["raw"].ap == pytest.approx(summary["metrics"]["detection"]["ap_raw"][c], abs=1e-3), c
        assert v["final"].ap == pytest.approx(summary["metrics"]["detection"]["ap_final"][c], abs=1e-3), c
        assert len(v["raw"].recall_curve) == v["raw"].num_detections
        assert np.all(np.diff(v["raw"].recall_curve) >= 0)


def test_indoor_metrics_are_the_graph_against_its_ground_truth(demo):
    out, _, page = demo
    graph = SceneGraph.load(out / "indoor" / "pipeline" / "graph.json")
    gt = SceneGraph.load(out / "indoor" / "sequence" / "gt_graph.json")
    ref = evaluate_graph(graph, gt)
    row = next(v for k, v in _rows(page, "indoor-graph").items() if k.startswith("all "))
    assert row == [ref["object"]["precision"], ref["object"]["recall"], ref["object"]["f1"],
                   ref["relation"]["precision"], ref["relation"]["recall"], ref["relation"]["f1"]]
    assert ref["object"]["f1"] > 0.2  # sanity floor on 8 frames
    answers = json.loads((out / "indoor" / "pipeline" / "queries.json").read_text())
    shown = page.tables["query-answers"][1:]
    assert [r[0][0] for r in shown] == [a["query"] for a in answers] and len(answers) >= 2
    assert [r[1][0] == "yes" for r in shown] == [bool(a["found"]) for a in answers]


def test_stereo_and_config_are_the_runs_own(demo):
    out, _, page = demo
    saved = json.loads((out / "stereo" / "metrics.json").read_text())
    st = _rows(page, "stereo-metrics")
    assert st[saved["holoscene"]["method"]][2] == pytest.approx(100 * saved["holoscene"]["bad2_valid"], abs=1e-9)
    cfg = DemoConfig.load(out / "demo_config.yaml")
    assert cfg == DemoConfig.from_dict(REDUCED)


def test_out_that_is_a_file_is_a_clear_error(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    assert main(["demo", "--out", str(f), "--parts", "stereo", "--repeats", "1", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and "not a directory" in err and "Traceback" not in err
    assert f.read_text() == "x"


def test_unknown_part_is_a_clear_error(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path / "x"), "--parts", "stereo,fast"]) == 2
    assert "parts" in capsys.readouterr().err and not (tmp_path / "x").exists()


def test_html_report_escapes_text_and_rejects_bad_blocks():
    from holoscene.viz.report import HtmlReport

    rep = HtmlReport("t <1>", "run `holoscene demo`")
    sec = rep.section("a", "A & B", "<script>alert(1)</script>")
    sec.table(["x", "y"], [[0.5, None], ["n", float("nan")]], table_id="tab")
    img = np.zeros((4, 5, 3), np.uint8)
    img[1, 2] = (255, 0, 0)
    sec.figure(img, "tiny")
    with pytest.raises(ValueError, match="already exists"):
        rep.section("a", "again")
    with pytest.raises(ValueError, match="2 columns"):
        sec.table(["x", "y"], [[1]])
    with pytest.raises(ValueError, match="not a PNG"):
        sec.figure(b"GIF89a....", "not png")
    with pytest.raises(ValueError, match="uint8"):
        sec.figure(np.zeros((4, 4), np.float32), "float")
    page = _Page()
    text = rep.render()
    page.feed(text)
    assert "<script>" not in text and "<code>holoscene demo</code>" in text and page.sections == ["a"]
    assert page.tables["tab"][1:] == [[("0.500", 0.5), ("\u2013", None)], [("n", None), ("\u2013", None)]]
    data = base64.b64decode(page.images[0].split(",", 1)[1])
    back = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)[:, :, ::-1]
    assert np.array_equal(back, img)  # PNG is lossless: the embedded image is the array


@pytest.mark.parametrize("flag,value", [("--street-width", "100000"), ("--indoor-height", "100000"),
                                        ("--street-frames", "10000000"), ("--indoor-frames", "-1")])
def test_huge_or_negative_sizes_are_a_clear_error_before_any_work(tmp_path, capsys, flag, value):
    assert main(["demo", "--out", str(tmp_path / "x"), flag, value, "--quiet"]) == 2
    err = capsys.readouterr().err
    assert flag in err and "Traceback" not in err and not (tmp_path / "x").exists()


def test_bad_indoor_room_type_is_an_error_before_the_stereo_part(tmp_path, capsys):
    cfg = tmp_path / "c.yaml"
    cfg.write_text("indoor_rooms: [nowhere]\n")
    assert main(["demo", "--out", str(tmp_path / "x"), "--config", str(cfg), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "indoor_rooms" in err and "nowhere" in err and not (tmp_path / "x").exists()


def test_error_map_figure_colours_and_bad_arguments():
    from holoscene.viz.plots import error_map_figure
    from holoscene.viz.report import figure_png

    gt = np.array([[1.0, 2.0], [np.nan, 4.0]])
    fig = error_map_figure(np.array([[1.0, np.nan], [3.0, 12.0]]), gt, "t")
    rgba = fig.axes[0].get_images()[0].get_array()
    assert tuple(rgba[0, 1]) == (0.6, 0.6, 0.6, 1.0) and tuple(rgba[1, 0]) == (0.0, 0.0, 0.0, 1.0)
    assert figure_png(fig)[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(ValueError, match="ground_truth"):  # shapes differ
        error_map_figure(np.zeros((2, 3)), gt, "t")
    with pytest.raises(ValueError, match="vmax"):
        error_map_figure(gt, gt, "t", vmax=0.0)
