"""Stixels and obstacle hypotheses: a synthetic road with a box of known size, the street simulator's GT boxes
(GT and SGM disparity), and argument checks."""
import dataclasses
import json
import math

import cv2
import numpy as np
import pytest

from holoscene.detect import Detection
from holoscene.detect.stixels import (
    ObstacleConfig,
    StixelConfig,
    Stixels,
    obstacles,
    stixels,
)
from holoscene.detect.stixels_eval import StixelMatch, match_stixels, road_only_bands
from holoscene.io.disparity import read_disparity
from holoscene.sim.street import StreetConfig, generate_street
from holoscene.stereo import SGM, estimate_ground
from holoscene.viz import stixel_overlay

F, B, CAM_H = 371.2, 0.46, 1.3
H, W = 360, 640
CY = (H - 1) / 2.0
MAX_DEPTH = 30.0


def synthetic(boxes=(), noise=0.05, seed=0):
    """Disparity of a flat road (camera 1.3 m high, no pitch) with fronto-parallel boxes
    (u0, u1, depth, height) standing on it, and a far wall above the horizon."""
    rng = np.random.default_rng(seed)
    v = np.arange(H, dtype=np.float64)[:, None]
    disp = np.where(v > CY + 1, B / CAM_H * (v - CY), 1.0) * np.ones((1, W))
    for u0, u1, z, hgt in boxes:
        d = F * B / z
        top = CY + F * (CAM_H - hgt) / z
        base = CY + F * CAM_H / z
        rows = (v[:, 0] >= top) & (v[:, 0] <= base)
        disp[rows, u0:u1] = d
    disp += rng.normal(0, noise, disp.shape)
    return disp.astype(np.float32)


def test_flat_road_has_no_stixels():
    d = synthetic()
    g = estimate_ground(d, F, B, CY)
    st = stixels(d, g, F, B, CY)
    assert len(st) == 0 and st.n_bands == W // 5
    assert (st.free_space == math.ceil(st.horizon_row)).all()
    assert len(obstacles(st)) == 0
    assert obstacles(st).hypotheses("pedestrian").shape == (0, 4)


def test_box_on_the_road_gives_its_base_top_depth_and_height():
    d = synthetic([(300, 340, 10.0, 1.5), (100, 130, 20.0, 1.8)])
    g = estimate_ground(d, F, B, CY)
    st = stixels(d, g, F, B, CY)
    near = np.arange(60, 68)  # bands of columns 300..340
    assert st.valid[near].all()
    np.testing.assert_allclose(st.depth[near], 10.0, rtol=0.01)
    np.testing.assert_allclose(st.height[near], 1.5, atol=0.08)
    assert (np.abs(st.base_row[near] - (CY + F * CAM_H / 10.0)) <= 1).all()
    assert (np.abs(st.top_row[near] - (CY + F * (CAM_H - 1.5) / 10.0)) <= 1).all()
    far = np.arange(20, 26)
    np.testing.assert_allclose(st.depth[far], 20.0, rtol=0.02)
    np.testing.assert_allclose(st.height[far], 1.8, atol=0.1)
    assert len(st) == near.size + far.size  # nothing on the empty road
    obs = obstacles(st)
    assert len(obs) == 2
    left, right = obs
    assert right.box == (300.0, float(st.top_row[near].min()), 340.0, float(st.bottom_row[near].max() + 1))
    assert right.width == pytest.approx(40 * 10.0 / F, rel=0.05)
    assert right.lateral == pytest.approx((320 - 0.5 - (W - 1) / 2) * 10.0 / F, abs=0.05)
    assert right.distance == pytest.approx(math.hypot(right.lateral, right.depth))
    # 1.5 m x 1.1 m: a pedestrian's size, not a vehicle's; the 1.8 m x 1.6 m box at 20 m: a vehicle's, and
    # wider than a pedestrian, so it holds pedestrian windows of the nominal 0.6 m (for the classifier to reject)
    seeded = obstacles(st, ObstacleConfig(seed_pedestrians=True)).hypotheses("pedestrian")
    ped = obs.hypotheses("pedestrian")  # the default: blob and window rules alone
    assert {tuple(b) for b in ped} <= {tuple(b) for b in seeded}
    # the stixel-seeded extras lie on the blobs (a window at a blob's edge, widened to the minimum aspect,
    # may reach a few px past it)
    extra = np.array([b for b in seeded if tuple(b) not in {tuple(p) for p in ped}]).reshape(-1, 4)
    assert (((extra[:, 0] >= 97) & (extra[:, 2] <= 133)) | ((extra[:, 0] >= 297) & (extra[:, 2] <= 343))).all()
    assert [300, 340] in ped[:, [0, 2]].tolist()
    windows = ped[ped[:, 2] <= 130]
    assert len(windows) >= 2 and (windows[:, 0] >= 100).all()
    wm = (windows[:, 2] - windows[:, 0]) * 20.0 / F  # the first window reaching 0.6 m: at most a band more
    assert ((wm >= 0.6) & (wm <= 0.6 + 5 * 20.0 / F + 1e-9)).all()
    veh = obs.hypotheses("vehicle")
    assert len(veh) == 1 and veh[0, 0] == 100 and veh[0, 2] == 130
    hog = obs.hypotheses("pedestrian", aspect=0.5)
    assert hog[0, 2] - hog[0, 0] == pytest.approx(0.5 * (hog[0, 3] - hog[0, 1]))
    dets = obs.to_detections()
    assert all(isinstance(x, Detection) and x.source == "stixels" for x in dets)
    assert dets[1].depth == pytest.approx(right.depth)
    # a low box (a curb) is no stixel; a wider blob splits only at a depth step
    d2 = synthetic([(300, 340, 10.0, 0.3)])
    assert len(stixels(d2, estimate_ground(d2, F, B, CY), F, B, CY)) == 0
    assert len(obstacles(st, ObstacleConfig(merge_gap=20.0, merge_gap_rel=0.0))) == 2  # not adjacent


