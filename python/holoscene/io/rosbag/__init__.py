"""ROS bags in (and out, for tests and conversion) through rosbags: ROS 1 ``.bag``, ROS 2 bag folders,
``.db3`` and ``.mcap`` files, told apart by the path. Needs the optional extra ``holoscene[ros]``.

* :func:`read_laser_bag`: LaserScan + Odometry + tf -> a CarmenLog for ``holoscene laser-map``
* :func:`read_stereo_bag`: two Image/CompressedImage topics + CameraInfo -> rectified pairs, focal, baseline
* :class:`StreetBag`: stereo images + right CameraInfo + LaserScan (+ Odometry, tf) -> the street sequence
  interface of :class:`holoscene.io.street.StreetFolder` (``holoscene adas BAG``); :func:`write_street_bag`
* :func:`read_rgbd_bag`: colour + depth Image + CameraInfo (+ poses) -> frames like the TUM RGB-D reader's
* :func:`read_bag_trajectory`: the stamped poses of a PoseStamped / Odometry / ... topic (``eval trajectory``)
* :class:`BagWriter`: writes these messages (tests, benchmarks, conversions)

Topics are picked automatically when exactly one fits; otherwise a :class:`BagError` (a ValueError) lists
the candidates and names the flag to pass.
"""
from __future__ import annotations

import importlib

from .reader import Bag, BagError, is_bag

_LAZY = {"read_laser_bag": "laser", "BagLaserLog": "laser", "BagWriter": "writer",
         "read_stereo_bag": "stereo", "StereoPair": "stereo",
         "read_rgbd_bag": "rgbd", "BagRgbdSequence": "rgbd", "BagRgbdFrame": "rgbd", "bag_to_tum": "rgbd",
         "tum_folder": "rgbd", "open_rgbd": "rgbd", "read_bag_trajectory": "trajectory",
         "StreetBag": "street", "write_street_bag": "street"}

__all__ = ["Bag", "BagError", "is_bag", *_LAZY]


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value
