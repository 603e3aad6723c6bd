"""
holoscene C++ core (private: use the public holoscene package)
"""
from __future__ import annotations
import typing
from . import stereo
from . import grid
from . import registration
from . import sim
from . import detect
from . import context
from . import cloud
from . import rgbd
__all__: list[str] = ['cloud', 'context', 'detect', 'get_num_threads', 'grid', 'hardware_threads', 'memory_limit', 'parse_bytes', 'probe_dependencies', 'registration', 'rgbd', 'set_memory_limit', 'set_num_threads', 'sim', 'stereo', 'version']
def get_num_threads() -> int:
    """
    Thread count of holoscene's C++ kernels.
    """
def hardware_threads() -> int:
    """
    Number of hardware threads of this machine.
    """
def memory_limit() -> int:
    """
    Budget in bytes of one input-sized allocation.
    """
def parse_bytes(text: str, name: str) -> int:
    """
    Bytes of '4294967296', '512M', '16G' (ValueError naming `name` otherwise).
    """
def probe_dependencies() -> list:
    """
    Run one small real call into each linked C++ dependency; list of dicts (name, version, call_ok, detail).
    """
def set_memory_limit(bytes: typing.SupportsInt | typing.SupportsIndex) -> None:
    """
    Budget in bytes of one input-sized allocation (0: the default, HOLOSCENE_MEMORY_LIMIT or 4 GiB).
    """
def set_num_threads(n: typing.SupportsInt | typing.SupportsIndex) -> None:
    """
    Set the thread count of holoscene's C++ kernels (0: all cores; n in [0, 1024]).
    """
def version() -> str:
    """
    Version of the C++ core.
    """
