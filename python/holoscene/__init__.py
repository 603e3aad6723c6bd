"""holoscene: sensor data -> consistent scene understanding.

Public API lives in the subpackages (``holoscene.stereo``, ``holoscene.grid``, ...); the C++ core is the
private extension ``holoscene._core``.
"""
from __future__ import annotations

from . import _core
from ._core import get_num_threads, hardware_threads

__version__ = "0.1.0"

__all__ = ["__version__", "set_num_threads", "get_num_threads", "hardware_threads", "build_info"]


def set_num_threads(n: int) -> None:
    """Set how many threads holoscene's C++ kernels use (``n <= 0``: all cores)."""
    if isinstance(n, bool) or not isinstance(n, int):
        raise ValueError(f"n must be an int, got {type(n).__name__}")
    _core.set_num_threads(n)


def build_info() -> list[dict]:
    """Versions of the linked C++ libraries, each proven by one small real call."""
    return list(_core.probe_dependencies())
