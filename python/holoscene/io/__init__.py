"""Readers and writers for the ecosystem's file formats (one module per format family)."""
from .atomic import atomic_write, atomic_write_bytes

__all__ = ["atomic_write", "atomic_write_bytes"]
