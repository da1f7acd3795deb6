"""Thread counts of the native libraries the pipeline runs on: Embree (via TBB) and BLAS.

Nothing here runs unless asked for (``Renderer(threads=N)``, ``lineart render --threads N``, a
batch worker's share of the cores): a library must not change process-wide state on its own.

* Embree: ``embreex`` exposes no device configuration, so Embree's ``threads=N`` setting cannot
  be passed. Embree (and TBB under it) size their thread pool from the process's CPU affinity
  mask when the process creates its first Embree device, and keep that size. So
  :func:`limit_embree_threads` narrows the affinity mask to ``N`` CPUs, creates a device (which
  fixes the pool at ``N`` threads, ``N - 1`` workers plus the caller), and restores the mask at
  once. It only works before the process's first Embree device; it says whether it did.
* BLAS (OpenBLAS, MKL, ...): :func:`blas_threads` limits them for the duration of a ``with``
  block through ``threadpoolctl``, then restores them.
"""

from __future__ import annotations

import contextlib
import os
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any

_lock = threading.Lock()
_embree_started = False
_embree_threads: int | None = None
_device = None  # the device that fixed the pool, kept alive with it


def usable_cores() -> int:
    """CPUs this process may run on (its affinity mask), at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def check_threads(threads: int | None) -> int | None:
    """``threads`` validated: None (library defaults) or a whole number of 1 or more."""
    from lineart.core.errors import OptionError

    if threads is None:
        return None
    if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
        raise OptionError(f"threads must be a whole number of 1 or more, got {threads!r}")
    return int(threads)


def embree_started() -> None:
    """Record that the process has created an Embree device (the pool size is now fixed)."""
    global _embree_started
    _embree_started = True


def limit_embree_threads(threads: int) -> bool:
    """Fix Embree's thread pool at ``threads`` for the rest of the process (see module doc).

    Returns True when the limit took effect (or was already this value), False when an Embree
    device already existed (the pool keeps its size) or the platform has no affinity masks."""
    global _embree_started, _embree_threads, _device
    with _lock:
        if _embree_threads == threads:
            return True
        if _embree_started or not hasattr(os, "sched_setaffinity"):
            return False
        from embreex import rtcore

        mask = os.sched_getaffinity(0)
        want = sorted(mask)[: max(1, min(threads, len(mask)))]
        try:
            os.sched_setaffinity(0, want)
            device = rtcore.EmbreeDevice()  # reads the mask; Embree and TBB keep the size
        finally:
            os.sched_setaffinity(0, mask)
        _device = device
        _embree_started = True
        _embree_threads = threads
        return True


@contextlib.contextmanager
def blas_threads(threads: int | None) -> Iterator[None]:
    """Limit BLAS thread pools to ``threads`` inside the block (None: no change). Needs
    ``threadpoolctl``."""
    if threads is None:
        yield
        return
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=threads):
        yield


class Background:
    """``fn(*args)`` run in a thread of its own when ``start`` (numpy releases the GIL in its
    large array operations), else in the caller's when :meth:`result` first asks for it.
    :meth:`discard` waits for a started call and drops its result (never leave work behind).
    ``started`` / ``ended`` are the ``time.perf_counter()`` seconds when the call ran."""

    def __init__(self, fn: Callable[..., Any], *args: Any, start: bool) -> None:
        self._fn, self._args = fn, args
        self._ran = False
        self._value: Any = None
        self._error: BaseException | None = None
        self._thread: threading.Thread | None = None
        self.started = self.ended = time.perf_counter()
        if start:
            self._thread = threading.Thread(target=self._run, name="lineart-background", daemon=True)
            self._thread.start()

    @property
    def seconds(self) -> float:
        """How long the call ran (0 before it ran)."""
        return self.ended - self.started

    def _run(self) -> None:
        self.started = time.perf_counter()
        try:
            self._value = self._fn(*self._args)
        except Exception as e:  # noqa: BLE001 - re-raised in the caller's thread by result()
            self._error = e
        self.ended = time.perf_counter()
        self._ran = True

    def result(self) -> Any:
        """The call's value (raises its exception)."""
        if self._thread is not None:
            self._thread.join()
        elif not self._ran:
            self._run()
        if self._error is not None:
            raise self._error
        return self._value

    def discard(self) -> None:
        """Wait for a started call to finish; its value and any exception are dropped."""
        if self._thread is not None:
            self._thread.join()
        self._value = None
