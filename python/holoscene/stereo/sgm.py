"""Semi-Global Matching stereo disparity (C++ kernel in ``holoscene._core.stereo``).

Pipeline: census transform (``census_width`` x ``census_height``) -> Hamming matching cost -> aggregation along
4 or 8 paths with penalties P1 and a P2 adapted to the intensity gradient -> winner-take-all -> parabola subpixel
refinement -> uniqueness and left-right consistency checks (with neighbour support) -> median -> speckle removal
-> optional hole filling.

Disparities searched: ``min_disparity <= d < max_disparity``; a left pixel ``(x, y)`` with disparity ``d``
matches the right pixel ``(x - d, y)``. The result is float32 (H, W) with NaN where the disparity is invalid.
"""
from __future__ import annotations

import dataclasses
import inspect
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import _core
from ..config import Config, fill_core

__all__ = ["SGMConfig", "SGM"]


@dataclass
class SGMConfig(Config):
    """Parameters of :class:`SGM` (a :class:`~holoscene.config.Config`: YAML/JSON load and dump).

    Attributes:
        max_disparity: one past the largest disparity searched (positive, at most the image width).
        min_disparity: smallest disparity searched (any int below ``max_disparity``, may be negative).
        paths: aggregation paths, 4 (horizontal + vertical) or 8 (plus diagonals).
        p1: penalty of a +-1 disparity change along a path (``1 <= p1 < p2``).
        p2: penalty of a larger jump (``p1 < p2 <= 4000``), adapted: ``max(p1 + 1, p2 * g / (g + |dI|))``.
        p2_gamma: ``g`` of the P2 adaptation to the intensity step ``|dI|``; ``<= 0`` disables it.
        census_width: census window width (odd); ``census_width * census_height - 1 <= 64``.
        census_height: census window height (odd).
        uniqueness: margin in percent (0..99) by which the best cost must beat every cost more than one
            disparity away; 0 disables the check.
        lr_max_diff: left-right consistency tolerance in pixels; negative disables the check.
        subpixel: parabola subpixel refinement.
        median: median filter of the valid disparities: 0 (off), 3 or 5.
        speckle_size: connected regions smaller than this (pixels) are invalidated; 0 disables.
        speckle_range: largest disparity step between neighbours of one region.
        fill: fill every invalid pixel (background of the nearest valid disparities along 8 directions,
            then a median), so that the output is dense.
        lr_support: a pixel rejected by the uniqueness check or by the left-right check, but by no more
            than one pixel over ``lr_max_diff``, is kept when at least this many of its 8 neighbours passed
            every check within 1 px of its disparity (0..8; 0 disables; needs ``lr_max_diff >= 0``).
    """

    max_disparity: int = 128
    min_disparity: int = 0
    paths: int = 8
    p1: int = 12
    p2: int = 90
    p2_gamma: float = 10.0
    census_width: int = 9
    census_height: int = 7
    uniqueness: int = 5
    lr_max_diff: int = 1
    subpixel: bool = True
    median: int = 3
    speckle_size: int = 100
    speckle_range: float = 1.0
    fill: bool = False
    lr_support: int = 7

    def check(self) -> None:
        # Range rules live in C++ (one owner); the image-width check happens in compute().
        self._params().validate(0)

    def _params(self) -> Any:
        return fill_core(_core.stereo.SGMParams(), self.to_dict().items())


class SGM:
    """Semi-Global Matching stereo matcher.

    ``SGM(max_disparity=128, min_disparity=0, paths=8, ...)`` takes the fields of :class:`SGMConfig`, in its
    order or by keyword (or use :meth:`from_config`). :meth:`compute` releases the GIL and runs on 1, 2, 4 or 8
    of ``holoscene.get_num_threads()`` threads (the forward and backward passes, each split by direction from 4
    threads on; docs/stereo_performance.md); the result does not depend on the thread count. The matcher keeps
    its buffers between calls of one image size; calls on one matcher from several threads are serialised.
    """

    def __init__(self, *args: Any, **fields: Any) -> None:
        self._config = SGMConfig(*args, **fields)
        self._impl = _core.stereo.SGM(self._config._params())

    @classmethod
    def from_config(cls, config: SGMConfig) -> "SGM":
        """Matcher with the parameters of ``config``."""
        if not isinstance(config, SGMConfig):
            raise ValueError(f"config must be an SGMConfig, got {type(config).__name__}")
        return cls(**config.to_dict())  # a copy: later changes to ``config`` do not reach the matcher

    @property
    def config(self) -> SGMConfig:
        """A copy of the parameters in use."""
        return dataclasses.replace(self._config)

    def compute(self, left: np.ndarray, right: np.ndarray) -> np.ndarray:
        """Disparity of ``left`` against ``right``.

        Args:
            left: (H, W) grey or (H, W, 3) RGB uint8 C-contiguous image of the left camera (rectified).
            right: image of the right camera, same shape and dtype.

        Returns:
            float32 (H, W) disparity, NaN where invalid (dense when ``fill=True``).

        Raises:
            ValueError: wrong dtype, shape, contiguity, sizes that disagree, or a disparity range that does
                not fit the image.
        """
        for name, img in (("left", left), ("right", right)):
            if not isinstance(img, np.ndarray):
                raise ValueError(f"{name} must be a numpy.ndarray, got {type(img).__name__}")
        return self._impl.compute(left, right)

    def __repr__(self) -> str:
        return f"SGM({self._config!r})"


# help(SGM) shows the config's fields and defaults (the one list of them is SGMConfig).
SGM.__init__.__signature__ = inspect.Signature(  # type: ignore[attr-defined]
    [inspect.Parameter("self", inspect.Parameter.POSITIONAL_OR_KEYWORD),
     *inspect.signature(SGMConfig).parameters.values()])
