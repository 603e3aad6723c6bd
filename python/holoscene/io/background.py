"""Writing files on a worker thread while the caller computes the next frame (PNG encoding in OpenCV and file
I/O release the GIL, so on two cores the writes cost the pipeline little wall time)."""
from __future__ import annotations

from concurrent.futures import Future, ThreadPoolExecutor
from typing import Callable

__all__ = ["BackgroundWriter"]


class BackgroundWriter:
    """Runs submitted write calls in order on one worker thread. A failed write is re-raised by the next
    :meth:`submit` or by :meth:`close`, which waits for every write (call it before reporting success)."""

    def __init__(self) -> None:
        self._pool: ThreadPoolExecutor | None = ThreadPoolExecutor(1, thread_name_prefix="writer")
        self._pending: list[Future] = []

    def submit(self, fn: Callable, *args, **kwargs) -> Future:
        """Queue ``fn(*args, **kwargs)`` for the writer thread (an error it raised comes out here or at close);
        the returned future gives its result."""
        if self._pool is None:
            raise ValueError("BackgroundWriter: submit after close")
        for f in [f for f in self._pending if f.done()]:
            self._pending.remove(f)
            f.result()  # re-raises a failed write
        fut = self._pool.submit(fn, *args, **kwargs)
        self._pending.append(fut)
        return fut

    def close(self) -> None:
        """Wait for the submitted writes; re-raise the first failure."""
        if self._pool is None:
            return
        try:
            for f in self._pending:
                f.result()
        finally:
            self._pool.shutdown(wait=True)
            self._pool, self._pending = None, []

    def __enter__(self) -> "BackgroundWriter":
        return self

    def __exit__(self, exc_type, *exc) -> None:
        if exc_type is None:
            self.close()
            return
        try:  # already failing: wait for the writes (none may outlive the caller's cleanup), keep that error
            self.close()
        except Exception:  # noqa: BLE001
            pass
