"""Stereo pedestrian mode (holoscene.detect.pedestrians): the geometry weight keeps a person standing on the
road at its depth and down-weights boxes of impossible metric height or floating above the road (synthetic
disparity with exact geometry, and the street simulator's people with their GT disparity and positions); a
hypothesis cut to part of a person gets the ground-plane person box, through which HOG finds the person; the
geometry-gated lower threshold only adds geometry-consistent boxes; more
stixel candidates give a person behind spurious near disparities a stixel; merged detect_around searches
still find the person; bad input names the argument."""
import dataclasses
import json

import cv2
import numpy as np
import pytest

from holoscene.config import ConfigError
from holoscene.detect import HOGPedestrianDetector, obstacles, stixels
from holoscene.detect.evaluate import iou_matrix
from holoscene.detect.hog import merge_search_regions
from holoscene.detect.pedestrians import (PedestrianGeometryConfig, StereoPedestrianConfig,
                                          detect_pedestrians_stereo, geometry_factors, ground_person_boxes,
                                          pedestrian_obstacle_config,
                                          pedestrian_stixel_config, rescore_by_geometry)
from holoscene.detect.detection import Detection
from holoscene.io.disparity import read_disparity
from holoscene.io.kitti import read_stereo_calib
from holoscene.sim.people import Person, render_people
from holoscene.sim.street import StreetConfig, generate_street
from holoscene.stereo import estimate_ground
from test_stixels import B, CAM_H, CY, F, H, W, synthetic


def _person_box(u0, u1, z, height):
    """Image box [x0, y0, x1, y1] of a fronto-parallel obstacle standing on the synthetic road."""
    return [u0, CY + F * (CAM_H - height) / z, u1, CY + F * CAM_H / z]


def test_geometry_keeps_a_person_on_the_road_and_downweights_impossible_boxes():
    z = 10.0
    d = synthetic([(300, 312, z, 1.7)])
    st = stixels(d, estimate_ground(d, F, B, CY), F, B, CY)
    box = _person_box(300, 312, z, 1.7)
    h = box[3] - box[1]
    boxes = np.array([box,
                      [box[0], box[3] - 2.0 * h, box[2], box[3]],  # 3.4 m tall at the person's depth
                      [box[0], box[1] - 0.5 * h, box[2], box[3] - 0.5 * h],  # the same box 0.85 m above the road
                      [100, 250, 112, 300]])  # on the empty road: no obstacle pixels
    geo = geometry_factors(boxes, d, st)
    assert geo["height"][0] == pytest.approx(1.7, rel=0.03)
    assert abs(geo["foot_offset"][0]) < 0.05
    assert geo["disparity"][0] == pytest.approx(F * B / z, rel=0.02)
    assert geo["factor"][0] == pytest.approx(1.0)
    assert geo["height"][1] == pytest.approx(3.4, rel=0.03) and geo["factor"][1] < 1e-3
    assert geo["foot_offset"][2] == pytest.approx(-0.85, abs=0.05) and geo["factor"][2] < 0.1
    assert np.isnan(geo["disparity"][3]) and geo["factor"][3] == PedestrianGeometryConfig().unknown_factor
    dets = [Detection("pedestrian", 0.6, tuple(b), source="hog") for b in boxes]
    out = rescore_by_geometry(dets, d, st)
    # the person keeps its score and gains its depth; the 3.4 m box is dropped, the unknown one halved, the
    # floating one falls to the bottom
    assert [o.box for o in out] == [dets[0].box, dets[3].box, dets[2].box]
    assert out[0].score == pytest.approx(0.6) and out[0].depth == pytest.approx(z, rel=0.02)
    assert out[1].score == pytest.approx(0.3) and out[1].depth is None
    assert out[2].score < 0.06
    off = rescore_by_geometry(dets, d, st, PedestrianGeometryConfig(enabled=False))
    assert [o.score for o in off] == [0.6] * 4


