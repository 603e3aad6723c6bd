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
from . import cloud
from . import rgbd
__all__: list[str] = ['cloud', 'detect', 'get_num_threads', 'grid', 'hardware_threads', 'probe_dependencies', 'registration', 'rgbd', 'set_num_threads', 'sim', 'stereo', 'version']
def get_num_threads() -> int:
    """
    Thread count of holoscene's C++ kernels.
    """
def hardware_threads() -> int:
    """
    Number of hardware threads of this machine.
    """
def probe_dependencies() -> list:
    """
    Run one small real call into each linked C++ dependency; list of dicts (name, version, call_ok, detail).
    """
def set_num_threads(n: typing.SupportsInt | typing.SupportsIndex) -> None:
    """
    Set the thread count of holoscene's C++ kernels (n <= 0: all cores).
    """
def version() -> str:
    """
    Version of the C++ core.
    """
