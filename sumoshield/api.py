"""The Python API a script needs, re-exported by :mod:`sumoshield`.

Each function is a thin front to the module that does the work (named in its
docstring), with the defaults the command line uses. The examples run in the
tests (pytest's doctest collection), against real SUMO.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import pandas as pd  # type: ignore[import-untyped]

    from sumoshield.runtime.loop import RunConfig, RunResult
    from sumoshield.sweep.driver import SweepOutcome


def run(config: RunConfig, record: str | Path | None = None, quiet: bool = True) -> RunResult:
    """Run one scenario (:func:`sumoshield.runtime.loop.run`) and return what it measured.

    The first shielded run of a spec synthesises its shield into the shield cache
    (``~/.cache/sumoshield`` or ``$SUMOSHIELD_CACHE``); later runs load it.

    Args:
        config: What to run: a scenario and how (shielded, information model, who
            drives the others, ...).
        record: Write a rerun recording of the run to this ``.rrd`` file.
        quiet: No progress messages on stderr.

    >>> import sumoshield
    >>> scenario = sumoshield.load_scenario("crosswalk").with_overrides(delay=1, seed=3)
    >>> result = sumoshield.run(sumoshield.RunConfig(scenario))
    >>> result.collisions, result.arrived
    (0, True)
    >>> reckless = sumoshield.run(sumoshield.RunConfig(scenario, shielded=False))
    >>> reckless.interventions
    0
    """
    from sumoshield.runtime.loop import run as run_loop

    sink = None
    if record is not None:
        from sumoshield.record import RerunSink

        sink = RerunSink(Path(record))
    return run_loop(config, sink, quiet=quiet)


def run_sweep(
    path: str | Path,
    out_dir: str | Path,
    workers: int = 2,
    dask_scheduler: str | None = None,
    progress: bool = False,
) -> SweepOutcome:
    """Run a sweep file (:func:`sumoshield.sweep.driver.run_sweep`) into ``out_dir``.

    Runs already finished in ``out_dir`` are kept and skipped, so calling it
    again after an interruption finishes the rest. The workers are spawned
    processes that import the calling script: call it under
    ``if __name__ == "__main__":``.

    Args:
        path: The sweep TOML, or a bundled sweep's name (``sweep-smoke``).
        out_dir: Where its Parquet rows, summary and figures go.
        workers: Processes of the local pool (or Dask workers).
        dask_scheduler: Run on this Dask scheduler (``tcp://HOST:PORT``), or on a
            local Dask cluster with ``"local"``; the process pool if None.
        progress: Draw the progress bar on stderr.

    >>> import sumoshield, tempfile
    >>> out = tempfile.mkdtemp()
    >>> done = sumoshield.run_sweep("sweep-smoke", out, workers=2)
    >>> done.total, done.failed
    (8, 0)
    >>> rows = sumoshield.read_sweep(out)
    >>> sorted(rows.groupby("shielded")["collisions"].sum().index)
    [False, True]
    >>> int(rows[rows["shielded"]]["collisions"].sum())
    0
    """
    from sumoshield.sweep.backends import Backend, DaskBackend, LocalBackend
    from sumoshield.sweep.config import load_sweep
    from sumoshield.sweep.driver import run_sweep as run_grid

    config = load_sweep(path)
    backend: Backend
    if dask_scheduler is None:
        backend = LocalBackend(workers)
    else:
        backend = DaskBackend(workers, None if dask_scheduler == "local" else dask_scheduler)
    return run_grid(config, Path(out_dir), backend, progress=progress)


def read_sweep(out_dir: str | Path) -> pd.DataFrame:
    """Every stored run of a sweep's output folder, one row per run (a DataFrame).

    Columns are the grid coordinates (scenario, delay, density, seed, shielded,
    info_model, others, ego_driver) and what each run measured (collisions,
    arrived, ego_travel_time_s, interventions, ...; the schema is
    :data:`sumoshield.sweep.store.SCHEMA`). An empty frame if nothing ran yet.
    See :func:`run_sweep` for an example.
    """
    from sumoshield.sweep.store import ResultStore

    frame: pd.DataFrame = ResultStore(Path(out_dir)).read().to_pandas()
    return frame
