"""Atomic writes: the target appears whole or not at all, with the usual permissions."""
import os
import stat

import pytest

from holoscene.io import atomic_write, atomic_write_bytes


def test_write_replaces_and_sets_umask_permissions(tmp_path):
    target = tmp_path / "out.bin"
    target.write_bytes(b"old")
    atomic_write_bytes(target, b"new")
    assert target.read_bytes() == b"new"
    mask = os.umask(0)
    os.umask(mask)
    assert stat.S_IMODE(target.stat().st_mode) == 0o666 & ~mask


def test_failed_write_keeps_old_file_and_leaves_no_temp(tmp_path):
    target = tmp_path / "out.bin"
    target.write_bytes(b"old")
    with pytest.raises(RuntimeError):
        with atomic_write(target) as fh:
            fh.write(b"partial")
            raise RuntimeError("interrupted")
    assert target.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["out.bin"]


def test_missing_directory_is_oserror(tmp_path):
    with pytest.raises(OSError, match="does not exist"):
        atomic_write_bytes(tmp_path / "nope" / "x.bin", b"")
