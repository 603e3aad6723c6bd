"""The context NBP on indoor detections (issue 12, "one engine, beyond the seeds"): indoor labelled scenes, a toy
scene where an out-of-place detection is down-weighted, the pipeline's context stage on a tiny simulated
sequence against the simulator's record of which detections are true, and the eval's context rows."""
from __future__ import annotations

import json

import numpy as np
import pytest

from holoscene.cli import main
from holoscene.context import ContextConfig, ContextModel, LabelledScene, SceneObject, scenes_from_indoor
from holoscene.detect.detection import Detection, read_detections
from holoscene.pipelines.eval_scenegraph import run_eval_scenegraph
from holoscene.pipelines.indoor_context import DEFAULT_INDOOR_CONTEXT_MODEL, rescore_sequence
from holoscene.sim.indoor import generate_indoor

W, H = 640, 480


@pytest.fixture(scope="module")
def seq(tmp_path_factory):
    out = tmp_path_factory.mktemp("indoorctx") / "seq"
    generate_indoor(out, ["bedroom", "office"], 12, seed=23, progress=False)
    return out


def _jitter(rng, box, s=12.0):
    b = np.asarray(box, float) + rng.normal(0, s, 4)
    return (b[0], b[1], max(b[2], b[0] + 5), max(b[3], b[1] + 5))