def test_ground_plane_box_of_a_cut_hypothesis_is_the_person_box():
    """A hypothesis covering only the upper half of a 1.7 m person (a blob cut by a merged neighbour) gets the
    ground plane's person box at its disparity: the person's rows and height; a hypothesis that already is
    the person box, or one without disparity, gets none."""
    z = 10.0
    d = synthetic([(300, 312, z, 1.7)])
    st = stixels(d, estimate_ground(d, F, B, CY), F, B, CY)
    box = np.array(_person_box(300, 312, z, 1.7))
    h = box[3] - box[1]
    box[[0, 2]] = 306 - 0.15 * h, 306 + 0.15 * h  # hypotheses() widens boxes to the pedestrian aspect
    cut = box - [0, 0, 0, 0.5 * h]
    out = ground_person_boxes(np.array([cut, box, [100, 250, 112, 300]]), d, st, 1.7, 0.7)
    assert len(out) == 1
    assert out[0][3] == pytest.approx(box[3], abs=1.5) and out[0][1] == pytest.approx(box[1], abs=1.5)
    assert 0.5 * (out[0][0] + out[0][2]) == pytest.approx(0.5 * (box[0] + box[2]))
    # a 1.5 m person box at the same place is 1.5/1.7 of the height, same foot row
    short = ground_person_boxes(cut[None], d, st, 1.5, 0.7)[0]
    assert short[3] - short[1] == pytest.approx((out[0][3] - out[0][1]) * 1.5 / 1.7, rel=1e-6)


def test_a_person_with_a_cut_hypothesis_is_found_through_its_ground_plane_box():
    """A rendered 1.7 m person 5 m away, with disparity of its geometry: HOG around the upper half of the
    person (its hypothesis cut) searches the wrong scales and finds nothing; with the ground-plane box added it
    finds the person."""
    z = 5.0
    top, foot = CY + F * (CAM_H - 1.7) / z, CY + F * CAM_H / z
    img, gt = render_people(H, W, [Person(cx=300.0, top=top, height=foot - top)], seed=21)
    truth = np.asarray(gt[0], np.float64)
    d = synthetic([(int(truth[0]), int(np.ceil(truth[2])), z, 1.7)])
    st = stixels(d, estimate_ground(d, F, B, CY), F, B, CY)
    h = truth[3] - truth[1]
    cut = np.array([[300 - 0.075 * h, truth[1], 300 + 0.075 * h, truth[1] + 0.5 * h]])
    hog = HOGPedestrianDetector(hit_threshold=0.0)
    assert not any(iou_matrix([f.box], [truth])[0, 0] >= 0.5 for f in hog.detect_around(img, cut))
    extra = ground_person_boxes(cut, d, st, 1.7, 0.5)
    found = hog.detect_around(img, np.concatenate([cut, extra]))
    assert len(found) >= 1 and iou_matrix([found[0].box], [truth])[0, 0] >= 0.7


def test_more_stixel_candidates_give_a_person_behind_spurious_near_disparities_a_stixel():
    """Four small patches of nearer disparity hanging above a person (SGM outliers, a sign) are each tried and
    rejected before the person's disparity: with the default 4 tries the person's bands get no stixel, with
    the pedestrian mode's 8 they do, at its depth and height."""
    z = 10.0
    d = synthetic([(300, 320, z, 1.7)])
    for k, dd in enumerate((40.0, 36.0, 32.0, 28.0)):  # 30-row patches well above the road and the person
        d[20 + 30 * k:50 + 30 * k, 300:320] = dd
    g = estimate_ground(d, F, B, CY)
    bands = np.arange(60, 64)
    assert not stixels(d, g, F, B, CY).valid[bands].any()
    st = stixels(d, g, F, B, CY, pedestrian_stixel_config())
    assert st.valid[bands].all()
    np.testing.assert_allclose(st.depth[bands], z, rtol=0.02)
    np.testing.assert_allclose(st.height[bands], 1.7, atol=0.1)


def test_merged_searches_cover_every_box_and_still_find_the_person():
    img, gt = render_people(360, 640, [Person(cx=300.0, top=150.0, height=110.0)], seed=21)
    truth = np.asarray(gt[0], np.float64)
    # a wide obstacle's stixel windows: many overlapping boxes around the person, similar heights
    boxes = np.array([truth + [dx, 0, dx, dy] for dx in (-20, -10, 0, 10, 20) for dy in (-5, 0, 5)], np.float64)
    regions = merge_search_regions(boxes, (640, 360), 0.35, (0.85, 1.2), 1.25)
    assert len(regions) < len(boxes)
    for x0, y0, x1, y1 in boxes:  # every box's person sizes and centre are searched by some region
        h, cx, cy = y1 - y0, 0.5 * (x0 + x1), 0.5 * (y0 + y1)
        assert any(r[0] <= cx <= r[2] and r[1] <= cy <= r[3] and r[5] * r[4] <= 0.85 * h + 1e-9
                   and r[6] * r[4] >= 1.2 * h - 1e-9 for r in regions)
    # merge_scale 1 joins only boxes of one height (here the 5 of each of the 3 heights)
    assert len(merge_search_regions(boxes, (640, 360), 0.35, (0.85, 1.2), 1.0)) == 3
    det = HOGPedestrianDetector()
    found = det.detect_around(img, boxes)
    assert len(found) == 1 and iou_matrix([found[0].box], [truth])[0, 0] >= 0.5
    tall = boxes.copy()
    tall[:, 1] -= 60  # 1.5x taller: a different scale, not merged with the others
    assert len(merge_search_regions(np.concatenate([boxes, tall]), (640, 360), 0.35, (0.85, 1.2), 1.25)) \
        == len(regions) + len(merge_search_regions(tall, (640, 360), 0.35, (0.85, 1.2), 1.25))


