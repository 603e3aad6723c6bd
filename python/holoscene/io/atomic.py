"""Atomic file output: write to a temporary file beside the target, then rename over it.

Temporary names carry the writer's process id (``.<name>.<pid>.<random>.tmp``), so a run that was killed
(``kill -9``, power loss) leaves a file the next write into that directory recognises as stale and removes.
:func:`atomic_directory` does the same for a result of several files: they are written into a temporary
folder and moved into place only when all of them are complete. :func:`set_fsync` (CLI ``--fsync``, or the
environment variable ``HOLOSCENE_FSYNC=1``) makes every write reach the disk before the rename.
"""
from __future__ import annotations

import contextlib
import os
import re
import shutil
import tempfile
from pathlib import Path
from typing import Iterator

_FSYNC = os.environ.get("HOLOSCENE_FSYNC", "") not in ("", "0")
_TMP = re.compile(r"^\..+\.(\d+)\.[A-Za-z0-9_]+\.tmp$")  # .<name>.<pid>.<random>.tmp


def set_fsync(enabled: bool) -> None:
    """fsync each output file before its rename and the directory after it, so a finished write survives a
    power loss (slower: off by default)."""
    global _FSYNC
    _FSYNC = bool(enabled)


def fsync_enabled() -> bool:
    return _FSYNC


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _pid_alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # exists but belongs to someone else
        return True
    return True


def remove_stale_temporaries(directory: str | os.PathLike) -> list[Path]:
    """Remove the temporary files and folders of holoscene writers that died in ``directory`` (their process
    id is no longer running); returns what was removed. Temporaries of live writers are left alone."""
    removed = []
    try:
        entries = list(os.scandir(directory))
    except OSError:
        return removed
    for e in entries:
        m = _TMP.match(e.name)
        if not m or _pid_alive(int(m.group(1))):
            continue
        with contextlib.suppress(OSError):
            if e.is_dir(follow_symlinks=False):
                shutil.rmtree(e.path)
            else:
                os.unlink(e.path)
            removed.append(Path(e.path))
    return removed


def _fsync_dir(directory: Path) -> None:
    fd = os.open(directory, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def temporary_path(target: str | os.PathLike, directory: bool = False) -> Path:
    """A new empty temporary file (or folder) beside ``target``, named so that a later run can tell it is
    stale; stale ones of dead writers in that directory are removed first."""
    target = Path(target)
    if not target.parent.exists():
        raise OSError(f"path: directory {str(target.parent)!r} does not exist")
    remove_stale_temporaries(target.parent)
    prefix, suffix = f".{target.name}.{os.getpid()}.", ".tmp"
    if directory:
        return Path(tempfile.mkdtemp(prefix=prefix, suffix=suffix, dir=target.parent))
    fd, tmp = tempfile.mkstemp(prefix=prefix, suffix=suffix, dir=target.parent)
    os.close(fd)
    return Path(tmp)


def commit(tmp: str | os.PathLike, target: str | os.PathLike) -> None:
    """Rename the finished temporary file ``tmp`` over ``target`` (fsync first when enabled)."""
    tmp, target = Path(tmp), Path(target)
    os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the file the usual permissions
    if _FSYNC:
        fd = os.open(tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
    os.replace(tmp, target)
    if _FSYNC:
        _fsync_dir(target.parent)


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike, mode: str = "wb") -> Iterator:
    """Open a temporary file next to ``path``; on success it replaces ``path``, on error it is removed,
    so an interrupted run never leaves a torn file."""
    tmp = temporary_path(path)
    try:
        with open(tmp, mode) as fh:
            yield fh
            if _FSYNC:
                fh.flush()
                os.fsync(fh.fileno())
        commit(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_write(path, "wb") as fh:
        fh.write(data)


@contextlib.contextmanager
def atomic_directory(path: str | os.PathLike) -> Iterator[Path]:
    """All-or-nothing output of several files into the directory ``path`` (created if missing).

    Yields a temporary folder beside ``path``; write every file of the result there. When the block ends
    without error, the files are moved into ``path`` (a rename each: no data is written then, so a full disk
    cannot strike half-way; files of the same name are replaced, other files in ``path`` are kept). On
    error the folder is removed and ``path`` is as it was (not even created)."""
    target = Path(path)
    if target.exists() and not target.is_dir():
        raise OSError(f"out_dir: {str(target)!r} exists and is not a directory")
    if not target.parent.exists():
        target.parent.mkdir(parents=True, exist_ok=True)
    tmp = temporary_path(target, directory=True)
    try:
        yield tmp
        names = sorted(os.listdir(tmp))
        if _FSYNC:
            for name in names:
                if (tmp / name).is_file():
                    fd = os.open(tmp / name, os.O_RDONLY)
                    try:
                        os.fsync(fd)
                    finally:
                        os.close(fd)
        if not target.exists():
            os.chmod(tmp, 0o777 & ~_umask())
            os.replace(tmp, target)  # one rename: the whole result appears at once
        else:
            for name in names:
                dst = target / name
                if dst.is_dir() and not (tmp / name).is_dir():
                    raise OSError(f"out_dir: {str(dst)!r} is a directory, cannot replace it by a file")
                if dst.is_dir():
                    shutil.rmtree(dst)
                os.replace(tmp / name, dst)
            os.rmdir(tmp)
        if _FSYNC:
            _fsync_dir(target)
            _fsync_dir(target.parent)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


@contextlib.contextmanager
def atomic_files(*targets: str | os.PathLike) -> Iterator[list[Path]]:
    """All-or-nothing output of several files of one directory (a result and its ``.config.yaml``): yields
    one path per target, of the same name, in a temporary folder beside; when the block ends without error
    they are renamed into place together (:func:`atomic_directory`), on error none of the targets changes."""
    paths = [Path(t).resolve() for t in targets]
    if len({p.parent for p in paths}) != 1:
        raise ValueError(f"atomic_files: the targets must share one directory, got {[str(p) for p in paths]}")
    with atomic_directory(paths[0].parent) as tmp:
        yield [tmp / p.name for p in paths]