def _toy_scenes(n=60, seed=0):
    """Bedrooms (bed on the floor, nightstand beside it, lamp on the nightstand) and offices (desk, monitor on
    it, chair in front) as a camera at standing height sees them: furniture in the lower half."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        if i % 2:
            objs = [("bed", (160, 300, 480, 470)), ("nightstand", (490, 330, 590, 430)), ("lamp", (515, 250, 565, 330))]
        else:
            objs = [("desk", (150, 270, 470, 420)), ("monitor", (230, 170, 360, 268)), ("chair", (260, 330, 380, 478))]
        out.append(LabelledScene(f"toy/{i}", (W, H), [SceneObject(c, _jitter(rng, b)) for c, b in objs]))
    return out


def test_toy_scene_bed_on_the_ceiling_is_down_weighted():
    model = ContextModel.fit(_toy_scenes(), ContextConfig(seed=3))
    floor_bed = Detection("bed", 0.6, (170, 310, 470, 465))
    ceiling_bed = Detection("bed", 0.6, (200, 0, 420, 90))
    nightstand = Detection("nightstand", 0.8, (495, 335, 585, 428))
    lamp = Detection("lamp", 0.7, (518, 255, 562, 328))
    res = model.infer([floor_bed, ceiling_bed, nightstand, lamp], (W, H))
    s_floor, s_ceiling = res.detections[0].score, res.detections[1].score
    assert s_ceiling < 0.6 - 0.1, res.ratios
    assert s_floor >= 0.6, res.ratios
    # A monitor under the desk (inside its lower part) against one standing on it.
    desk, chair = Detection("desk", 0.8, (150, 270, 470, 420)), Detection("chair", 0.7, (260, 330, 380, 478))
    on_desk = Detection("monitor", 0.5, (235, 172, 355, 266))
    under_desk = Detection("monitor", 0.5, (400, 380, 460, 418))
    res = model.infer([desk, chair, on_desk, under_desk], (W, H))
    assert res.detections[3].score < 0.5 < res.detections[2].score + 1e-9, res.ratios
    # Same toy frame, context model without the bed: it passes through unchanged and is reported.
    res = model.infer([Detection("sofa", 0.4, (0, 0, 50, 50)), nightstand], (W, H))
    assert res.detections[0].score == 0.4 and res.unknown == ["sofa"]


def test_indoor_labelled_scenes_and_learn_context_pools_sequences(seq, tmp_path, capsys):
    scenes = scenes_from_indoor(seq)
    files = sorted((seq / "gt" / "boxes2d").glob("*.json"))
    assert len(scenes) == len(files) and all(s.image_size == (W, H) for s in scenes)
    for s, f in zip(scenes, files):
        rows = [r for r in json.loads(f.read_text()) if r["occlusion"] <= 0.9
                and r["box"][2] - r["box"][0] >= 2 and r["box"][3] - r["box"][1] >= 2]
        assert [(o.category, list(o.box)) for o in s.objects] == [(r["category"], r["box"]) for r in rows]
    out = tmp_path / "m.json"
    # the same sequence twice: every co-occurrence count doubles
    assert main(["learn-context", str(seq), str(seq), "--out", str(out)]) == 0
    assert f"{2 * len(scenes)} scenes" in capsys.readouterr().out
    one = ContextModel.fit(scenes)
    two = ContextModel.load(out)
    np.testing.assert_array_equal(two.potentials.cooccurrence, 2 * one.potentials.cooccurrence)
    with pytest.raises(OSError, match="gt/boxes2d"):
        scenes_from_indoor(tmp_path)


def _score_changes(seq, out, raise_scores):
    model = ContextModel.load(DEFAULT_INDOOR_CONTEXT_MODEL)
    stats = rescore_sequence(seq, seq / "detections", out, model, raise_scores=raise_scores)
    assert stats["frames"] == 12 and stats["rescored"] > 0
    change = {"tp": [], "fp": []}
    for f in sorted((seq / "detections").glob("*.json")):
        raw, new = read_detections(f), read_detections(out / f.name)
        assert [(d.category, d.box) for d in raw] == [(d.category, d.box) for d in new]
        ev = json.loads((seq / "gt" / "detections_eval" / f.name).read_text())["detections"]
        for a, b, e in zip(raw, new, ev):
            if not raise_scores:
                assert b.score <= a.score
            kind = "tp" if e["kind"] == "tp" else "fp" if e["kind"] in ("fp", "fp_context") else None
            if kind:
                change[kind].append(b.score - a.score)
    assert len(change["fp"]) >= 5
    return {k: float(np.mean(v)) for k, v in change.items()}


def test_context_stage_lowers_false_detections_more_than_true_ones(seq, tmp_path):
    """Shipped model on a sequence it was not learned from (seed 23 is outside the training seeds), against the
    simulator's record of which detection is true: the engine's two-sided update raises the true detections
    well above the false positives; the default (scores only lowered) lowers the false positives more."""
    both = _score_changes(seq, tmp_path / "both", True)
    assert both["tp"] > both["fp"] + 0.05, both
    lower = _score_changes(seq, tmp_path / "lower", False)
    assert lower["fp"] < lower["tp"] - 0.015, lower


def test_pipeline_with_context(seq, tmp_path):
    out = tmp_path / "out"
    assert main(["indoor", str(seq), "--out", str(out), "--context", "--no-progress"]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["context"]["frames"] == 12 and s["context"]["rescored"] > 0
    assert s["context"]["model"] == str(DEFAULT_INDOOR_CONTEXT_MODEL)
    assert "context" in s["timing_s"] and s["full_objects"] > 0
    from holoscene.pipelines.eval_scenegraph import observed_objects, restrict_graph
    from holoscene.scenegraph.evaluate import evaluate_graph
    from holoscene.scenegraph.model import SceneGraph

    seen = observed_objects(seq, [p.stem for p in sorted((seq / "rgb").glob("*.png"))])
    m = evaluate_graph(SceneGraph.load(out / "graph.json"), restrict_graph(SceneGraph.load(seq / "gt_graph.json"),
                                                                          seen))["object"]
    assert m["precision"] >= 0.6 and m["recall"] >= 0.5, m
    bad = tmp_path / "bad.json"
    bad.write_text("{}")
    assert main(["indoor", str(seq), "--out", str(tmp_path / "o2"), "--context", "--context-model", str(bad),
                 "--no-progress"]) == 2
    assert not (tmp_path / "o2").exists()


def test_eval_reports_context_rows(seq, tmp_path):
    m = run_eval_scenegraph(seq, tmp_path / "m.json", progress=False)
    for v in ("map_context", "full_context"):
        assert set(m[v]["object"]) >= {"precision", "recall", "f1"}
        assert v in m["observed"]
    assert m["context"]["rescored"] > 0
    assert json.loads((tmp_path / "m.json").read_text())["full_context"] == m["full_context"]
    # beta = 0: the context ratio is ignored, scores stay as they were, so the context rows equal MAP's.
    neutral = ContextModel.load(DEFAULT_INDOOR_CONTEXT_MODEL)
    neutral.config = neutral.config.updated({"context_weight": 0.0})
    neutral.save(tmp_path / "neutral.json")
    m0 = run_eval_scenegraph(seq, None, progress=False, context_model=str(tmp_path / "neutral.json"))
    assert m0["full_context"] == m0["full"] and m0["map_context"] == m0["base_map"]
    assert "full_context" not in run_eval_scenegraph(seq, None, progress=False, context=False)


@pytest.mark.parametrize("bad", [0, -1, 2.5, True])
def test_rescore_sequence_rejects_a_bad_frame_count(seq, tmp_path, bad):
    # -1 used to drop the last frame silently (frames[:-1])

    model = ContextModel.load(DEFAULT_INDOOR_CONTEXT_MODEL)
    with pytest.raises(ValueError, match="max_frames"):
        rescore_sequence(seq, seq / "detections", tmp_path / "o", model, max_frames=bad)
