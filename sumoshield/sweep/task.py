"""One sweep run as a task: a grid point and its run config in, one result row out.

:func:`run_task` is the function every backend calls (a process pool worker or a
Dask worker): it never raises for a failing run, it returns a row with status
``failed`` and the error, so one bad run cannot stop a sweep.
"""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

from sumoshield.abstraction.binding import ShieldCache
from sumoshield.runtime.loop import RunConfig, RunResult
from sumoshield.sweep.config import GridPoint

STATUS_OK: Final[str] = "ok"
STATUS_FAILED: Final[str] = "failed"

POINT_FIELDS: Final[tuple[str, ...]] = tuple(f.name for f in dataclasses.fields(GridPoint))
"""A row's grid coordinates (:meth:`GridPoint.coordinates`)."""

RESULT_FIELDS: Final[tuple[str, ...]] = tuple(
    f.name for f in dataclasses.fields(RunResult) if f.name not in POINT_FIELDS
)
"""The run's fields that are not grid coordinates (those come from the point):
every other field of :class:`RunResult`, so a new one is a new column."""


@dataclass(frozen=True, slots=True)
class RunTask:
    """What a worker needs for one run (picklable).

    Attributes:
        point: The grid coordinates.
        config: The run's config (the scenario with the point's overrides).
        recording_dir: Keep a rerun recording here if the run intervened or
            collided (None: record nothing).
    """

    point: GridPoint
    config: RunConfig
    recording_dir: Path | None = None


def base_row(task: RunTask) -> dict[str, Any]:
    """The columns every row has, whatever the outcome."""
    return {
        "key": task.point.key,
        "status": STATUS_OK,
        "error": None,
        **task.point.coordinates(),
        "decision_period_s": task.config.scenario.decision_period_s,
        "recording": None,
    }


def failed_row(task: RunTask, error: str) -> dict[str, Any]:
    """The row of a run that did not finish."""
    row = base_row(task)
    row.update(status=STATUS_FAILED, error=error)
    return row


def result_row(task: RunTask, result: RunResult) -> dict[str, Any]:
    """The row of a finished run: its coordinates and its JSON result fields."""
    row = base_row(task)
    fields = result.as_json()
    for name in RESULT_FIELDS:
        row[name] = fields[name]
    row["collision_records"] = json.dumps(fields["collision_records"])
    return row


def ignore_sigint() -> None:
    """Worker initialiser: Ctrl-C is the parent's to handle (no worker tracebacks)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


_WORKER_CACHE: ShieldCache | None = None
"""This worker process's shield cache: its lifetime is the worker's."""

_loaded_shield: tuple[Any, ...] | None = None


def worker_cache(task: RunTask) -> ShieldCache:
    """The worker's cache, keeping only the shield its current runs use.

    A full-state shield is ~0.5 GB in memory, so a worker drops the loaded
    files when its runs move to another (the grid is ordered so that runs
    sharing a shield are adjacent).
    """
    global _WORKER_CACHE, _loaded_shield
    if _WORKER_CACHE is None:
        _WORKER_CACHE = ShieldCache()
    want = (task.point.scenario, task.point.info_model, task.point.delay, task.config.shield_spec)
    if task.config.shielded and want != _loaded_shield:
        _WORKER_CACHE.drop_shields()
        _loaded_shield = want
    return _WORKER_CACHE


def run_task(task: RunTask) -> dict[str, Any]:
    """Run one grid point; a failing run becomes a ``failed`` row, never an exception."""
    from sumoshield.runtime.loop import run

    cache = worker_cache(task)
    sink = None
    partial: Path | None = None
    try:
        if task.recording_dir is not None:
            from sumoshield.record import RerunSink

            partial = task.recording_dir / ".partial" / f"{task.point.key}.{os.getpid()}.rrd"
            partial.parent.mkdir(parents=True, exist_ok=True)
            sink = RerunSink(partial)
        result = run(task.config, sink, quiet=True, cache=cache)
    except Exception as exc:
        if partial is not None:
            partial.unlink(missing_ok=True)
        last = traceback.extract_tb(exc.__traceback__)[-1:]
        where = f" (at {Path(last[0].filename).name}:{last[0].lineno})" if last else ""
        return failed_row(task, f"{type(exc).__name__}: {exc}{where}")
    row = result_row(task, result)
    if partial is not None and task.recording_dir is not None:
        if result.interventions > 0 or result.collisions > 0:
            final = task.recording_dir / f"{task.point.key}.rrd"
            os.replace(partial, final)
            row["recording"] = str(final)
        else:
            partial.unlink(missing_ok=True)
    return row
