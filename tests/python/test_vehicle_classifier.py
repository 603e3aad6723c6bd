"""Bag-of-visual-words vehicle verifier: training, scoring, save/load, bad inputs, the CLI recipe that made the
shipped model (re-run at a reduced size) and the shipped model on a held-out simulated sequence."""
from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest

from holoscene import _core, cli
from holoscene.config import ConfigError
from holoscene.detect import Detection
from holoscene.detect.vehicle import (DEFAULT_MODEL, DEFAULT_MODEL_RECIPE, VehicleClassifier,
                                      VehicleClassifierConfig, VehicleCrops, VehicleCropsConfig,
                                      VehicleTrainConfig, vehicle_crops)

ROOT = Path(__file__).resolve().parents[2]
FRAMES = 8          # the documented recipe renders 40 frames per seed; the test renders 8
HELD_OUT_SEED = 107  # not one of DEFAULT_MODEL_RECIPE["seeds"]
SMALL = VehicleClassifierConfig(vocabulary_size=24, kmeans_iterations=10)


def _sim(out: Path, seed: int) -> Path:
    assert cli.main(["sim", "street", "--frames", str(FRAMES), "--seed", str(seed), "--out", str(out),
                     "--no-progress"]) == 0
    return out


@pytest.fixture(scope="module")
def train_seq(tmp_path_factory):
    return _sim(tmp_path_factory.mktemp("veh_train") / "seq", DEFAULT_MODEL_RECIPE["seeds"][0])


@pytest.fixture(scope="module")
def held_out_seq(tmp_path_factory):
    assert HELD_OUT_SEED not in DEFAULT_MODEL_RECIPE["seeds"]
    return _sim(tmp_path_factory.mktemp("veh_test") / "seq", HELD_OUT_SEED)


@pytest.fixture(scope="module")
def data(train_seq) -> VehicleCrops:
    return vehicle_crops(train_seq)


@pytest.fixture(scope="module")
def small_model(data) -> VehicleClassifier:
    return VehicleClassifier.train(data.crops, data.labels, SMALL)


def _ap(labels: np.ndarray, scores: np.ndarray) -> float:
    order = np.argsort(-scores, kind="stable")
    lab = labels[order]
    prec = np.cumsum(lab) / np.arange(1, len(lab) + 1)
    return float((prec * lab).sum() / max(lab.sum(), 1))


# ---- data set ---------------------------------------------------------------------------------------------
def test_crops_are_labelled_and_seeded(train_seq, data):
    assert len(data) == len(data.labels) == len(data.classes) == len(data.frames) == len(data.boxes)
    pos = data.labels == 1
    assert 10 <= pos.sum() < len(data)
    assert {c for c, p in zip(data.classes, pos) if p} <= {"car", "van", "truck"}
    assert {c for c, p in zip(data.classes, pos) if not p} <= {"pedestrian", "tree", "pole", "building", "background"}
    w, h = data.boxes[:, 2] - data.boxes[:, 0], data.boxes[:, 3] - data.boxes[:, 1]
    assert (np.maximum(w, h)[pos] >= 24).all()
    for c, b in zip(data.crops, data.boxes):
        assert c.dtype == np.uint8 and c.shape == (b[3] - b[1], b[2] - b[0], 3) and c.flags.c_contiguous
    again = vehicle_crops(train_seq)
    assert np.array_equal(again.boxes, data.boxes)
    other = vehicle_crops(train_seq, VehicleCropsConfig(seed=5))
    assert not np.array_equal(other.boxes, data.boxes)


def test_crops_reject_a_directory_that_is_no_sequence(tmp_path):
    with pytest.raises(OSError, match="seq_dir"):
        vehicle_crops(tmp_path)


# ---- classifier -------------------------------------------------------------------------------------------
def test_train_score_verify_and_round_trip(small_model, data, train_seq, tmp_path):
    clf = small_model
    assert clf.vocabulary_size == 24
    s = clf.score_crops(data.crops)
    assert s.shape == (len(data),) and ((s > 0) & (s < 1)).all()
    assert (clf.predict(data.crops) == data.labels).mean() >= 0.9
    h = clf.histograms(data.crops[:3])
    assert h.shape == (3, 24 * 5) and h.dtype == np.float32
    np.testing.assert_allclose(np.linalg.norm(h, axis=1), 1.0, rtol=1e-5)

    # Boxes of a frame score as their crops do.
    from holoscene.io.tum_rgbd import load_rgb

    f0 = data.frames == data.frames[0]
    image = load_rgb(train_seq / "image_2" / f"{data.frames[0]:06d}.png")
    boxes = data.boxes[f0]
    np.testing.assert_allclose(clf.score(image, boxes), s[f0], rtol=0, atol=1e-12)
    dets = clf.verify(image, boxes)
    assert all(isinstance(d, Detection) and d.category == "vehicle" and d.source == "bow" and d.score >= 0.5
               for d in dets)
    assert len(dets) == int((s[f0] >= 0.5).sum())
    assert len(clf.verify(image, [Detection("car", 0.9, tuple(b)) for b in boxes], threshold=0.0)) == len(boxes)
    assert clf.score(image, np.zeros((0, 4))).shape == (0,)

    path = clf.save(tmp_path / "m.yml")
    back = VehicleClassifier.load(path)
    assert back.config == clf.config
    np.testing.assert_array_equal(back.score_crops(data.crops), s)
    back.save(tmp_path / "m2.yml")
    assert (tmp_path / "m2.yml").read_bytes() == path.read_bytes()


