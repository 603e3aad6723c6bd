"""Semi-Global Matching (placeholder while the C++ kernel lands; API is final)."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass
class SGMConfig:
    """Parameters of :class:`SGM`."""

    max_disparity: int = 128
    min_disparity: int = 0
    paths: int = 8
    fill: bool = False


class SGM:
    """Semi-Global Matching stereo: ``SGM(...).compute(left, right) -> float32 (H, W), NaN = invalid``."""

    def __init__(self, max_disparity: int = 128, min_disparity: int = 0, paths: int = 8, fill: bool = False) -> None:
        self.config = SGMConfig(max_disparity, min_disparity, paths, fill)

    def compute(self, left, right):
        from .. import _core

        return _core.stereo.sgm_compute(left, right, self.config)
