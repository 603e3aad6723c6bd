"""SpilledRows: per-frame records of a long run on disk past one block, given back in order, the same rows
whatever happens to the temporary file (none can be made, the disk fills up half-way)."""
import errno
import tempfile
import tracemalloc

import numpy as np
import pytest

from holoscene.io import spill
from holoscene.io.spill import SpilledRows


@pytest.mark.parametrize("block", [1, 3, 1024])
def test_rows_come_back_in_order_at_any_point(block):
    rng = np.random.default_rng(block)
    rows = SpilledRows((4, 4), block=block)
    ref = []
    assert rows.array().shape == (0, 4, 4)
    for k in range(2500 if block > 1 else 40):
        T = rng.normal(size=(4, 4))
        rows.append(T)
        ref.append(T)
        if k % 97 == 0 or k < 8:
            np.testing.assert_array_equal(rows.array(), np.array(ref))
    got = rows.array()
    np.testing.assert_array_equal(got, np.array(ref))
    got[0] = 0.0  # copy-on-write: the rows on disk stay
    np.testing.assert_array_equal(rows.array()[0], ref[0])
    rows.close()
    np.testing.assert_array_equal(got[1:], np.array(ref[1:]))  # still valid after close
    assert len(rows) == len(ref)


def test_integer_rows():
    rows = SpilledRows((), np.int64, block=4)
    for i in range(11):
        rows.append(3 * i)
    assert rows.array().tolist() == [3 * i for i in range(11)]


def test_memory_held_is_one_block_however_many_rows():
    rows = SpilledRows((4, 4), block=256)
    tracemalloc.start()
    try:
        before = tracemalloc.take_snapshot()
        for _ in range(20000):  # 2.56 MB of rows
            rows.append(np.eye(4))
        grown = sum(s.size_diff for s in tracemalloc.take_snapshot().compare_to(before, "filename"))
    finally:
        tracemalloc.stop()
    assert grown < 2 * 256 * 128  # in memory they took 2.56 MB
    np.testing.assert_array_equal(rows.array(), np.broadcast_to(np.eye(4), (20000, 4, 4)))


def test_no_temporary_file_keeps_the_rows_in_memory(monkeypatch):
    def no_file(*a, **k):
        raise OSError(errno.EROFS, "Read-only file system")

    monkeypatch.setattr(tempfile, "TemporaryFile", no_file)
    rows = SpilledRows((2,), block=2)
    for i in range(7):
        rows.append([i, -i])
    assert rows.array().tolist() == [[i, -i] for i in range(7)]


def test_disk_full_half_way_goes_on_in_memory(monkeypatch):
    real = tempfile.TemporaryFile

    class FillsUp:  # a temporary file that takes two writes, then the disk is full
        def __init__(self, *a, **k):
            self.f, self.writes = real(*a, **k), 0

        def write(self, data):
            self.writes += 1
            if self.writes > 2:
                raise OSError(errno.ENOSPC, "No space left on device")
            return self.f.write(data)

        def __getattr__(self, name):
            return getattr(self.f, name)

    monkeypatch.setattr(spill.tempfile, "TemporaryFile", FillsUp)
    rows = SpilledRows((), np.float32, block=3)
    for i in range(20):
        rows.append(i / 2)
    assert rows.array().tolist() == [i / 2 for i in range(20)]


def test_block_must_be_positive():
    with pytest.raises(ValueError, match="block"):
        SpilledRows((4, 4), block=0)


def test_bad_arguments_are_value_errors_naming_them():
    for bad in (0, -1, 2.0, True):
        with pytest.raises(ValueError, match="block must be"):
            SpilledRows((2,), block=bad)
    for bad in (5, (-1,), (2.5,), "ab"):
        with pytest.raises(ValueError, match="shape must be"):
            SpilledRows(bad)
    with pytest.raises(ValueError, match=r"SpilledRows block of 1000000000000 rows .* would need"):
        SpilledRows((4,), block=10**12)  # checked against the memory budget before np.empty


def test_bad_dtype_and_rows_are_value_errors_naming_them():
    """Were: TypeError for an unknown dtype; object rows spilled as pointers and mapped back; numpy's message
    without the argument for a row of the wrong shape."""
    for bad in ("foo", object, [("a", "O")]):
        with pytest.raises(ValueError, match="dtype must"):
            SpilledRows((2,), bad)
    rows = SpilledRows((3,), block=2)
    for bad in ([1.0, 2.0], "abc", [1.0, 2.0, 3.0, 4.0]):
        with pytest.raises(ValueError, match="row must"):
            rows.append(bad)
    assert len(rows) == 0
    rows.append([1.0, 2.0, 3.0])
    np.testing.assert_array_equal(rows.array(), [[1.0, 2.0, 3.0]])


def test_empty_rows_past_one_block():
    """Rows of zero elements: past a block the zero-byte file could not be mapped (ValueError from mmap)."""
    rows = SpilledRows((0,), block=2)
    for _ in range(5):
        rows.append([])
    assert rows.array().shape == (5, 0)
