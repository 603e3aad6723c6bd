"""The shipped street context model (docs/adas.md, "The shipped context model") and the command that re-makes it:
``holoscene adas SEQ --no-context`` then ``holoscene learn-context SEQ --calibrate-with ADAS_OUT``."""
from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from holoscene.cli import main
from holoscene.context import ContextModel
from holoscene.context.calibration import MIN_EACH, match_detections
from holoscene.pipelines.adas import DEFAULT_CONTEXT_MODEL, AdasConfig, run_adas
from holoscene.pipelines.context_fit import adas_training_frames
from holoscene.sim.street import StreetConfig, generate_street

SEED, OTHER = 213, 214  # not development seeds (those are 21/22/121/122)
IDENTITY = (0.0, 1.0, 0.0, 0.0, 0.0)


def _street(root, seed, frames):
    d = root / f"street{seed}"
    generate_street(d, StreetConfig(frames=frames, seed=seed).updated({"camera.width": 320, "camera.height": 180}),
                    progress=False)
    return d


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A tiny street, the pipeline's detectors on it (context off) and the model fitted to them."""
    root = tmp_path_factory.mktemp("ship")
    seq = _street(root, SEED, 8)
    adas = root / "adas"
    assert main(["adas", str(seq), "--out", str(adas), "--no-context", "--no-track", "--no-progress"]) == 0
    model = root / "model.json"
    assert main(["learn-context", str(seq), "--out", str(model), "--seed", "0", "--calibrate-with", str(adas)]) == 0
    return root, seq, adas, model


def test_shipped_model_loads_calibrated_with_a_box_model():
    doc = json.loads(DEFAULT_CONTEXT_MODEL.read_text())
    m = ContextModel.load(DEFAULT_CONTEXT_MODEL)
    assert doc["version"] == 2 and m.image_size == (640, 360)
    assert set(m.calibration) == set(m.classes)                      # every class has its score model
    for c, (a, b, cc, d, e) in m.calibration.items():
        assert b > 0 and min(cc, d, e) >= 0 and np.isfinite(a), c
    assert m.box_model is not None and "boxes" in doc
    assert set(m.box_model.classes) <= set(m.classes)
    cfg = yaml.safe_load(DEFAULT_CONTEXT_MODEL.with_name("street_context.config.yaml").read_text())
    assert cfg == doc["config"]                                     # the config written beside is the model's


def test_remade_model_has_the_shipped_structure(trained, capsys):
    _, seq, adas, model = trained
    doc, shipped = json.loads(model.read_text()), json.loads(DEFAULT_CONTEXT_MODEL.read_text())
    assert set(doc) == set(shipped)                                  # calibration and boxes fields included
    assert doc["config"] == shipped["config"]                        # the documented command's settings
    m = ContextModel.load(model)
    assert m.classes == ContextModel.load(DEFAULT_CONTEXT_MODEL).classes and set(m.calibration) == set(m.classes)
    # A class without MIN_EACH correct and MIN_EACH wrong detections of its own keeps its score (counted here
    # from the run's raw detections and the pipeline's ground truth); the others get a fitted score model.
    frames, gts, size, summary = adas_training_frames(adas, seq)
    assert size == (320, 180) and summary["context_model"] is None
    counts = {c: [0, 0] for c in m.classes}
    for dets, g in zip(frames, gts):
        for d, y in zip(dets, match_detections(dets, g)):
            if d.category in counts and y >= 0:
                counts[d.category][int(y)] += 1
    for c, (wrong, right) in counts.items():
        if min(wrong, right) < MIN_EACH:
            assert m.calibration[c] == IDENTITY, c
    assert any(min(v) >= MIN_EACH for v in counts.values())         # the street is big enough to fit one
    assert any(m.calibration[c] != IDENTITY for c, v in counts.items() if min(v) >= MIN_EACH)


def test_context_stage_leaves_a_class_without_evidence_as_the_detector_ranked_it(trained, tmp_path):
    """The pipeline with the re-made model: a class whose score model is the identity and which has no box
    correction and no appended boxes (split hypotheses, proposals) keeps its detector's scores and boxes, so
    its AP is the raw AP exactly."""
    _, seq, _, model = trained
    m = ContextModel.load(model)
    s = run_adas(seq, tmp_path / "out", AdasConfig(context_model=str(model), track=False), progress=False)
    refined = m.box_model.classes if m.box_model else []
    added = set(m.split_model.classes if m.split_model else []) | set(m.proposal_model.classes if m.proposal_model
                                                                         else [])  # boxes appended to the class
    kept = {c for c, p in m.calibration.items() if p == IDENTITY and c not in refined and c not in added}
    assert kept
    recs = [r for f in sorted((tmp_path / "out" / "frames").glob("[0-9]*.json")) for r in json.loads(f.read_text())]
    assert any(r["category"] in kept for r in recs)
    for r in recs:
        if r["category"] in kept:
            # logit then sigmoid: the score back to rounding, its rank kept
            assert r["score_context"] == pytest.approx(r["score_raw"], rel=1e-12, abs=1e-15) and "box_context" not in r
    det = s["metrics"]["detection"]
    for c in kept & set(det["ap_raw"]):
        assert det["ap_context"][c] == det["ap_raw"][c], c


