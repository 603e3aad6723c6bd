"""Per-frame records of a long run kept on disk instead of in the process's memory.

A run that keeps one small record per frame for its result (a pose, a frame index) grows by that record a frame,
however bounded the rest is: 136 bytes a frame are 350 MB a day at 30 Hz. :class:`SpilledRows` keeps one block
of rows in memory and appends every full block to an unlinked temporary file (``TMPDIR``; on a tmpfs that is
memory again, so point ``TMPDIR`` at a disk on such a machine); :meth:`SpilledRows.array` maps the file back
copy-on-write, so the rows are file-backed pages the system can drop, not the process's heap. Without a
temporary file (none can be made, or the disk fills up) the rows stay in memory, in blocks.
"""
from __future__ import annotations

import contextlib
import tempfile

import numpy as np

from .._validation import check_memory

__all__ = ["SpilledRows"]


class SpilledRows:
    """Rows of one ``shape`` and ``dtype`` appended one at a time; :meth:`array` gives them all, in order."""

    def __init__(self, shape: tuple[int, ...] = (), dtype=np.float64, block: int = 1024) -> None:
        if isinstance(block, bool) or not (isinstance(block, int) and block >= 1):
            raise ValueError(f"block must be an integer >= 1, got {block!r}")
        shape = tuple(shape) if isinstance(shape, (tuple, list)) else None
        if shape is None or not all(isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in shape):
            raise ValueError(f"shape must be a tuple of integers >= 0, got {shape!r}")
        try:
            dt = np.dtype(dtype)
        except TypeError:
            raise ValueError(f"dtype must be a numpy dtype, got {dtype!r}") from None
        if dt.hasobject:  # its bytes are pointers: written to the file they would not map back
            raise ValueError(f"dtype must hold no Python objects, got {dt}")
        self.shape, self.dtype, self.block = shape, dt, block
        check_memory(f"SpilledRows block of {block} rows of shape {shape}",
                     float(block) * float(np.prod(shape, dtype=np.float64)) * self.dtype.itemsize)
        self._buf = np.empty((block, *self.shape), self.dtype)
        self._row_bytes = self._buf[0].nbytes
        self._file = None
        self._kept: list[np.ndarray] = []  # full blocks when there is no temporary file
        self._flushed = 0  # rows in the file (or in _kept)
        self.n = 0

    def __len__(self) -> int:
        return self.n

    def append(self, row) -> None:
        """Add one row (anything numpy converts to ``shape``); a full block goes to the temporary file."""
        try:
            self._buf[self.n - self._flushed] = row
        except (TypeError, ValueError) as e:
            raise ValueError(f"row must convert to shape {self.shape} {self.dtype}: {e}") from None
        self.n += 1
        if self.n - self._flushed == self.block:
            self._spill(self._buf)
            self._flushed = self.n

    def _spill(self, rows: np.ndarray) -> None:
        if self._file is None and not self._kept and self._row_bytes:  # empty rows: no file (nothing to map)
            with contextlib.suppress(OSError):
                self._file = tempfile.TemporaryFile(prefix="holoscene-rows-")
        if self._file is not None:
            try:
                self._write_at_end(rows)
                return
            except OSError:  # the disk filled up: go on in memory with what the file holds
                self._to_memory()
        self._kept.append(rows.copy())

    def _write_at_end(self, rows: np.ndarray) -> None:
        self._file.seek(self._flushed * self._row_bytes)
        self._file.write(rows.tobytes())

    def _to_memory(self) -> None:
        self._file.seek(0)
        on_disk = self._file.read(self._flushed * self._row_bytes)
        self.close()
        self._kept = [np.frombuffer(on_disk, self.dtype).reshape(-1, *self.shape).copy()]

    def array(self) -> np.ndarray:
        """All rows, ``(n, *shape)``: a copy-on-write map of the temporary file (writes to it change nothing on
        disk); appending more rows afterwards does not change an array already returned."""
        tail = self._buf[: self.n - self._flushed]
        if self._file is not None:
            try:
                self._write_at_end(tail)  # not counted as flushed: later appends overwrite it
                self._file.flush()
                return np.asarray(np.memmap(self._file, self.dtype, "c", shape=(self.n, *self.shape)))
            except OSError:
                self._to_memory()
        return np.concatenate([*self._kept, tail]) if self._kept else tail.copy()

    def close(self) -> None:
        """Close the temporary file (arrays already returned stay valid: the map keeps the data)."""
        if self._file is not None:
            self._file.close()
            self._file = None
