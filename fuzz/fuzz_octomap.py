"""Fuzz harness: OctoMap binary .bt reader (grid.OctoMap3D.load)."""
import sys

import numpy as np  # noqa: F401

from _common import feed_file, floats, main, rejected, scratch  # noqa: F401

from holoscene.grid import OctoMap3D

_Q = np.array([[0.0, 0.0, 0.0], [1.0, 2.0, 3.0]])


def test_one_input(data: bytes) -> None:
    m = feed_file(data, "m.bt", OctoMap3D.load)
    if m is not None:
        p = m.occupancy(_Q)
        assert p.shape == (2,)


if __name__ == "__main__":
    main(test_one_input)
