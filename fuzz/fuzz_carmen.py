"""Fuzz harness: CARMEN laser log reader (io.read_carmen)."""
import sys

import numpy as np  # noqa: F401

from _common import feed_file, floats, main, rejected, scratch  # noqa: F401

from holoscene.io import read_carmen


def test_one_input(data: bytes) -> None:
    log = feed_file(data, "l.carmen.log", read_carmen)
    if log is not None:
        for s in log.scans:  # every scan read has finite angles and non-negative readings
            assert np.all(np.isfinite(s.angles)) and np.all(s.ranges >= 0)
            assert all(np.isfinite(s.laser_pose)) and np.isfinite(s.timestamp)
        assert log.max_range is None or log.max_range > 0


if __name__ == "__main__":
    main(test_one_input)