@pytest.fixture(scope="module")
def street(tmp_path_factory):
    out = tmp_path_factory.mktemp("peds")
    generate_street(out, StreetConfig(frames=2, seed=2, n_pedestrians=40, n_parked_fill=0.3), progress=False)
    return out


def _frame(street, k):
    calib = read_stereo_calib(street / "calib.txt")
    labels = json.loads((street / "labels" / f"{k:06d}.json").read_text())
    disp = read_disparity(street / "disp_gt" / f"{k:06d}.png")
    ground = estimate_ground(disp, calib.focal, calib.baseline, calib.cy)
    st = stixels(disp, ground, calib.focal, calib.baseline, calib.cy, pedestrian_stixel_config(), cx=calib.cx)
    rgb = np.ascontiguousarray(cv2.imread(str(street / "image_2" / f"{k:06d}.png"))[:, :, ::-1])
    return calib, labels, disp, st, rgb


def test_simulated_people_keep_their_weight_and_stretched_boxes_lose_it(street):
    """Every fully visible simulated pedestrian of >= 40 px: its GT box weighs ~1 with the GT disparity, its
    metric height is its GT height; the same box twice as tall (feet kept) or raised by half its height does
    not."""
    people = 0
    for k in range(2):
        calib, labels, disp, st, _ = _frame(street, k)
        peds = [o for o in labels["objects"] if o["class"] == "pedestrian" and o.get("box_visible")
                and o["occluded"] < 0.05 and o["truncated"] == 0 and o["box"][3] - o["box"][1] >= 40]
        if not peds:
            continue
        boxes = np.array([o["box"] for o in peds], np.float64)
        h = boxes[:, 3] - boxes[:, 1]
        geo = geometry_factors(boxes, disp, st)
        assert (geo["factor"] >= 0.9).all(), geo
        np.testing.assert_allclose(geo["height"], [o["dimensions_hwl"][0] for o in peds], rtol=0.1)
        np.testing.assert_allclose(calib.focal * calib.baseline / geo["disparity"],
                                   [o["location_cam"][2] for o in peds], rtol=0.1)
        tall = boxes.copy()
        tall[:, 1] -= h
        raised = boxes - np.column_stack([0 * h, 0.5 * h, 0 * h, 0.5 * h])
        assert (geometry_factors(tall, disp, st)["factor"] < 0.05).all()
        assert (geometry_factors(raised, disp, st)["factor"] < 0.2).all()
        people += len(peds)
    assert people >= 4


def test_stereo_mode_finds_simulated_people_at_their_depth(street):
    found = 0
    hog = HOGPedestrianDetector(hit_threshold=0.0)
    for k in range(2):
        calib, labels, disp, st, rgb = _frame(street, k)
        dets = detect_pedestrians_stereo(hog, rgb, disp, obstacles(st, pedestrian_obstacle_config()))
        assert [d.score for d in dets] == sorted((d.score for d in dets), reverse=True)
        peds = [o for o in labels["objects"] if o["class"] == "pedestrian" and o.get("box_visible")]
        if not dets or not peds:
            continue
        iou = iou_matrix([d.box for d in dets], [o["box_visible"] for o in peds])
        for i, j in zip(*np.nonzero(iou >= 0.5)):
            assert dets[i].depth == pytest.approx(peds[j]["location_cam"][2], rel=0.15)
            found += 1
    assert found >= 1