def test_calibration_reads_the_detectors_output_of_a_run_with_context(trained, tmp_path):
    """A run with the context on (the shipped model: scores re-weighted, vehicle boxes refined, ``box_context``
    written) has the same detector output (``score_raw``, ``box``) as the --no-context run: the model fitted to
    it is the same file, byte for byte."""
    _, seq, _, model = trained
    out = tmp_path / "adas"
    run_adas(seq, out, AdasConfig(track=False), progress=False)
    recs = [r for f in sorted((out / "frames").glob("[0-9]*.json")) for r in json.loads(f.read_text())]
    assert any("box_context" in r for r in recs) and any(r["score_context"] != r["score_raw"] for r in recs)
    again = tmp_path / "model.json"
    assert main(["learn-context", str(seq), "--out", str(again), "--seed", "0", "--calibrate-with", str(out)]) == 0
    assert again.read_bytes() == model.read_bytes()


def test_calibrate_with_a_mismatched_folder_is_a_clear_error(trained, tmp_path, capsys):
    root, seq, adas, _ = trained
    out = str(tmp_path / "m.json")
    other = _street(tmp_path, OTHER, 3)
    assert main(["learn-context", str(other), "--out", out, "--calibrate-with", str(adas)]) == 2
    assert "--calibrate-with" in capsys.readouterr().err                      # a run on another sequence
    short = tmp_path / "short"
    assert main(["adas", str(seq), "--out", str(short), "--no-context", "--no-track", "--no-progress",
                 "--max-frames", "3"]) == 0
    assert main(["learn-context", str(seq), "--out", out, "--calibrate-with", str(short)]) == 2
    assert "without --max-frames" in capsys.readouterr().err
    assert main(["learn-context", str(seq), "--out", out, "--calibrate-with", str(tmp_path)]) == 2
    assert "not a holoscene adas output folder" in capsys.readouterr().err
    assert main(["learn-context", str(seq), str(other), "--out", out, "--calibrate-with", str(adas)]) == 2
    assert "one adas output folder per SCENES" in capsys.readouterr().err
    assert not (tmp_path / "m.json").exists()


def test_shipped_model_does_not_lower_a_class_in_the_pipeline(tmp_path):
    """On a small default street at the model's image size, used neither to make nor to evaluate the model,
    the context stage raises the mean AP and no class loses more than one re-ranked detection's worth: with
    ~25 labelled boxes of a class in 10 frames one swap moves its AP by up to ~4 points (the issue's 1-point
    criterion is measured on 40-frame held-out streets in BENCHMARKS.md; here pedestrians lose 3.2, vehicles 1.9)."""
    seq = tmp_path / "street"
    generate_street(seq, StreetConfig(frames=10, seed=OTHER), progress=False)
    det = run_adas(seq, tmp_path / "out", AdasConfig(track=False), progress=False)["metrics"]["detection"]
    assert len(det["ap_raw"]) >= 5
    for c, ap in det["ap_raw"].items():
        assert det["ap_context"][c] >= ap - 0.04, c
    assert det["mean_ap_context"] > det["mean_ap_raw"] + 0.005


@pytest.mark.parametrize("summary_size, label, match", [
    ([320], {"image_size": [320, 180]}, "summary"), ([320, 180, 3], {"image_size": [320, 180]}, "summary"),
    ([0, 180], {"image_size": [320, 180]}, "summary"), ([1e400, 180], {"image_size": [320, 180]}, "summary"),
    ([320, 180], {"objects": []}, "image_size"), ([320, 180], [1, 2], "image_size")])
def test_adas_training_frames_bad_summary_or_labels_raise_value_error(tmp_path, summary_size, label, match):
    """A malformed image size in the run's summary or a labels file without one: ValueError naming the file
    (was: IndexError, a message comparing equal sizes, KeyError)."""
    seq, adas = tmp_path / "seq", tmp_path / "adas"
    (seq / "labels").mkdir(parents=True)
    (adas / "frames").mkdir(parents=True)
    (seq / "labels" / "000000.json").write_text(json.dumps(label))
    (adas / "frames" / "000000.json").write_text("[]")
    (adas / "summary.json").write_text(json.dumps({"sequence": str(seq.resolve()), "image_size": summary_size})
                                       .replace("Infinity", "1e400"))
    with pytest.raises(ValueError, match=match):
        adas_training_frames(adas, seq)
