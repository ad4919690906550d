"""Where the runs of a sweep execute: a local process pool, or Dask.

Both backends call the same task function on the same :class:`RunTask` objects
and yield ``(task, row)`` as runs finish, in completion order. libsumo holds one
simulation per process and is not thread-safe, so every worker is a process
running one task at a time.
"""

from __future__ import annotations

import importlib
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Protocol

from sumoshield.errors import SumoShieldError
from sumoshield.sweep.lifeline import spawn_pool
from sumoshield.sweep.task import RunTask, failed_row, run_task

TaskFn = Callable[[RunTask], dict[str, Any]]


class Backend(Protocol):
    """Runs tasks and yields each one's row as it finishes."""

    def run(self, tasks: Sequence[RunTask]) -> Iterator[tuple[RunTask, dict[str, Any]]]: ...


class LocalBackend:
    """A process pool with the spawn start method (one libsumo per process).

    Workers end with the sweep, even one killed with SIGKILL
    (:mod:`~sumoshield.sweep.lifeline`). At most two tasks per worker are in
    flight. When a worker dies (SUMO crash, out-of-memory kill:
    :class:`BrokenProcessPool`), every in-flight task is a suspect: the pool is
    recreated and each suspect is rerun alone; one that kills its worker again is
    recorded as failed, the others finish normally.

    Args:
        workers: Worker processes.
        task_fn: The function each worker calls (a top-level function).
    """

    def __init__(self, workers: int, task_fn: TaskFn = run_task) -> None:
        if workers < 1:
            raise SumoShieldError(f"--workers must be at least 1, got {workers}.")
        self.workers = workers
        self.task_fn = task_fn
        # A second task per worker waits in the pool's queue, so a worker never
        # idles while the parent stores a row (runs can take well under 0.1 s).
        self.prefetch = 2 * workers
        self.pools_created = 0

    def _pool(self) -> ProcessPoolExecutor:
        self.pools_created += 1
        # Workers end with this process, even when it is SIGKILLed (lifeline).
        return spawn_pool(self.workers)

    def run(self, tasks: Sequence[RunTask]) -> Iterator[tuple[RunTask, dict[str, Any]]]:
        pending = deque(tasks)
        suspects: deque[RunTask] = deque()
        inflight: dict[Future[dict[str, Any]], RunTask] = {}
        pool = self._pool()
        try:
            while pending or inflight or suspects:
                if suspects:
                    task = suspects.popleft()
                    try:
                        row = pool.submit(self.task_fn, task).result()
                    except BrokenProcessPool as exc:
                        _kill(pool)
                        pool = self._pool()
                        row = failed_row(task, f"worker process died: {exc}")
                    except Exception as exc:
                        row = failed_row(task, f"{type(exc).__name__}: {exc}")
                    yield task, row
                    continue
                while pending and len(inflight) < self.prefetch:
                    task = pending.popleft()
                    inflight[pool.submit(self.task_fn, task)] = task
                done, _ = wait(inflight, return_when=FIRST_COMPLETED)
                broken = False
                for fut in done:
                    task = inflight.pop(fut)
                    try:
                        row = fut.result()
                    except BrokenProcessPool:
                        suspects.append(task)
                        broken = True
                        continue
                    except Exception as exc:  # e.g. a task that cannot be pickled
                        row = failed_row(task, f"{type(exc).__name__}: {exc}")
                    yield task, row
                if broken:
                    suspects.extend(inflight.values())
                    inflight.clear()
                    _kill(pool)
                    pool = self._pool()
        finally:
            _kill(pool)


def _kill(pool: ProcessPoolExecutor) -> None:
    """Stop a pool now: cancel what is queued, terminate what runs.

    ``shutdown`` alone would wait for running simulations; on Ctrl-C or a
    broken pool there is nothing to wait for (finished runs are already stored).
    """
    # ``_processes`` is private, but the only handle on the workers there is.
    procs = getattr(pool, "_processes", None)
    processes = list(procs.values()) if isinstance(procs, dict) else []
    pool.shutdown(wait=False, cancel_futures=True)
    for p in processes:
        if p.is_alive():
            p.terminate()
    for p in processes:
        p.join(timeout=5)


