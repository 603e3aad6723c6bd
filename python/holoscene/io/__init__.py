"""Readers and writers for the ecosystem's file formats (one module per format family).

The main readers and writers are available here; each is imported from its module on first use, so
``import holoscene.io`` stays cheap (no OpenCV until a TUM RGB-D or PNG function is used). This package
imports nothing above it (no grid, sim, ...):

* disparity maps (Middlebury PFM, KITTI PNG): :func:`read_disparity`, :func:`write_disparity`
* CARMEN laser logs: :func:`read_carmen`, :func:`write_carmen`, :class:`CarmenWriter`
* TUM trajectories: :func:`read_tum`, :func:`write_tum`
* ROS map_server maps: :func:`read_map_server`, :func:`write_map_server`
* TUM RGB-D sequences: :func:`read_tum_rgbd`, :class:`TumRgbdWriter`
* KITTI-style stereo calibration (``calib.txt``): :func:`read_stereo_calib`
* street sequences (the simulator's folder or a ROS bag) for the ADAS pipeline: :func:`open_street`
"""
from __future__ import annotations

import importlib

from .atomic import atomic_write, atomic_write_bytes

#: public name -> submodule that defines it (imported on first access)
_LAZY = {
    "read_disparity": "disparity", "write_disparity": "disparity",
    "CarmenLog": "carmen", "LaserScan": "carmen", "CarmenWriter": "carmen",
    "read_carmen": "carmen", "write_carmen": "carmen",
    "read_tum": "tum", "write_tum": "tum",
    "MapServerMap": "mapserver", "read_map_server": "mapserver", "write_map_server": "mapserver",
    "Intrinsics": "tum_rgbd", "TumRgbdSequence": "tum_rgbd", "TumRgbdWriter": "tum_rgbd",
    "read_tum_rgbd": "tum_rgbd",
    "StereoCalibration": "kitti", "read_stereo_calib": "kitti",
    "read_image": "images",
    "StreetFolder": "street", "StreetFrame": "street", "open_street": "street",
}

__all__ = ["atomic_write", "atomic_write_bytes", *_LAZY]


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value  # later look-ups skip __getattr__
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
