"""Running a batch: tasks (the jobs of one mesh, rendered with one kept
:class:`~lineart.recipe.Renderer`), local worker processes with crash recovery, a Dask cluster,
and :func:`run`, which skips up-to-date outputs (``resume``) and collects a
:class:`~lineart.batch.report.BatchReport`.
"""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import Any

import lineart.recipe as recipe
from lineart.batch.jobs import Job, failure_reason, job_hash, write_output
from lineart.batch.plan import check_unique
from lineart.batch.report import BatchReport, JobResult
from lineart.core.errors import LineartError, OptionError
from lineart.recipe import file_digest

#: Per-mesh stages of ``drawing.stats['seconds']``: paid once per loaded mesh, not per view.
MESH_STAGES = ("import", "load", "clean", "embree_scene", "intersections")
#: Where a worker writes its outputs: ``write`` (the worker) or ``stream`` (sent back, the caller writes).
RESULT_MODES = ("write", "stream")

JobResultFn = Callable[["JobResult"], None]


def render_job(renderer: Any, job: Job, digest: str | None = None) -> tuple[Any, str | bytes]:
    """Draw one job with a :class:`~lineart.recipe.Renderer` of its mesh (the recipe of every
    front end). Returns the :class:`~lineart.drawing.Drawing` and the document in the output's
    format (its suffix): SVG text, or the file's bytes (``.pdf``, ``.dxf``, ``.png``, ``.hpgl``:
    any format of :func:`lineart.drawing.writer_formats`), as ``lineart render -o`` writes it."""
    opts = job.drawing_options()
    cam = None if job.view.kind == "named" else job.view.resolve(renderer)
    drawing = recipe.make(renderer, cam, opts, camera_req=job.camera_request())
    t = time.perf_counter()
    fmt = job.format
    svg = drawing.svg_string() if fmt == "svg" else recipe.document_bytes(drawing, opts, fmt)
    drawing.stats.setdefault("seconds", {})[fmt] = time.perf_counter() - t
    return drawing, svg


def _stored_metadata(path: str) -> dict[str, Any] | None:
    """The lineart metadata of a complete SVG (or PDF) at ``path`` (None if absent or
    incomplete, and for formats that keep no settings: those jobs are always redone)."""
    from lineart.output.svg import read_metadata

    if path.lower().endswith(".pdf"):
        try:
            from lineart.output.pdf import read_metadata as read_pdf_metadata

            return read_pdf_metadata(path)
        except Exception:  # noqa: BLE001 - absent, partial or unreadable: not up to date
            return None
    if not path.lower().endswith(".svg"):
        return None
    try:
        with open(path, "rb") as fh:
            head = fh.read(1 << 18)
            fh.seek(max(0, os.fstat(fh.fileno()).st_size - 64))
            tail = fh.read()
    except OSError:
        return None
    if not tail.rstrip().endswith(b"</svg>"):
        return None
    return read_metadata(head.decode("utf-8", errors="replace"))


#: A task: (job index, job, input digest) items, all of one mesh.
Task = list[tuple[int, Job, str]]
EmitFn = Callable[[tuple[Any, ...]], None]


