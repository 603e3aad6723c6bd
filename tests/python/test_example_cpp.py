"""examples/cpp (the per-frame C++ chain built against the installed core) gives the Python API's results on
the same simulated frame: disparity and grid log-odds bit-identical, the ICP pose to 1e-9, HOG boxes and
scores, the NBP's rescored detections and root belief equal."""
import importlib.util
import json

import cv2
import numpy as np
import pytest

from conftest import ROOT, run_ok
from holoscene.context import ContextModel
from holoscene.context.geometry_reference import numpy_geometry_factors
from holoscene.context.nbp import run_nbp
from holoscene.context.relations import box_states
from holoscene.detect import Detection
from holoscene.detect.hog import HOGConfig, HOGPedestrianDetector
from holoscene.grid import OccupancyGrid, SensorModel
from holoscene.io.images import read_image
from holoscene.pipelines.adas import DEFAULT_CONTEXT_MODEL, AdasConfig
from holoscene.registration import LaserOdometry
from holoscene.stereo import SGM, SGMConfig

EXAMPLE = ROOT / "examples" / "cpp"


@pytest.fixture(scope="module")
def adas_chain(installed_core, tmp_path_factory):
    build = tmp_path_factory.mktemp("example")
    run_ok(["cmake", "-S", EXAMPLE, "-B", build, f"-DCMAKE_PREFIX_PATH={installed_core}"])
    run_ok(["cmake", "--build", build])
    return build / "adas_chain"