def test_lower_threshold_adds_only_geometry_consistent_boxes(street):
    """With ``low_threshold`` the stereo mode keeps every box of the plain run (same boxes, same scores) and adds
    only boxes below the hit threshold whose disparity is known and whose geometry factor reaches
    ``low_min_factor``."""
    hog = HOGPedestrianDetector(hit_threshold=0.0)
    base_cfg = StereoPedestrianConfig(ground_boxes=False, low_threshold=None)
    low_cfg = StereoPedestrianConfig(ground_boxes=False, low_threshold=-0.5, low_min_factor=0.5)
    s_thr = 1 / (1 + np.exp(-hog.config.calibration_offset))  # calibrated score at raw 0
    added = 0
    for k in range(2):
        calib, labels, disp, st, rgb = _frame(street, k)
        blobs = obstacles(st, pedestrian_obstacle_config())
        base = detect_pedestrians_stereo(hog, rgb, disp, blobs, base_cfg)
        low = detect_pedestrians_stereo(hog, rgb, disp, blobs, low_cfg)
        # the low-scored windows rank after the others in every NMS: the plain run's boxes all survive
        kept = {d.box: d.score for d in low}
        assert all(kept.get(b.box) == pytest.approx(b.score) for b in base)
        extra = [d for d in low if d.box not in {b.box for b in base}]
        if extra:
            geo = geometry_factors(np.array([e.box for e in extra]), disp, st)
            assert np.isfinite(geo["disparity"]).all() and (geo["factor"] >= 0.5 - 1e-9).all()
            assert all(e.score < s_thr for e in extra)  # HOG score below the hit threshold, times the factor
            added += len(extra)
        # without the geometry there is no gate: the lower threshold is not applied
        off = PedestrianGeometryConfig(enabled=False)
        assert ([d.box for d in detect_pedestrians_stereo(hog, rgb, disp, blobs, dataclasses.replace(
                    low_cfg, geometry=off))]
                == [d.box for d in detect_pedestrians_stereo(hog, rgb, disp, blobs, dataclasses.replace(
                    base_cfg, geometry=off))])
    assert added >= 1


def test_bad_input_names_the_argument():
    d = synthetic([(300, 312, 10.0, 1.7)])
    st = stixels(d, estimate_ground(d, F, B, CY), F, B, CY)
    with pytest.raises(ValueError, match="disparity"):
        geometry_factors(np.array([[0.0, 0, 10, 10]]), d[:100], st)
    with pytest.raises(ValueError, match="blobs"):
        detect_pedestrians_stereo(HOGPedestrianDetector(), np.zeros((H, W, 3), np.uint8), d, [])
    with pytest.raises(ConfigError) as e:
        PedestrianGeometryConfig(min_height=2.0, max_height=1.5)
    assert e.value.key == "max_height"
    with pytest.raises(ConfigError) as e:
        StereoPedestrianConfig(scale_step=1.0)
    assert e.value.key == "scale_step"
    with pytest.raises(ValueError, match="merge_scale"):
        HOGPedestrianDetector().detect_around(np.zeros((H, W), np.uint8), np.array([[0.0, 0, 30, 60]]),
                                              merge_scale=0.5)


def test_bad_boxes_height_and_iou_name_the_argument():
    """Were: 'cannot convert float NaN to integer', numpy's reshape/convert messages; a NaN height gave no box
    and an infinite one a full-image box, silently."""
    d = synthetic([(300, 312, 10.0, 1.7)])
    st = stixels(d, estimate_ground(d, F, B, CY), F, B, CY)
    box = _person_box(300, 312, 10.0, 1.7)
    assert geometry_factors(box, d, st)["factor"] == pytest.approx(geometry_factors([box], d, st)["factor"])
    assert len(geometry_factors(np.zeros((0, 4)), d, st)["factor"]) == 0
    for bad in ([[np.nan, 0, 10, 10]], [[0, 0, np.inf, 10]], [[1, 2, 3]], "ab", [[None, 0, 1, 1]]):
        with pytest.raises(ValueError, match="boxes"):
            geometry_factors(bad, d, st)
        with pytest.raises(ValueError, match="boxes"):
            ground_person_boxes(bad, d, st, 1.7, 0.5)
    for h in (np.nan, np.inf, 0.0, -1.0, "1.7"):
        with pytest.raises(ValueError, match="height"):
            ground_person_boxes([box], d, st, h, 0.5)
    for iou in (np.nan, -0.1, 1.5, None):
        with pytest.raises(ValueError, match="min_iou"):
            ground_person_boxes([box], d, st, 1.7, iou)
