"""Voxel downsampling of the laser odometry's local map: the C++ kernel against the numpy reference (exactly),
and the incrementally kept local map against downsampling the raw keyframe history."""
from __future__ import annotations

import numpy as np
import pytest

from holoscene.registration import LaserOdometry, LaserOdometryConfig, scan_to_points, voxel_downsample
from holoscene.registration.odometry import _transform

from test_icp import raycast, se2


def numpy_voxel_downsample(points: np.ndarray, voxel: float) -> np.ndarray:
    """The reference (the former Python implementation): first point of every cell, order preserved."""
    if voxel <= 0 or len(points) == 0:
        return points
    keys = np.floor(points / voxel).astype(np.int64)
    key = (keys[:, 0] << 32) ^ (keys[:, 1] & 0xFFFFFFFF)
    _, first = np.unique(key, return_index=True)
    return np.ascontiguousarray(points[np.sort(first)])


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("voxel", [0.013, 0.05, 0.5, 3.0])
def test_matches_the_numpy_reference_exactly(seed, voxel):
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-20, 20, size=(4000, 2))
    # points on cell edges (floor exactly at the boundary), repeats and negative zero
    edges = np.round(rng.uniform(-40, 40, size=(500, 2))) * voxel
    pts = np.concatenate([pts, edges, pts[:300], [[-0.0, 0.0], [0.0, -0.0]]])
    rng.shuffle(pts)
    got, want = voxel_downsample(pts, voxel), numpy_voxel_downsample(pts, voxel)
    assert got.dtype == np.float64 and got.flags.c_contiguous
    assert np.array_equal(got, want) and len(got) < len(pts)


def test_key_collisions_and_edge_cases_match_the_reference():
    # y cells 2**32 apart share the reference's 64-bit key: both implementations keep one of them
    far = np.array([[1.0, 0.5], [1.0, 0.5 + 2.0**32], [-3.0, -2.0**33 + 0.25], [-3.0, 0.25]])
    assert np.array_equal(voxel_downsample(far, 1.0), numpy_voxel_downsample(far, 1.0))
    assert len(voxel_downsample(far, 1.0)) == 2
    one = np.array([[0.3, 0.4]])
    assert np.array_equal(voxel_downsample(one, 0.05), one)
    empty = np.zeros((0, 2))
    assert voxel_downsample(empty, 0.05).shape == (0, 2)
    pts = np.random.default_rng(1).normal(size=(50, 2))
    assert voxel_downsample(pts, 0.0) is pts  # no downsampling
    for bad in (np.nan, np.inf):
        with pytest.raises(ValueError, match="finite"):
            voxel_downsample(np.array([[0.0, 0.0], [bad, 1.0]]), 0.05)
    with pytest.raises(ValueError, match="points"):
        voxel_downsample(np.zeros((4, 3)), 0.05)


@pytest.mark.parametrize("voxel", [0.05, 0.2])
def test_local_map_equals_downsampling_the_raw_keyframe_history(voxel):
    rng = np.random.default_rng(7)
    cfg = LaserOdometryConfig(max_range=30.0, local_map_keyframes=3, map_voxel=voxel, keyframe_distance=0.15)
    lo = LaserOdometry(cfg)
    T = se2(-4.5, -2.5, 0.0)
    raw: list[np.ndarray] = []  # world points of every keyframe, as the former implementation kept them
    for k in range(30):
        T = T @ se2(0.1, 0.0, 0.05 if k >= 10 else 0.0)
        r, a = raycast(T, noise=0.01, rng=rng)
        step = lo.update(r, a, odom=T)
        if step.keyframe:
            raw.append(_transform(step.T_world_laser, scan_to_points(r, a, cfg.max_range, cfg.min_range)))
        assert np.array_equal(lo.local_map(), numpy_voxel_downsample(np.concatenate(raw[-3:]), voxel))
    assert sum(s.keyframe for s in lo.steps) > 6  # the window has dropped keyframes
    assert not any(s.index > 0 and not s.used_icp for s in lo.steps)