def _make_frame():
    spec = importlib.util.spec_from_file_location("make_frame", EXAMPLE / "make_frame.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _python_chain(frame_dir):
    """The same frame through the Python API (the classes the ADAS pipeline uses)."""
    f = json.loads((frame_dir / "frame.json").read_text())
    left, right = (read_image(frame_dir / f"{s}.png", "rgb") for s in ("left", "right"))
    grey = [np.ascontiguousarray(cv2.cvtColor(im, cv2.COLOR_RGB2GRAY)) for im in (left, right)]
    disp = SGM.from_config(SGMConfig.from_dict(f["sgm"])).compute(*grey)

    las = f["laser"]
    angles = np.array(las["angles"])
    cfg = AdasConfig().odometry.updated({"max_range": las["max_range"]})
    odo = LaserOdometry(cfg)
    odo.update(las["ranges_prev"], angles, odom=las["odom_prev"])
    step = odo.update(las["ranges"], angles, odom=las["odom"])
    T_base_laser = np.array(las["T_base_laser"]).reshape(3, 3)
    g = f["grid"]
    model = {k: g[k] for k in SensorModel().to_dict()}
    grid = OccupancyGrid(g["resolution"], g["width_m"], g["height_m"], g["origin"], model=SensorModel(**model))
    grid.insert_scan(las["ranges_prev"], angles, T_base_laser, las["max_range"])
    T_base0, T_base1 = (P @ np.linalg.inv(T_base_laser) for P in odo.poses)
    grid.move(np.linalg.inv(T_base1) @ T_base0)
    grid.insert_scan(las["ranges"], angles, T_base_laser, las["max_range"])

    hog_cfg = dict(f["hog"], max_height=f["hog"]["max_height"] or None)
    hog = HOGPedestrianDetector(HOGConfig(**hog_cfg))
    hyp = np.array(f["hypotheses"]).reshape(-1, 4)
    scored, peds = hog.score_windows(left, hyp), hog.detect_windows(left, hyp)

    dets = list(peds) + [Detection(category=r["category"], score=r["score"], box=tuple(r["box"]), source="sim")
                         for r in f["regions"]]
    ctx = ContextModel.load(DEFAULT_CONTEXT_MODEL)
    size = tuple(f["image_size"])
    inferred = ctx.infer(dets, size, seed=f["context"]["seed"])
    classes = sorted({d.category for d in dets}, key=[d.category for d in dets].index)
    c = ctx.config
    nbp = run_nbp(ctx.tree, ctx.potentials,
                  {k: box_states([d.box for d in dets if d.category == k], size) for k in classes},
                  {k: np.array([d.score for d in dets if d.category == k]) for k in classes},
                  particles=c.particles, votes=c.votes, sigma=c.sigma, exact=c.exact, proposals=c.proposals,
                  outlier=c.outlier, seed=f["context"]["seed"])
    # the same model without its geometry / containment factors, and the factors by the numpy reference
    plain = ContextModel(ctx.potentials, ctx.tree, c.updated({"geometry": False, "containment": False}),
                         ctx.image_size, ctx.calibration, ctx.geometry).infer(dets, size, seed=f["context"]["seed"])
    factors = numpy_geometry_factors(ctx.geometry, np.array([d.box for d in dets]), [d.category for d in dets],
                                     np.array([d.score for d in dets]), float(size[1]), c.outlier)
    return {"disparity": disp, "grid": grid.log_odds(), "step": step, "scored": scored, "peds": peds,
            "detections": dets, "inferred": inferred, "root": nbp.root, "model": ctx, "plain": plain,
            "factors": factors}


@pytest.mark.parametrize("seed,frame", [(3, 2), (11, 1)])
def test_cpp_example_equals_python(adas_chain, tmp_path, seed, frame):
    frame_dir, out = tmp_path / "frame", tmp_path / "out"
    out.mkdir()
    # A very low HOG threshold: every hypothesis survives to the NMS, so the NBP sees pedestrians too.
    _make_frame().write_frame(frame_dir, seed=seed, width=320, height=240, frame=frame, hog_threshold=-20.0)
    printed = run_ok([adas_chain, frame_dir, "--out", out, "--repeat", "1"]).stdout
    for stage in ("sgm", "icp", "grid", "hog", "nbp", "total"):
        assert f"  {stage} " in printed, printed
    cpp = json.loads((out / "result.json").read_text())
    py = _python_chain(frame_dir)

    np.testing.assert_array_equal(np.load(out / "disparity.npy"), py["disparity"])
    assert np.isfinite(py["disparity"]).mean() > 0.3  # a real disparity map, not an empty one
    np.testing.assert_array_equal(np.load(out / "grid_log_odds.npy"), py["grid"])
    assert (py["grid"] != 0).sum() > 100

    T_cpp = np.array(cpp["icp"]["T_world_laser"]).reshape(3, 3).T  # Eigen's column-major order
    assert cpp["icp"]["used"] == py["step"].used_icp
    np.testing.assert_allclose(T_cpp, py["step"].T_world_laser, rtol=0, atol=1e-9)

    s = py["scored"]
    np.testing.assert_array_equal(np.array(cpp["hog"]["scored"]["boxes"]).reshape(-1, 4), s.boxes)
    np.testing.assert_array_equal(cpp["hog"]["scored"]["svm_scores"], s.svm_scores)
    np.testing.assert_array_equal(cpp["hog"]["scored"]["scores"], s.scores)
    assert len(s) == len(json.loads((frame_dir / "frame.json").read_text())["hypotheses"]) > 0
    assert cpp["hog"]["detections"]["scores"] == [d.score for d in py["peds"]]
    assert [tuple(b) for b in cpp["hog"]["detections"]["boxes"]] == [d.box for d in py["peds"]]

    got = cpp["context"]["detections"]
    assert [(d["category"], tuple(d["box"]), d["score_raw"]) for d in got] == \
        [(d.category, d.box, d.score) for d in py["detections"]]
    # the shipped model's split hypotheses (holoscene.context.splits) and proposals (holoscene.context.proposals)
    # come after the detections; the C++ example re-weights the detections only
    n = len(py["detections"])
    assert [d["score"] for d in got] == [d.score for d in py["inferred"].detections[:n]]
    assert [d["ratio"] for d in got] == py["inferred"].ratios[:n]
    assert all(d.source in ("split", "context") for d in py["inferred"].detections[n:])
    assert any(r != 1.0 for r in py["inferred"].ratios)  # the context changed something
    cfg = {k: tuple(py["detections"][i].box) for k, i in cpp["context"]["configuration"].items()}
    assert cfg == py["inferred"].configuration
    root = cpp["context"]["root"]
    assert set(root["classes"]) == set(py["root"].index)
    for k, c in enumerate(root["classes"]):
        np.testing.assert_array_equal(root["index"][k], py["root"].index[c])
    np.testing.assert_array_equal(root["weight"], py["root"].weight)

    # The shipped model's geometry and containment factors: the same horizon, and each detection's factor
    # over the NBP's alone is the numpy reference's f_geo^d f_cont^e (d = e = beta unless calibrated).
    model = py["model"]
    assert model.geometry is not None and cpp["context"]["horizon"] == py["inferred"].horizon
    assert py["inferred"].horizon == pytest.approx(py["factors"][2], rel=1e-12)
    fg, fc, _ = py["factors"]
    beta = model.config.context_weight
    changed = 0
    for i, (d, r, r0) in enumerate(zip(py["detections"], [d["ratio"] for d in got], py["plain"].ratios)):
        if d.category not in model.classes:
            continue
        cal = model.calibration.get(d.category, (0, 1, beta, beta, beta))
        e_geo, e_cont = (cal[3], cal[4]) if len(cal) == 5 else (0.0, 0.0)
        assert r == pytest.approx(r0 * fg[i] ** e_geo * fc[i] ** e_cont, rel=1e-9)
        changed += abs(r / r0 - 1) > 1e-6
    assert changed > 0  # the geometry factors changed some detection


def test_cpp_example_reports_bad_input(adas_chain, tmp_path):
    import subprocess

    proc = subprocess.run([adas_chain, tmp_path / "missing"], capture_output=True, text=True)
    assert proc.returncode == 1 and "FRAME_DIR" in proc.stderr and "left.png" in proc.stderr
    (tmp_path / "frame").mkdir()
    _make_frame().write_frame(tmp_path / "frame", width=160, height=120)
    doc = json.loads((tmp_path / "frame" / "frame.json").read_text())
    del doc["laser"]["odom"]
    (tmp_path / "frame" / "frame.json").write_text(json.dumps(doc))
    proc = subprocess.run([adas_chain, tmp_path / "frame"], capture_output=True, text=True)
    assert proc.returncode == 1 and "'odom'" in proc.stderr, proc.stderr
    proc = subprocess.run([adas_chain, tmp_path / "frame", "--repeat", "0"], capture_output=True, text=True)
    assert proc.returncode == 1 and "--repeat" in proc.stderr, proc.stderr


def test_make_frame_rejects_frame_zero(tmp_path):
    with pytest.raises(ValueError, match="frame"):
        _make_frame().write_frame(tmp_path, frame=0)
