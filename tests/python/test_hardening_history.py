"""Issue 13 (soak): LaserOdometry kept every step (~1 KB per scan: 3 GB a day at 40 Hz); with
``history`` it keeps the last N and gives the same poses."""
from pathlib import Path

import numpy as np
import pytest

from holoscene.io import read_carmen
from holoscene.registration import LaserOdometry, LaserOdometryConfig

MALAGA = Path(__file__).resolve().parents[2] / "tests" / "data" / "malaga_localization_demo.carmen.log"


def test_bounded_history_keeps_the_last_steps_with_the_same_poses():
    log = read_carmen(MALAGA)
    full = LaserOdometry(LaserOdometryConfig(max_range=log.max_range))
    bounded = LaserOdometry(LaserOdometryConfig(max_range=log.max_range, history=10))
    for s in log.scans:
        for odo in (full, bounded):
            odo.update(s.ranges, s.angles, odom=s.laser_pose, timestamp=s.timestamp)
    assert len(full.steps) == len(log.scans) and len(bounded.steps) == 10
    assert [st.index for st in bounded.steps] == list(range(len(log.scans) - 10, len(log.scans)))
    np.testing.assert_array_equal(bounded.poses, full.poses[-10:])


def test_history_must_be_positive():
    with pytest.raises(ValueError, match="history: must be >= 1"):
        LaserOdometryConfig(history=0)
