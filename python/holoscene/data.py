"""Built-in data that needs no download.

``stereo_motorcycle()``: the Middlebury 2014 "Motorcycle" pair as shipped (down-sampled by 4, 741x500) in
scikit-image, with its ground-truth disparity and the calibration of the down-sampled images (from
scikit-image's documentation of ``skimage.data.stereo_motorcycle``, itself from Middlebury's calib.txt).
scikit-image marks pixels without ground truth as ``inf`` (its docstring says NaN); here they are NaN, following
holoscene's convention. The valid ground truth spans about 7.2 to 59.9 px.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["StereoPair", "stereo_motorcycle"]


@dataclass(frozen=True)
class StereoPair:
    """A rectified stereo pair with ground truth and calibration.

    ``left``/``right``: HxWx3 uint8 RGB; ``disparity``: float32 (H, W), NaN = no ground truth.
    ``focal`` and ``cx``/``cy`` in px, ``baseline`` in m, ``doffs`` = cx_right - cx_left in px (Middlebury:
    depth ``Z = baseline * focal / (d + doffs)``)."""

    name: str
    left: np.ndarray
    right: np.ndarray
    disparity: np.ndarray
    focal: float
    baseline: float
    cx: float
    cy: float
    doffs: float
    min_disparity: int
    max_disparity: int


def _skimage_data():
    try:
        import skimage.data as skdata
    except ImportError as exc:  # pragma: no cover - exercised only without scikit-image
        raise ImportError(
            "holoscene.data.stereo_motorcycle needs scikit-image (it ships the Middlebury Motorcycle pair): "
            "pip install scikit-image"
        ) from exc
    return skdata


def stereo_motorcycle() -> StereoPair:
    """The Middlebury 2014 Motorcycle pair (741x500) with ground truth, from scikit-image (no download)."""
    skdata = _skimage_data()
    left, right, disp = skdata.stereo_motorcycle()
    disp = np.asarray(disp, dtype=np.float32)
    disp = np.where(np.isfinite(disp), disp, np.float32(np.nan)).astype(np.float32)
    return StereoPair(
        name="middlebury2014-motorcycle-quarter",
        left=np.ascontiguousarray(left, dtype=np.uint8),
        right=np.ascontiguousarray(right, dtype=np.uint8),
        disparity=disp,
        focal=994.978,
        baseline=0.193001,
        cx=311.193,
        cy=254.877,
        doffs=31.086,
        min_disparity=0,
        max_disparity=64,
    )