def test_training_is_deterministic_and_seeded(data):
    a = VehicleClassifier.train(data.crops, data.labels, SMALL)
    b = VehicleClassifier.train(data.crops, data.labels, SMALL)
    np.testing.assert_array_equal(a.decision(data.crops), b.decision(data.crops))
    c = VehicleClassifier.train(data.crops, data.labels, VehicleClassifierConfig(**{**SMALL.to_dict(), "seed": 9}))
    assert not np.array_equal(a._clf.vocabulary, c._clf.vocabulary)


@pytest.mark.parametrize("kw", [{"descriptor": "orb"}, {"svm_kernel": "rbf", "pyramid_levels": 1},
                                {"svm_kernel": "chi2", "svm_gamma": 0.5}])
def test_other_descriptors_and_kernels_train(data, kw, tmp_path):
    cfg = VehicleClassifierConfig(**{**SMALL.to_dict(), **kw})
    clf = VehicleClassifier.train(data.crops, data.labels, cfg)
    assert (clf.predict(data.crops) == data.labels).mean() >= 0.85
    back = VehicleClassifier.load(clf.save(tmp_path / "m.yml"))
    np.testing.assert_array_equal(back.decision(data.crops[:20]), clf.decision(data.crops[:20]))


def test_config_defaults_match_the_cpp_struct():
    core = _core.detect.BowConfig()
    py = VehicleClassifierConfig()
    for k, v in py.to_dict().items():
        assert getattr(core, k) == v, k


def test_config_errors_name_the_key():
    with pytest.raises(ConfigError, match="vocabulary_size"):
        VehicleClassifierConfig(vocabulary_size=1)
    with pytest.raises(ConfigError, match="patch_size"):
        VehicleClassifierConfig(crop_size=32, patch_size=40)
    with pytest.raises(ConfigError, match="descriptor"):
        VehicleClassifierConfig(descriptor="surf")
    with pytest.raises(ConfigError, match="classifier.svm_c"):
        VehicleTrainConfig.from_dict({"classifier": {"svm_c": 0}})


def test_bad_inputs_raise_value_error_naming_the_argument(small_model, data):
    crops, labels = data.crops[:10], data.labels[:10]
    with pytest.raises(ValueError, match="crops must not be empty"):
        VehicleClassifier.train([], [], SMALL)
    with pytest.raises(ValueError, match=r"crops\[1\] must have dtype uint8, got float32"):
        VehicleClassifier.train([crops[0], crops[1].astype(np.float32)], [0, 1], SMALL)
    with pytest.raises(ValueError, match=r"crops\[0\] must not be empty"):
        VehicleClassifier.train([np.zeros((0, 5), np.uint8), crops[1]], [0, 1], SMALL)
    with pytest.raises(ValueError, match=r"crops\[0\] must have shape"):
        VehicleClassifier.train([np.zeros((8, 8, 4), np.uint8), crops[1]], [0, 1], SMALL)
    with pytest.raises(ValueError, match="labels must have one entry per crop: got 9 labels for 10 crops"):
        VehicleClassifier.train(crops, labels[:9], SMALL)
    with pytest.raises(ValueError, match="labels must be integers"):
        VehicleClassifier.train(crops, labels.astype(np.float64), SMALL)
    with pytest.raises(ValueError, match="labels must be 0 or 1"):
        VehicleClassifier.train(crops, np.full(10, 2), SMALL)
    with pytest.raises(ValueError, match="both classes"):
        VehicleClassifier.train(crops, np.ones(10, np.int32), SMALL)
    with pytest.raises(ValueError, match="vocabulary_size"):
        VehicleClassifier.train(data.crops[:2], [0, 1], VehicleClassifierConfig(vocabulary_size=500))
    with pytest.raises(ValueError, match="config must be a VehicleClassifierConfig"):
        VehicleClassifier.train(crops, labels, {"vocabulary_size": 10})
    with pytest.raises(ValueError, match="crops must be a list"):
        small_model.score_crops("crop.png")
    image = np.zeros((50, 60, 3), np.uint8)
    with pytest.raises(ValueError, match="image must have dtype uint8"):
        small_model.score(image.astype(np.float32), [[0, 0, 10, 10]])
    with pytest.raises(ValueError, match=r"boxes must have shape \(N, 4\)"):
        small_model.score(image, [[0, 0, 10]])
    with pytest.raises(ValueError, match=r"boxes\[1\]: .*no pixel inside"):
        small_model.score(image, [[0, 0, 10, 10], [100, 100, 120, 130]])
    with pytest.raises(ValueError, match="threshold"):
        small_model.verify(image, [[0, 0, 10, 10]], threshold=1.5)