def run_task(task: Task, mode: str, emit: EmitFn) -> None:
    """Render the jobs of one task (one mesh) with one :class:`~lineart.api.Renderer`.

    Calls ``emit(("start", index))`` before and ``emit(("result", message))`` after each job,
    where ``message`` is a dict of plain values (see :class:`JobResult`). Never raises for a job:
    a failure becomes that job's result. ``mode``: ``write`` (write the SVG here) or ``stream``
    (put the SVG text into the message).
    """
    from lineart.recipe import Renderer

    renderer = None
    load_error = ""
    for index, job, digest in task:
        emit(("start", index))
        t0, c0 = time.perf_counter(), time.process_time()
        msg: dict[str, Any] = {"index": index, "status": "failed", "reason": ""}
        try:
            fresh = renderer is None
            if load_error:
                raise _Repeated(load_error)
            if renderer is None:
                try:
                    renderer = Renderer(job.mesh, job.options, threads=_THREADS)
                except Exception as exc:
                    load_error = failure_reason(exc)
                    raise
            drawing, svg = render_job(renderer, job, digest)
            t1 = time.perf_counter()
            if mode == "write":
                write_output(job.output, svg)
            else:
                msg["svg"] = svg
            t2 = time.perf_counter()
            stages = dict(drawing.stats.get("seconds", {}))
            msg.update(
                status="done",
                job_hash=drawing.settings["job_hash"],
                camera=drawing.camera.to_dict(),
                seconds={
                    **{k: float(v) for k, v in stages.items() if k not in MESH_STAGES},
                    "write": t2 - t1,
                    "total": t2 - t0,
                    "cpu": time.process_time() - c0,
                },
                mesh_seconds={k: float(v) for k, v in renderer.timings.items()} if fresh else {},
                counts={layer.name: len(layer) for layer in drawing.layers},
                warnings=(list(getattr(renderer, "warnings", [])) if fresh else []) + list(drawing.warnings),
            )
        except Exception as exc:  # noqa: BLE001 - one job's failure must not stop the others
            msg["reason"] = str(exc) if isinstance(exc, _Repeated) else failure_reason(exc)
            msg["seconds"] = {"total": time.perf_counter() - t0}
        emit(("result", msg))


class _Repeated(Exception):
    """The mesh of a task failed to load: every later job of the task fails with that reason."""


_QUEUE: Any = None
#: This worker's share of the cores (None: the libraries' defaults), set by the pool.
_THREADS: int | None = None


def _init_local_worker(queue: Any, threads: int | None = None) -> None:
    global _QUEUE, _THREADS
    _THREADS = threads
    _QUEUE = queue


def _local_entry(task_fn: Callable[[Task, str, EmitFn], None], task: Task, mode: str) -> None:
    task_fn(task, mode, _QUEUE.put)


def _dask_entry(task_fn: Callable[[Task, str, EmitFn], None], task: Task, mode: str) -> list[dict[str, Any]]:
    out: list[dict[str, Any]] = []
    task_fn(task, mode, lambda m: out.append(m[1]) if m[0] == "result" else None)
    return out


