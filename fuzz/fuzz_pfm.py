"""Fuzz harness: Middlebury PFM disparity reader (io.disparity.read_pfm)."""
import sys

import numpy as np  # noqa: F401

from _common import feed_file, floats, main, rejected, scratch  # noqa: F401

from holoscene.io.disparity import read_pfm


def test_one_input(data: bytes) -> None:
    d = feed_file(data, "d.pfm", read_pfm)
    if d is not None:  # what is read is a float32 (H, W) map, invalid pixels NaN (never inf)
        assert d.dtype == np.float32 and d.ndim == 2 and d.size > 0 and not np.isinf(d).any()


if __name__ == "__main__":
    main(test_one_input)
