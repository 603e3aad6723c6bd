"""The merged yaw of a thin object (extraction.merge_observations, elongation-weighted yaw) against the ground
truth: per-frame footprints fitted by cv2.minAreaRect (as the C++ box fit does) to noisy points of a phone's top,
some frames seeing all of it, others only a corner patch (a few points: any yaw). The exact score-weighted mean
(elongation_yaw=False) is the peer."""
import math

import cv2
import numpy as np
import pytest

from holoscene.scenegraph import Box3D
from holoscene.scenegraph.extraction import (ExtractionConfig, Observation, _yaw_weights, extract_objects,
                                             merge_observations)

GT_YAW, GT_SIZE = 0.3, (0.15, 0.07)


def fitted_view(rng, frame, partial: bool) -> Observation:
    """One frame's box: minAreaRect of points sampled on the whole top, or on a corner patch of it."""
    lo = np.array([0.5 * GT_SIZE[0] - 0.05, 0.5 * GT_SIZE[1] - 0.045]) if partial else -0.5 * np.array(GT_SIZE)
    hi = 0.5 * np.array(GT_SIZE)
    local = rng.uniform(lo, hi, (12 if partial else 60, 2)) + rng.normal(0, 0.004, (12 if partial else 60, 2))
    c, s = math.cos(GT_YAW), math.sin(GT_YAW)
    world = local @ np.array([[c, s], [-s, c]]) + np.array([1.0, 2.0])
    (cx, cy), (w, h), ang = cv2.minAreaRect(world.astype(np.float32))
    box = Box3D((cx, cy, 0.75), (max(w, 0.01), max(h, 0.01), 0.01), math.radians(ang))
    return Observation(frame, "phone", float(rng.uniform(0.5, 0.9)), box)


def yaw_error_deg(yaw: float) -> float:
    d = (yaw - GT_YAW) / (math.pi / 2)
    return abs(d - round(d)) * 90.0


def test_mean_yaw_error_over_draws_below_the_plain_mean():
    errs = {True: [], False: []}
    for seed in range(40):
        rng = np.random.default_rng(seed)
        obs = [fitted_view(rng, k, partial=k % 2 == 1) for k in range(10)]
        for on in errs:
            errs[on].append(yaw_error_deg(merge_observations(obs, elongation_yaw=on).box.yaw))
    assert np.mean(errs[True]) < 0.9 * np.mean(errs[False])
    assert np.mean(errs[True]) < 3.0  # degrees, against the GT yaw


def test_equally_elongated_views_keep_the_score_weighted_mean():
    """All footprints equally elongated: the weights are the scores times one factor, the plain mean."""
    rng = np.random.default_rng(3)
    obs = [fitted_view(rng, k, partial=False) for k in range(6)]
    for o in obs:
        o.box = Box3D(o.box.center, (0.1, 0.05, 0.01), o.box.yaw)
    assert merge_observations(obs, elongation_yaw=True).box.yaw == pytest.approx(merge_observations(obs, elongation_yaw=False).box.yaw)


def test_yaw_weights_of_a_square_and_a_line():
    sq = Observation(0, "box", 1.0, Box3D((0, 0, 0), (0.2, 0.2, 0.1), 0.0))
    line = Observation(1, "box", 1.0, Box3D((0, 0, 0), (0.3, 0.01, 0.1), 0.0))
    w = _yaw_weights([sq, line], np.array([1.0, 1.0]))
    assert w[0] == pytest.approx(0.05) and w[1] == pytest.approx(0.29 / 0.31)


def test_size_follows_the_weighted_yaw():
    """The sizes are put on the merged yaw's axes: the long side stays the long side."""
    rng = np.random.default_rng(7)
    obs = [fitted_view(rng, k, partial=k % 3 == 1) for k in range(10)]
    m = merge_observations(obs, elongation_yaw=True)
    assert max(m.box.size[:2]) == pytest.approx(GT_SIZE[0], abs=0.03)


def test_extract_objects_option_against_the_ground_truth():
    """ExtractionConfig.elongation_yaw reaches extract_objects: one phone, its merged yaw nearer the GT's on
    average than the default (off) extraction's."""
    err = {True: [], False: []}
    for seed in range(40):
        rng = np.random.default_rng(seed)
        obs = [fitted_view(rng, k, partial=k % 2 == 1) for k in range(10)]
        for on in err:
            objs = extract_objects(obs, ExtractionConfig(elongation_yaw=on))
            assert len(objs) == 1
            err[on].append(yaw_error_deg(objs[0].box.yaw))
    assert np.mean(err[True]) < 0.9 * np.mean(err[False])