DASK_BATCH_MAX = 32
"""At most this many runs per Dask task."""
DASK_TASKS_PER_WORKER = 4
"""Dask tasks per worker a sweep is cut into (fewer runs each for small sweeps)."""


def dask_batch_size(n_tasks: int, workers: int) -> int:
    """Runs per Dask task: about :data:`DASK_TASKS_PER_WORKER` tasks per worker.

    Each Dask task costs the scheduler a few milliseconds and a round trip;
    runs last tens of milliseconds. Batches of 8 made a 2-worker Dask sweep 0.79x
    the local pool; a few batches per worker keep the scheduling negligible and
    still balance the load at the end of a sweep. A dead worker loses at most the
    unreported rest of one batch (the next invocation reruns it).
    """
    per_task = -(-n_tasks // max(1, workers * DASK_TASKS_PER_WORKER))
    return max(1, min(DASK_BATCH_MAX, per_task))


def _run_batch(task_fn: TaskFn, batch: list[RunTask]) -> list[dict[str, Any]]:
    return [task_fn(task) for task in batch]


class DaskBackend:
    """A ``dask.distributed`` client: a local cluster on loopback, or a scheduler.

    Without ``scheduler``, a :class:`distributed.LocalCluster` of ``workers``
    single-threaded worker processes bound to 127.0.0.1 (no dashboard) lives as
    long as the sweep. With ``scheduler`` (e.g. ``tcp://10.0.0.5:8786``, a
    dask-jobqueue cluster's address), the runs go to its workers, which must have
    sumoshield installed and see the same shield cache.

    A run whose worker dies is retried by Dask on another worker; one that kills
    workers repeatedly ends as :class:`distributed.KilledWorker`, recorded as failed.

    Args:
        workers: Local worker processes (ignored with ``scheduler``).
        scheduler: Address of an existing scheduler, or None.
        task_fn: The function each worker calls.
    """

    def __init__(
        self, workers: int, scheduler: str | None = None, task_fn: TaskFn = run_task
    ) -> None:
        try:
            importlib.import_module("distributed")
        except ImportError:
            raise SumoShieldError(
                "--backend dask needs the dask extra: uv sync --extra dask "
                "(or pip install 'sumoshield[dask]')."
            ) from None
        if workers < 1:
            raise SumoShieldError(f"--workers must be at least 1, got {workers}.")
        self.workers = workers
        self.scheduler = scheduler
        self.task_fn = task_fn

    def workers_hint(self, client: Any) -> int:
        """Workers the batches are cut for: the local cluster's, or the scheduler's now."""
        if self.scheduler is None:
            return self.workers
        try:
            return max(1, len(client.scheduler_info().get("workers", {})))
        except Exception:  # an unreachable scheduler fails later, with its own message
            return self.workers

    def run(self, tasks: Sequence[RunTask]) -> Iterator[tuple[RunTask, dict[str, Any]]]:
        # Through Any: distributed is an optional extra, typed only in part.
        distributed: Any = importlib.import_module("distributed")
        Client, LocalCluster = distributed.Client, distributed.LocalCluster
        as_completed = distributed.as_completed
        cluster = None
        if self.scheduler is None:
            cluster = LocalCluster(
                n_workers=self.workers,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address=None,
            )
            client = Client(cluster)
        else:
            try:
                client = Client(self.scheduler, timeout=30)
            except (OSError, TimeoutError, ValueError) as exc:
                raise SumoShieldError(
                    f"Cannot reach the Dask scheduler at {self.scheduler}: {exc}"
                ) from None
        try:
            # Runs last tens of milliseconds: a task runs a batch (dask_batch_size).
            size = dask_batch_size(len(tasks), self.workers_hint(client))
            by_key: dict[str, list[RunTask]] = {}
            futures = []
            for i in range(0, len(tasks), size):
                batch = list(tasks[i : i + size])
                key = f"sumoshield-runs-{batch[0].point.key}"
                by_key[key] = batch
                futures.append(client.submit(_run_batch, self.task_fn, batch, key=key, pure=False))
            for fut in as_completed(futures):
                batch = by_key[fut.key]
                try:
                    rows = fut.result()
                except Exception as exc:  # KilledWorker, lost scheduler, ...
                    rows = [failed_row(t, f"{type(exc).__name__}: {exc}") for t in batch]
                fut.release()
                yield from zip(batch, rows, strict=True)
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
