"""Fuzz harness: config files (Config.load, YAML and JSON) of the laser-map and street simulator configs."""
import sys

import numpy as np  # noqa: F401

from _common import feed_file, floats, main, rejected, scratch  # noqa: F401

from holoscene.pipelines.laser_map import LaserMapConfig
from holoscene.sim.street import StreetConfig


def test_one_input(data: bytes) -> None:
    if not data:
        return
    cls = LaserMapConfig if data[0] & 1 else StreetConfig
    name = "c.json" if data[0] & 2 else "c.yaml"
    cfg = feed_file(data[1:], name, cls.load)
    if cfg is not None:  # a config that loads dumps and loads back to itself
        assert cls.from_dict(cfg.to_dict()) == cfg


if __name__ == "__main__":
    main(test_one_input)
