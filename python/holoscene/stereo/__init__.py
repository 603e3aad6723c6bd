"""Level-0 stereo: Semi-Global Matching disparity (``SGM``) and its configuration (``SGMConfig``)."""
from __future__ import annotations

from .sgm import SGM, SGMConfig

__all__ = ["SGM", "SGMConfig"]
