"""Fuzz harness: KITTI 16-bit disparity PNG reader (io.disparity.read_kitti_png)."""
import sys

import numpy as np  # noqa: F401

from _common import feed_file, floats, main, rejected, scratch  # noqa: F401

from holoscene.io.disparity import read_kitti_png


def test_one_input(data: bytes) -> None:
    d = feed_file(data, "d.png", read_kitti_png)
    if d is not None:
        assert d.dtype == np.float32 and d.ndim == 2
        v = d[~np.isnan(d)]
        assert v.size == 0 or (v.min() > 0 and v.max() < 256)


if __name__ == "__main__":
    main(test_one_input)