def make_tasks(items: Sequence[tuple[int, Job, str]], slots: int) -> list[Task]:
    """Group jobs by mesh (in order of first appearance), then split the largest groups in
    halves while there are fewer tasks than ``slots`` (so every worker has work), largest first."""
    groups: dict[tuple[Any, ...], Task] = {}
    for item in items:
        groups.setdefault(item[1].mesh_key, []).append(item)
    tasks = list(groups.values())
    while len(tasks) < slots:
        i = max(range(len(tasks)), key=lambda k: (len(tasks[k]), -k))
        if len(tasks[i]) < 2:
            break
        t = tasks.pop(i)
        tasks[i:i] = [t[: len(t) // 2], t[len(t) // 2 :]]

    def cost(t: Task) -> float:
        try:
            size = os.path.getsize(t[0][1].mesh)
        except OSError:
            size = 0
        return float(size) * len(t)

    return sorted(tasks, key=lambda t: (-cost(t), t[0][0]))


def default_workers() -> int:
    """All usable cores."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def _pool_round(
    tasks: list[Task], workers: int, mode: str, handle: Callable[[dict[str, Any]], None], task_fn: Callable[..., None]
) -> tuple[set[int], str]:
    """Run ``tasks`` on a fresh process pool. Returns (job indices started, crash message or "")."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool

    ctx = multiprocessing.get_context("forkserver")  # workers fork from a clean, preloaded server
    ctx.set_forkserver_preload(["trimesh", "svgwrite", "lineart.recipe", "lineart.batch"])
    started: set[int] = set()
    crash = ""
    broken: list[tuple[Task, str]] = []
    # a manager queue: a put returns once the message is stored, and a worker killed in the
    # middle of one holds no lock that would block the others
    with ctx.Manager() as manager:
        queue = manager.Queue()

        def reader() -> None:
            while True:
                m = queue.get()
                if m is None:
                    return
                if m[0] == "start":
                    started.add(m[1])
                else:
                    handle(m[1])

        thread = threading.Thread(target=reader, name="lineart-batch-results", daemon=True)
        thread.start()
        try:
            # each worker gets its share of the cores, so N workers on N cores do not oversubscribe
            share = max(1, default_workers() // max(1, min(workers, len(tasks))))
            with ProcessPoolExecutor(
                max_workers=min(workers, len(tasks)),
                mp_context=ctx,
                initializer=_init_local_worker,
                initargs=(queue, share),
            ) as pool:
                futures = {pool.submit(_local_entry, task_fn, t, mode): t for t in tasks}
                for fut in as_completed(futures):
                    exc = fut.exception()
                    if isinstance(exc, BrokenProcessPool):
                        crash = "worker process crashed (killed, out of memory or a fault in native code)"
                    elif exc is not None:
                        broken.append((futures[fut], failure_reason(exc)))
        finally:
            queue.put(None)
            thread.join()
    for task, why in broken:  # the task function itself raised: fail the jobs it did not report
        for index, _job, _d in task:
            handle({"index": index, "status": "failed", "reason": why})
    return started, crash


def _run_local(
    items: list[tuple[int, Job, str]],
    workers: int,
    mode: str,
    handle: Callable[[dict[str, Any]], None],
    finished: Callable[[int], bool],
    task_fn: Callable[..., None],
) -> None:
    """Local processes, with crash recovery: after a worker dies, the jobs that were being
    rendered are retried one at a time, alone; one that crashes again fails alone."""
    todo = list(items)
    while todo:
        started, crash = _pool_round(make_tasks(todo, workers), workers, mode, handle, task_fn)
        left = [it for it in todo if not finished(it[0])]
        if not crash or not left:
            for index, _job, _d in left:
                handle({"index": index, "status": "failed", "reason": "the worker returned no result"})
            return
        suspects = [it for it in left if it[0] in started]
        if not suspects:  # died before any job started: nothing to isolate, give up on the rest
            for index, _job, _d in left:
                handle({"index": index, "status": "failed", "reason": crash})
            return
        for item in suspects:
            _s, again = _pool_round([[item]], 1, mode, handle, task_fn)
            if again and not finished(item[0]):
                handle({"index": item[0], "status": "failed", "reason": again + " while rendering this job"})
        todo = [it for it in left if not finished(it[0])]


def _run_dask(
    items: list[tuple[int, Job, str]],
    address: str,
    workers: int,
    mode: str,
    handle: Callable[[dict[str, Any]], None],
    task_fn: Callable[..., None],
) -> int:
    """The same tasks on a Dask cluster (``local``: a ``LocalCluster`` of ``workers`` processes).
    Returns the number of worker threads used."""
    try:
        import distributed
    except ImportError:
        raise OptionError("--dask needs the 'distributed' package: pip install 'lineart[dask]'") from None
    cluster = None
    try:
        if address == "local":
            cluster = distributed.LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
            )
            client = distributed.Client(cluster)
        else:
            client = distributed.Client(address, timeout="20s")
    except (OSError, TimeoutError, ValueError) as exc:
        if cluster is not None:
            cluster.close()
        raise OptionError(f"cannot connect to the Dask scheduler at {address}: {exc}") from None
    try:
        slots = max(1, sum(client.nthreads().values()))
        # workers may run in other folders: give them absolute paths
        items = [
            (i, replace(job, mesh=os.path.abspath(job.mesh), output=os.path.abspath(job.output)), d)
            for i, job, d in items
        ]
        tasks = make_tasks(items, 2 * slots)
        futures = {client.submit(_dask_entry, task_fn, t, mode, pure=False): t for t in tasks}
        for fut in distributed.as_completed(list(futures)):
            try:
                messages = fut.result()
            except Exception as exc:  # noqa: BLE001 - a lost task fails its jobs, not the batch
                for index, _job, _d in futures[fut]:
                    handle({"index": index, "status": "failed", "reason": f"Dask task failed: {failure_reason(exc)}"})
                continue
            for m in messages:
                handle(m)
        return slots
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def run(
    jobs: Sequence[Job],
    *,
    workers: int | None = None,
    dask: str | None = None,
    resume: bool = False,
    results: str = "write",
    on_result: JobResultFn | None = None,
    task_fn: Callable[[Task, str, EmitFn], None] = run_task,
) -> BatchReport:
    """Render ``jobs``; returns a :class:`BatchReport` (never raises for a failing job).

    ``workers``: local processes (default: all cores), or the size of a ``dask="local"``
    cluster. ``dask``: None (local processes), ``"local"`` or a scheduler address
    (``"tcp://host:8786"``); input files must be readable at the same paths on the workers.
    ``resume``: skip jobs whose output already holds their job hash. ``results``: ``write``
    (workers write the SVGs; they need the output folder) or ``stream`` (SVG text is sent back
    and written here). ``on_result`` is called once per job as it ends (from a helper thread).
    ``task_fn`` renders one task (see :func:`run_task`).

    Local workers are started with ``multiprocessing``'s ``forkserver`` method, so a script that
    calls this must guard its entry point with ``if __name__ == "__main__":``.
    """
    t0 = time.perf_counter()
    if results not in RESULT_MODES:
        raise OptionError(f"results must be one of {', '.join(RESULT_MODES)}, got {results!r}")
    nworkers = default_workers() if workers is None else int(workers)
    if nworkers < 1:
        raise OptionError(f"workers must be 1 or more, got {workers}")
    jobs = list(jobs)
    check_unique([j.output for j in jobs])
    out: dict[int, JobResult] = {}
    lock = threading.Lock()

    def finish(res: JobResult) -> None:
        with lock:
            if res.index in out:
                return
            if res.svg is not None:
                try:
                    write_output(res.job.output, res.svg)
                except LineartError as exc:
                    res.status, res.reason = "failed", failure_reason(exc)
                res.svg = None
            out[res.index] = res
        if on_result is not None:
            on_result(res)

    def handle(msg: dict[str, Any]) -> None:
        index = int(msg["index"])
        finish(
            JobResult(
                index,
                jobs[index],
                msg["status"],
                reason=msg.get("reason", ""),
                job_hash=msg.get("job_hash", hashes.get(index, "")),
                camera=msg.get("camera"),
                seconds=msg.get("seconds", {}),
                mesh_seconds=msg.get("mesh_seconds", {}),
                counts=msg.get("counts", {}),
                warnings=msg.get("warnings", []),
                svg=msg.get("svg"),
            )
        )

    digests: dict[str, str | BaseException] = {}
    hashes: dict[int, str] = {}
    pending: list[tuple[int, Job, str]] = []
    for i, job in enumerate(jobs):
        key = os.path.abspath(job.mesh)
        if key not in digests:
            try:
                digests[key] = file_digest(job.mesh)
            except OSError as exc:
                digests[key] = exc
        digest = digests[key]
        if isinstance(digest, BaseException):
            why = (
                "no such file"
                if isinstance(digest, FileNotFoundError)
                else (
                    "is a directory, not a mesh file"
                    if isinstance(digest, IsADirectoryError)
                    else (getattr(digest, "strerror", None) or str(digest))
                )
            )
            finish(JobResult(i, job, "failed", reason=f"{job.mesh}: {why}"))
            continue
        hashes[i] = job_hash(job, digest)
        if resume:
            meta = _stored_metadata(job.output)
            if meta and (meta.get("settings") or {}).get("job_hash") == hashes[i]:
                finish(
                    JobResult(
                        i, job, "skipped", reason="output is up to date", job_hash=hashes[i], camera=meta.get("camera")
                    )
                )
                continue
        pending.append((i, job, digest))

    backend = "local"
    if pending:
        if dask:
            backend = "dask"
            nworkers = _run_dask(pending, dask, nworkers, results, handle, task_fn)
        else:
            nworkers = min(nworkers, len(pending))
            _run_local(pending, nworkers, results, handle, lambda i: i in out, task_fn)
    for index, job, _d in pending:  # a message lost on the way must still be accounted for
        if index not in out:
            finish(JobResult(index, job, "failed", reason="the worker returned no result"))
    return BatchReport([out[i] for i in sorted(out)], time.perf_counter() - t0, nworkers, backend)
