"""Run a sweep: skip what is done, prepare the shields, run the rest, summarise.

The parent process is the only writer: it synthesises every shield the sweep
needs once (workers then only read the shield cache, never race writing it),
stores each row the moment its run finishes, and writes the summary and the
figures at the end (:func:`write_outputs`, which ``sumoshield plot`` calls alone).
"""

from __future__ import annotations

import sys
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, TextIO

from sumoshield.errors import SumoShieldError
from sumoshield.games.solve import InfoModel
from sumoshield.sweep.backends import Backend
from sumoshield.sweep.config import GridPoint, SweepConfig, point_scenario
from sumoshield.sweep.progress import Progress
from sumoshield.sweep.store import ResultStore
from sumoshield.sweep.task import STATUS_FAILED, RunTask

if TYPE_CHECKING:
    import pandas as pd  # type: ignore[import-untyped]


@dataclass(frozen=True, slots=True)
class SweepOutcome:
    """What a sweep invocation did.

    Attributes:
        total: Grid points in the sweep.
        skipped: Points already done before this invocation.
        ran: Runs this invocation finished (ok or failed).
        failed: Grid points whose latest run failed.
        set_aside: Parts that could not be read, moved out of ``runs/`` (their
            points ran again).
        wall_s: Wall time of this invocation's runs (after shield preparation).
        rows: Every grid point's row, sorted by key.
        summary: The summary table.
    """

    total: int
    skipped: int
    ran: int
    failed: int
    wall_s: float
    rows: pd.DataFrame
    summary: pd.DataFrame
    figures: tuple[Path, ...] = ()
    set_aside: tuple[Path, ...] = ()


def build_tasks(
    config: SweepConfig, points: Iterable[GridPoint], recording_dir: Path | None
) -> list[RunTask]:
    """The run task of every point (scenarios with the point's overrides)."""
    from sumoshield.runtime.loop import RunConfig

    return [
        RunTask(
            point=p,
            config=RunConfig(
                scenario=point_scenario(config.scenario(p.scenario), p),
                shielded=p.shielded,
                info_model=p.info_model,
                others=p.others,
                ego_driver=p.ego_driver,
            ),
            recording_dir=recording_dir,
        )
        for p in points
    ]


def prepare_shields(
    tasks: Iterable[RunTask], quiet: bool = False
) -> list[tuple[Path, InfoModel, int]]:
    """Synthesise (or find cached) every shield the tasks need, once, in this process.

    One artifact per spec and information model, for the largest horizon the
    sweep's runs ask of it (their :attr:`~sumoshield.sim.budget.DelayBudget.horizon`);
    an artifact for delays 0..K serves every horizon up to K. Returns the (spec,
    model, largest horizon) triples prepared.
    """
    from sumoshield.abstraction.binding import ShieldCache, shield_spec_for

    need: dict[tuple[Path, InfoModel], int] = {}
    for t in tasks:
        if t.config.shielded:
            config = t.config
            key = (
                shield_spec_for(config.scenario, config.info_model, config.shield_spec),
                config.info_model,
            )
            need[key] = max(need.get(key, 0), config.budget.horizon)
    prepared = []
    cache = ShieldCache()  # the parent does not run simulations: dropped at the end
    for (spec, model), horizon in sorted(
        need.items(), key=lambda kv: (str(kv[0][0]), kv[0][1].value)
    ):
        cache.shield(cache.spec(spec), model, horizon, quiet)
        cache.drop_shields()
        prepared.append((spec, model, horizon))
    return prepared


def check_recording_available() -> None:
    """Fail early (exit 2) if the recording sink is not part of this checkout."""
    try:
        from sumoshield.record import RerunSink  # noqa: F401
    except ImportError as exc:
        raise SumoShieldError(
            "--record-interventions needs the rerun recording sink (sumoshield.record."
            f"RerunSink), which this installation lacks: {exc}"
        ) from None


