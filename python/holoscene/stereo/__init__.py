"""Level-0 stereo: Semi-Global Matching disparity (``SGM``) and its configuration (``SGMConfig``)."""
from __future__ import annotations

from .sgm import SGM, SGMConfig
from .ground import GroundConfig, GroundEstimate, estimate_ground, u_disparity, v_disparity

__all__ = ["SGM", "SGMConfig", "GroundConfig", "GroundEstimate", "estimate_ground", "u_disparity", "v_disparity"]
