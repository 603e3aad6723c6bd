"""holoscene: sensor data -> consistent scene understanding.

Public API lives in the subpackages (``holoscene.stereo``, ``holoscene.grid``, ...); the C++ core is the
private extension ``holoscene._core``.
"""
from __future__ import annotations

from . import _core
from ._core import get_num_threads, hardware_threads

__version__ = "0.1.0"

__all__ = ["__version__", "set_num_threads", "get_num_threads", "hardware_threads", "build_info",
           "set_memory_limit", "get_memory_limit", "MAX_THREADS"]

MAX_THREADS = 1024  #: the largest thread count :func:`set_num_threads` accepts (as the C++ core)


def set_num_threads(n: int) -> None:
    """Set how many threads holoscene's C++ kernels use (``0``: all cores; at most ``MAX_THREADS``)."""
    if isinstance(n, bool) or not isinstance(n, int):
        raise ValueError(f"n must be an int, got {type(n).__name__}")
    if not 0 <= n <= MAX_THREADS:  # checked here too: an int beyond 32 bits never reaches pybind
        raise ValueError(f"n must be in [0, {MAX_THREADS}] (0: all cores), got {n}")
    _core.set_num_threads(n)


def set_memory_limit(limit: int | str | None) -> None:
    """Budget of one allocation whose size comes from the input (a grid, the SGM cost volume, knn results):
    bytes as an int or a string with a K/M/G/T suffix (``"16G"``); ``None`` or 0 restores the default
    (the environment variable ``HOLOSCENE_MEMORY_LIMIT``, else 4 GiB). Larger requests raise ValueError
    naming the argument and the bytes needed, before anything is allocated."""
    if limit is None:
        limit = 0
    if isinstance(limit, str):
        limit = _core.parse_bytes(limit.strip(), "limit")
    if isinstance(limit, bool) or not isinstance(limit, int) or not 0 <= limit < 2**63:
        raise ValueError(f"limit must be a number of bytes (int >= 0 or a string such as '16G'), got {limit!r}")
    _core.set_memory_limit(limit)


def get_memory_limit() -> int:
    """The budget in bytes of one input-sized allocation (see :func:`set_memory_limit`)."""
    return int(_core.memory_limit())


def build_info() -> list[dict]:
    """Versions of the linked C++ libraries, each proven by one small real call."""
    return list(_core.probe_dependencies())