def run_sweep(
    config: SweepConfig,
    out_dir: Path,
    backend: Backend,
    record_interventions: bool = False,
    progress: bool = True,
    stream: TextIO | None = None,
    points: Sequence[GridPoint] | None = None,
) -> SweepOutcome:
    """Run every grid point not yet done in ``out_dir`` and summarise the sweep.

    Interrupting (Ctrl-C) stops the workers and raises :class:`KeyboardInterrupt`;
    every run finished before is stored, and the same call again finishes the rest.

    Args:
        config: The validated sweep.
        out_dir: Output folder: ``runs/`` (Parquet parts), ``summary.csv``,
            ``figures/`` and ``recordings/``.
        backend: Where the runs execute.
        record_interventions: Keep a rerun recording of every run that
            intervened or collided, named by its grid coordinates.
        progress: Draw the progress bar.
        stream: Where progress and notes go (stderr).
        points: Run only these grid points (default: the whole grid).
    """
    import time

    import pandas as pd

    err = stream or sys.stderr
    store = ResultStore(out_dir)
    store.open()
    points = list(config.points() if points is None else points)
    done = store.done_keys()
    report_set_aside(store, err)
    todo = [p for p in points if p.key not in done]
    recording_dir = None
    if record_interventions:
        check_recording_available()
        recording_dir = (out_dir / "recordings").resolve()
        recording_dir.mkdir(parents=True, exist_ok=True)
    tasks = build_tasks(config, todo, recording_dir)
    prepare_shields(tasks, quiet=not progress)

    bar = Progress(len(tasks), skipped=len(points) - len(todo), stream=err, enabled=progress)
    start = time.perf_counter()
    ran = 0
    try:
        bar.draw()
        for _task, row in backend.run(tasks):
            store.append(row)
            ran += 1
            bar.update(row["status"] == STATUS_FAILED)
    except KeyboardInterrupt:
        bar.close()
        print(
            f"sumoshield: sweep interrupted: {len(points) - len(todo) + ran - bar.failed} of "
            f"{len(points)} runs are stored in {store.runs_dir}; run the same command again "
            "to finish the rest.",
            file=err,
        )
        raise
    bar.close()
    wall = time.perf_counter() - start

    rows = store.read(p.key for p in points).to_pandas()
    report_set_aside(store, err)
    summary, figures = write_outputs(rows, out_dir)
    failed = rows[rows["status"] == STATUS_FAILED]
    for key, error in list(zip(failed["key"], failed["error"], strict=True))[:10]:
        print(f"sumoshield: run {key} failed: {error}", file=err)
    if len(failed) > 10:
        print(f"sumoshield: ... and {len(failed) - 10} more failed runs", file=err)
    return SweepOutcome(
        total=len(points),
        skipped=len(points) - len(todo),
        ran=ran,
        failed=len(failed),
        wall_s=wall,
        rows=pd.DataFrame(rows),
        summary=summary,
        figures=tuple(figures),
        set_aside=tuple(p for p, _ in store.set_aside),
    )


def report_set_aside(store: ResultStore, err: TextIO, shown: int = 10) -> None:
    """Say which parts :meth:`ResultStore.read` moved aside (and that they rerun)."""
    new = store.newly_set_aside()
    for path, reason in new[:shown]:
        print(
            f"sumoshield: unreadable result part {path.name} moved to {path.parent}/ "
            f"(its run counts as not done): {reason}",
            file=err,
        )
    if len(new) > shown:
        print(f"sumoshield: ... and {len(new) - shown} more unreadable parts", file=err)


def write_outputs(rows: pd.DataFrame, out_dir: Path) -> tuple[pd.DataFrame, list[Path]]:
    """The summary CSV and the figures of a sweep's rows (``sumoshield plot`` too)."""
    from sumoshield.sweep.figures import write_figures
    from sumoshield.sweep.summary import summarise, write_csv

    summary = summarise(rows)
    write_csv(summary, out_dir / "summary.csv")
    figures = write_figures(summary, out_dir / "figures") if not summary.empty else []
    return summary, figures