def test_missing_and_corrupt_model_files_name_the_path(small_model, tmp_path):
    missing = tmp_path / "nope.yml"
    with pytest.raises(OSError, match="nope.yml"):
        VehicleClassifier.load(missing)
    garbage = tmp_path / "garbage.yml"
    garbage.write_bytes(b"\x00\x01 this is not yaml {{{")
    with pytest.raises(ValueError, match="garbage.yml"):
        VehicleClassifier.load(garbage)
    other = tmp_path / "other.yml"
    other.write_text("%YAML:1.0\n---\nformat: something_else\nversion: 1\n")
    with pytest.raises(ValueError, match="other.yml.*format"):
        VehicleClassifier.load(other)
    good = small_model.save(tmp_path / "good.yml")
    truncated = tmp_path / "truncated.yml"
    truncated.write_bytes(good.read_bytes()[: len(good.read_bytes()) // 2])
    with pytest.raises(ValueError, match="truncated.yml"):
        VehicleClassifier.load(truncated)
    with pytest.raises(OSError, match="no_dir"):
        small_model.save(tmp_path / "no_dir" / "m.yml")


@pytest.mark.parametrize("text", [b"---L:0\n--x-\n", b"%YAML:1.0\n---L:0\n--x-\n",
                                  b"%YAML:1.0\n---\nformat: holoscene.bow_classifier\n---L:0\n--x-\n"])
def test_yaml_that_hangs_opencvs_parser_is_rejected_before_it(tmp_path, text):
    # OpenCV 4.6's FileStorage never returned on these (found by the fuzz smoke test); the loader must refuse them
    # with a ValueError naming the file instead of handing them to the parser.
    p = tmp_path / "hang.yml"
    p.write_bytes(text)
    with pytest.raises(ValueError, match="hang.yml"):
        VehicleClassifier.load(p)


# ---- the recipe and the shipped model ---------------------------------------------------------------------
def test_recipe_on_the_command_line_is_deterministic(train_seq, tmp_path, capsys):
    outs = []
    for i in range(2):
        out = tmp_path / f"run{i}" / "vehicle_bow.yml"
        assert cli.main(["train", "vehicle-classifier", str(train_seq), "--out", str(out)]) == 0
        outs.append(out)
    text = capsys.readouterr().out
    assert "train accuracy" in text and "validation accuracy" in text
    assert outs[0].read_bytes() == outs[1].read_bytes()
    cfg = VehicleTrainConfig.load(outs[0].with_name("vehicle_bow.config.yaml"))
    assert cfg == VehicleTrainConfig()
    # The shipped model's config is the default one, too (the documented recipe uses no flags).
    shipped = VehicleTrainConfig.load(DEFAULT_MODEL.with_name("vehicle_bow.config.yaml"))
    assert shipped == VehicleTrainConfig()
    assert VehicleClassifier.load(outs[0]).config == VehicleClassifier.default().config


def test_bad_flag_exits_2(train_seq, tmp_path, capsys):
    assert cli.main(["train", "vehicle-classifier", str(train_seq), "--out", str(tmp_path / "m.yml"),
                     "--vocabulary-size", "1"]) == 2
    assert "--vocabulary-size" in capsys.readouterr().err


def test_shipped_model_separates_vehicles_on_a_held_out_sequence(held_out_seq):
    assert DEFAULT_MODEL.stat().st_size < 300_000
    clf = VehicleClassifier.default()
    test = vehicle_crops(held_out_seq)
    assert test.labels.sum() >= 10
    s = clf.score_crops(test.crops)
    acc = float(((s >= 0.5) == (test.labels == 1)).mean())
    # measured on seed 107, 8 frames: accuracy 0.993, AP 0.998 (139 crops, 30 vehicles)
    assert acc >= 0.9
    assert _ap(test.labels, s) >= 0.9


def test_shipped_model_goes_into_the_wheel():
    """scikit-build-core copies every file of wheel.packages that git does not ignore: the repository's model
    files are not ignored, and the imported package (installed or in place) has them."""
    assert 'wheel.packages = ["python/holoscene"]' in (ROOT / "pyproject.toml").read_text()
    for name in ("vehicle_bow.yml", "vehicle_bow.config.yaml"):
        assert DEFAULT_MODEL.with_name(name).is_file()  # where holoscene is imported from
        repo_copy = ROOT / "python" / "holoscene" / "detect" / "models" / name
        assert repo_copy.is_file()
        if (ROOT / ".git").exists():
            r = subprocess.run(["git", "check-ignore", "-q", str(repo_copy)], cwd=ROOT)
            assert r.returncode == 1, f"{repo_copy} is git-ignored"
