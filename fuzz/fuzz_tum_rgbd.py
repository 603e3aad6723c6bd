"""Fuzz harness: TUM RGB-D lists (rgb.txt, depth.txt, groundtruth.txt, intrinsics.json) through io.read_tum_rgbd."""
import sys

import numpy as np  # noqa: F401

from _common import feed_file, floats, main, rejected, scratch  # noqa: F401

from holoscene.io.tum_rgbd import read_tum_rgbd

_DIR = scratch("rgbd")
_DIR.mkdir(exist_ok=True)
_FILES = ("rgb.txt", "depth.txt", "groundtruth.txt", "intrinsics.json")


def test_one_input(data: bytes) -> None:
    parts = data.split(b"\0\0", 3)  # seed layout: rgb.txt NUL NUL depth.txt NUL NUL groundtruth NUL NUL json
    for name in _FILES:
        (_DIR / name).unlink(missing_ok=True)
    for name, part in zip(_FILES, parts):
        (_DIR / name).write_bytes(part)
    seq = rejected(lambda: read_tum_rgbd(_DIR))
    if seq is not None:
        for f in seq.frames:
            assert np.isfinite(f.timestamp)


if __name__ == "__main__":
    main(test_one_input)