def test_a_thin_person_beside_a_taller_obstacle_gets_a_hypothesis():
    """A 0.3 m wide, 1.7 m tall person standing against a 2.8 m high wall 1.5 m wide at the same depth: one blob,
    too tall for a pedestrian, whose 0.6 m windows all reach into the wall. The stixels on the person have
    its height, and each seeds a window: one hypothesis stands on the person's ground row at its image height."""

    z = 10.0
    person = (300, 300 + round(0.3 * F / z))
    d = synthetic([(person[1], person[1] + round(1.5 * F / z), z, 2.8), (person[0], person[1], z, 1.7)])
    st = stixels(d, estimate_ground(d, F, B, CY), F, B, CY)
    obs = obstacles(st, ObstacleConfig(seed_pedestrians=True))
    assert len(obs) == 1 and obs[0].height > 2.1  # merged with the wall: not a pedestrian-sized blob
    top, base = CY + F * (CAM_H - 1.7) / z, CY + F * CAM_H / z

    def on_person(boxes):  # covers the person's columns, at most 0.6 m (+ a band) wide, its rows
        return boxes[(boxes[:, 0] <= person[0] + 1) & (boxes[:, 2] >= person[1] - 1)
                     & ((boxes[:, 2] - boxes[:, 0]) * z / F <= 0.6 + 5 * z / F)
                     & (np.abs(boxes[:, 1] - top) <= 2) & (np.abs(boxes[:, 3] - base) <= 2)]

    assert len(on_person(obs.hypotheses("pedestrian"))) >= 1
    unseeded = obstacles(st).hypotheses("pedestrian")
    assert len(on_person(unseeded)) == 0  # without the seeds the person has none


def test_stixels_validate_their_arguments():
    d = synthetic([(300, 340, 10.0, 1.5)])
    g = estimate_ground(d, F, B, CY)
    with pytest.raises(ValueError, match="disparity must have a floating dtype"):
        stixels((d * 256).astype(np.uint16), g, F, B)
    with pytest.raises(ValueError, match="disparity must have shape"):
        stixels(d[None], g, F, B)
    with pytest.raises(ValueError, match="focal must be finite"):
        stixels(d, g, float("nan"), B)
    with pytest.raises(ValueError, match="baseline must be > 0"):
        stixels(d, g, F, -1.0)
    with pytest.raises(ValueError, match="cy must be a number"):
        stixels(d, g, F, B, cy="centre")
    with pytest.raises(ValueError, match="ground must be a GroundEstimate"):
        stixels(d, (g.slope, g.intercept), F, B)
    with pytest.raises(ValueError, match="config must be a StixelConfig"):
        stixels(d, g, F, B, config={"stixel_width": 3})
    # a ground from another resolution (its horizon below the image), or from another road (a line that fits
    # no road pixel)
    with pytest.raises(ValueError, match="ground: its horizon row"):
        stixels(d[::2, ::2] * 0.5, g, F / 2, B)
    other = dataclasses.replace(g, slope=6 * g.slope, intercept=6 * g.intercept)
    with pytest.raises(ValueError, match="ground does not fit disparity"):
        stixels(d, other, F, B)
    with pytest.raises(ValueError, match="stixels must be a Stixels"):
        obstacles([1, 2])
    st = stixels(d, g, F, B)
    with pytest.raises(ValueError, match="kind must be one of"):
        obstacles(st).hypotheses("bicycle")
    with pytest.raises(ValueError, match="stixel_width: must be >= 1"):
        StixelConfig(stixel_width=0)


