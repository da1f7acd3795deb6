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
* The per-view stages: numpy, shapely and Embree release the GIL on large arrays, so a stage
  whose rows are independent (faces, edges, rays, pixel pairs) cuts them into contiguous parts
  (:func:`split_rows`, :func:`split_apply`) run at once by :func:`parallel_map`: one in the
  calling thread, the others on a pool kept per process (:func:`shared_pool`); many blocks of
  uneven cost (the pierce pass's) are taken in turn by :func:`parallel_blocks`'s lanes. Each row's
  result is the same whichever part holds it, so the drawing does not depend on the thread
  count. The count is :func:`stage_threads`'s (a ``Renderer(threads=N)`` draws inside
  ``stage_threads(N)``), by default the usable cores, at most 4.
"""

from __future__ import annotations

import contextlib
import itertools
import os
import queue
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Future, wait
from typing import Any, TypeVar

T = TypeVar("T")
R = TypeVar("R")

_lock = threading.Lock()
_embree_started = False
_embree_threads: int | None = None
_device = None  # the device that fixed the pool, kept alive with it
_pools: dict[tuple[int, int], WorkerPool] = {}
_local = threading.local()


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


class WorkerPool:
    """``threads`` daemon worker threads taking jobs from one queue: a worker never keeps the
    process from exiting (a pool of :mod:`concurrent.futures` is joined at exit)."""

    def __init__(self, threads: int) -> None:
        self._jobs: queue.SimpleQueue[tuple[Future[Any], Callable[[Any], Any], Any]] = queue.SimpleQueue()
        for k in range(threads):
            threading.Thread(target=self._work, name=f"lineart-{k}", daemon=True).start()

    def _work(self) -> None:
        while True:
            future, fn, x = self._jobs.get()
            if not future.set_running_or_notify_cancel():
                continue
            try:
                future.set_result(fn(x))
            except BaseException as e:  # noqa: BLE001 - the caller re-raises it
                future.set_exception(e)

    def submit(self, fn: Callable[[T], R], x: T) -> Future[R]:
        """``fn(x)`` on a worker; its future."""
        future: Future[R] = Future()
        self._jobs.put((future, fn, x))
        return future


def shared_pool(threads: int) -> WorkerPool:
    """A process-wide pool of ``threads`` worker threads, created once per size and process and
    then kept (starting threads per call costs milliseconds on a busy machine). Keyed by the
    process id too: a forked child never reuses its parent's (dead) workers."""
    key = (os.getpid(), threads)
    with _lock:
        pool = _pools.get(key)
        if pool is None:
            pool = _pools[key] = WorkerPool(threads)
        return pool


def parallel_map(fn: Callable[[T], R], items: Sequence[T], threads: int) -> list[R]:
    """``[fn(x) for x in items]`` in order, the first item in the calling thread and the others on
    :func:`shared_pool` (``threads - 1`` workers) when ``threads`` > 1: numpy and Embree release
    the GIL on large arrays. Called from a pool worker, it runs in that thread (no nesting)."""
    if threads <= 1 or len(items) <= 1 or getattr(_local, "worker", False):
        return [fn(x) for x in items]

    def job(x: T) -> R:
        _local.worker = True
        try:
            return fn(x)
        finally:
            _local.worker = False

    futures = [shared_pool(threads - 1).submit(job, x) for x in items[1:]]
    try:
        first = job(items[0])  # the caller is a worker too meanwhile: nested calls stay in it
    finally:
        wait(futures)  # no part outlives the call, even when one fails
    return [first, *(f.result() for f in futures)]


def parallel_blocks(fn: Callable[[int], R], n: int, threads: int) -> list[R]:
    """``[fn(0), ..., fn(n - 1)]`` in order, computed by ``threads`` lanes (as :func:`parallel_map`:
    the calling thread and the shared pool) that each take the next block not yet taken, so that
    blocks of uneven cost keep every lane busy. Each result goes to its own index: the list is
    the same whichever lane computed what."""
    lanes = max(1, min(threads, n))
    if lanes == 1:
        return [fn(k) for k in range(n)]
    out: list[Any] = [None] * n
    taken = itertools.count()  # next() on it is atomic under the GIL

    def lane(_: int) -> None:
        while (k := next(taken)) < n:
            out[k] = fn(k)

    parallel_map(lane, range(lanes), lanes)
    return out


def default_threads() -> int:
    """Threads a stage splits its arrays over unless told: the usable cores, at most 4."""
    return min(4, usable_cores())


def work_threads() -> int:
    """Threads the per-view stages split their arrays over: the innermost :func:`stage_threads`
    setting, else :func:`default_threads`."""
    work = getattr(_local, "work", None)
    return work if work is not None else default_threads()


@contextlib.contextmanager
def stage_threads(threads: int | None) -> Iterator[None]:
    """Inside the block (in this thread) the per-view stages split their arrays over ``threads``
    threads (None: :func:`default_threads`); a ``Renderer(threads=N)`` draws inside
    ``stage_threads(N)``."""
    old = getattr(_local, "work", None)
    _local.work = threads
    try:
        yield
    finally:
        _local.work = old


def split_rows(n: int, min_rows: int) -> list[tuple[int, int]]:
    """``[(start, stop), ...]``: ``range(n)`` cut into :func:`work_threads` contiguous parts of
    at least ``min_rows`` rows (one part when ``n`` is smaller)."""
    parts = max(1, min(work_threads(), n // max(1, min_rows)))
    bounds = [n * k // parts for k in range(parts + 1)]
    return list(itertools.pairwise(bounds))


def split_apply(fn: Callable[[slice], R], n: int, min_rows: int) -> list[R]:
    """``[fn(slice(a, b)), ...]`` over the parts of :func:`split_rows` ``(n, min_rows)``, in order,
    one per thread: for ``fn`` whose rows are independent, the parts' results concatenated are
    the result of one call over all rows."""
    spans = split_rows(n, min_rows)
    return parallel_map(lambda sp: fn(slice(sp[0], sp[1])), spans, len(spans))
