"""Fuzz harness: TUM trajectory reader (io.read_tum)."""
import sys

import numpy as np  # noqa: F401

from _common import feed_file, floats, main, rejected, scratch  # noqa: F401

from holoscene.io import read_tum


def test_one_input(data: bytes) -> None:
    r = feed_file(data, "t.tum", read_tum)
    if r is not None:
        t, T = r
        assert np.all(np.isfinite(t)) and np.all(np.isfinite(T))
        for R in T[:, :3, :3]:  # every pose read is rigid
            assert np.allclose(R.T @ R, np.eye(3), atol=1e-6) and np.linalg.det(R) > 0


if __name__ == "__main__":
    main(test_one_input)