def test_stixel_overlay_colours_the_stixels():
    d = synthetic([(300, 340, 10.0, 1.5)])
    st = stixels(d, estimate_ground(d, F, B, CY), F, B, CY)
    grey = np.full((H, W), 100, np.uint8)
    rgb = stixel_overlay(grey, st)
    assert rgb.shape == (H, W, 3) and rgb.dtype == np.uint8
    assert (rgb[200, 310] != 100).any() and (rgb[100, 50] == 100).all()
    assert (rgb[int(st.base_row[62]), 312] == 255).all()
    with pytest.raises(ValueError, match="stixels must come from an image of shape"):
        stixel_overlay(grey[:100], st)


# ------------------------------------------------------------------------------------------ street simulator
@pytest.fixture(scope="module")
def street(tmp_path_factory):
    out = tmp_path_factory.mktemp("street")
    cfg = StreetConfig(frames=3, seed=5, n_pedestrians=30)
    generate_street(out, cfg, progress=False)
    frames = []
    sgm = SGM(max_disparity=64)
    for k in range(cfg.frames):
        labels = json.loads((out / "labels" / f"{k:06d}.json").read_text())
        gt = read_disparity(out / "disp_gt" / f"{k:06d}.png")
        left = cv2.imread(str(out / "image_2" / f"{k:06d}.png"), cv2.IMREAD_GRAYSCALE)
        right = cv2.imread(str(out / "image_3" / f"{k:06d}.png"), cv2.IMREAD_GRAYSCALE)
        frames.append((labels, gt, sgm.compute(left, right)))
    return frames


def _rates(frames, which, min_col):
    """Covered-column hit rate, road-only false-stixel rate, pedestrian and vehicle hypothesis rates
    (definitions in holoscene.detect.stixels_eval)."""
    total, road, fp = StixelMatch(), 0, 0
    for labels, gt, sgm in frames:
        disp = gt if which == "gt" else sgm
        g = estimate_ground(disp, F, B, CY)
        st = stixels(disp, g, F, B, CY)
        obs = obstacles(st)
        total = total + match_stixels(st, labels, {k: obs.hypotheses(k) for k in ("pedestrian", "vehicle")},
                                      MAX_DEPTH, min_col)
        road_only = road_only_bands(gt, F, B, CY, CAM_H, MAX_DEPTH) & (st.u0 >= min_col)
        near = stixels(disp, g, F, B, CY, StixelConfig(max_depth=MAX_DEPTH))
        road += int(road_only.sum())
        fp += int((road_only & near.valid).sum())
    return ((total.correct / total.covered, total.covered), (fp / max(road, 1), road),
            {k: (v[1] / v[0], v[0]) for k, v in total.objects.items()})


def test_stixels_match_the_gt_objects_on_gt_disparity(street):
    (cols, n_cols), (fp, n_road), hyp = _rates(street, "gt", 0)
    # measured (seed 5, 3 frames): see benchmarks/RESULTS-detect-stixels.md (pedestrians 14/20 = 0.70)
    assert n_cols > 50 and cols >= 0.85
    assert n_road > 0 and fp == 0
    assert hyp["pedestrian"][1] >= 10 and hyp["pedestrian"][0] >= 0.6
    assert hyp["vehicle"][1] >= 3 and hyp["vehicle"][0] >= 0.8


def test_stixels_match_the_gt_objects_on_sgm_disparity(street):
    (cols, n_cols), (fp, n_road), hyp = _rates(street, "sgm", 64)  # SGM matches no column left of max_disp
    # measured (seed 5, 3 frames): columns ~0.95, road ~0.1, pedestrians ~0.4 with the box figures and 0.24 with
    # the articulated walking people (thin limbs: SGM's narrow pedestrians lose their edge bands; see
    # benchmarks/RESULTS-detect-stixels.md), vehicles 0.73 before and 0.64 (7/11) after (a 3-frame sample)
    assert n_cols > 50 and cols >= 0.8
    assert fp <= 0.35
    assert hyp["pedestrian"][0] >= 0.2
    assert hyp["vehicle"][0] >= 0.55


def test_stixels_dataclass_views(street):
    labels, gt, _ = street[0]
    st = stixels(gt, estimate_ground(gt, F, B, CY), F, B, CY)
    assert isinstance(st, Stixels)
    boxes = st.boxes()
    assert boxes.shape == (len(st), 4) and (boxes[:, 2] > boxes[:, 0]).all() and (boxes[:, 3] > boxes[:, 1]).all()
    lat = st.lateral()
    assert np.isfinite(lat[st.valid]).all() and np.isnan(lat[~st.valid]).all()
    assert (st.top_row[st.valid] <= st.bottom_row[st.valid]).all()
    assert (st.bottom_row[st.valid] <= st.base_row[st.valid] + 2).all()
