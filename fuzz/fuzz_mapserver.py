"""Fuzz harness: ROS map_server YAML + PGM reader (io.read_map_server)."""
import sys

import numpy as np  # noqa: F401

from _common import feed_file, floats, main, rejected, scratch  # noqa: F401

from holoscene.io import read_map_server

_DIR = scratch("map")
_DIR.mkdir(exist_ok=True)


def test_one_input(data: bytes) -> None:
    yaml_part, _, pgm_part = data.partition(b"\0PGM\0")  # seed layout: map.yaml NUL PGM NUL map.pgm
    (_DIR / "map.yaml").write_bytes(yaml_part)
    (_DIR / "map.pgm").write_bytes(pgm_part)
    m = rejected(lambda: read_map_server(_DIR / "map.yaml"))
    if m is not None:
        assert m.resolution > 0 and 0 <= m.free_thresh < m.occupied_thresh <= 1
        assert m.image.ndim == 2 and m.image.size > 0
        m.occupancy()


if __name__ == "__main__":
    main(test_one_input)
