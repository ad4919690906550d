"""The ``sumoshield sweep`` and ``sumoshield plot`` subcommands.

Registered by :mod:`sumoshield.commands`.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

from sumoshield import inputs


def cmd_sweep(args: argparse.Namespace) -> int:
    """Run a sweep; exit status 0 if every run finished, 1 if any failed."""
    from sumoshield.errors import SumoShieldError
    from sumoshield.sweep.backends import Backend, DaskBackend, LocalBackend
    from sumoshield.sweep.config import load_sweep
    from sumoshield.sweep.driver import run_sweep
    from sumoshield.sweep.summary import format_table

    out = Path(args.out) if args.out else Path("sweeps") / Path(args.sweep).stem
    # The output folder is checked before the sweep file's scenarios are loaded.
    inputs.check_output_dir(out, "--out folder")
    inputs.check_output_dir(out / "runs", "--out folder")
    for name in ("summary.csv", "summary.rrd"):
        inputs.check_output_path(out / name, "--out folder's file")
    config = load_sweep(args.sweep)
    workers = args.workers or os.cpu_count() or 1
    if args.scheduler and args.backend != "dask":
        raise SumoShieldError("--scheduler needs --backend dask.")
    backend: Backend
    if args.backend == "dask":
        backend = DaskBackend(workers, args.scheduler)
    else:
        backend = LocalBackend(workers)
    outcome = run_sweep(
        config,
        out,
        backend,
        record_interventions=args.record_interventions,
        progress=not args.no_progress,
    )
    print(format_table(outcome.summary))
    print(
        f"\n{outcome.total} runs in the sweep: {outcome.ran} ran in {outcome.wall_s:.1f} s, "
        f"{outcome.skipped} were already done, {outcome.failed} failed; results in {out}/runs, "
        f"summary in {out}/summary.csv, {len(outcome.figures)} figures in {out}/figures"
    )
    sys.stdout.flush()
    return 1 if outcome.failed else 0


def cmd_plot(args: argparse.Namespace) -> int:
    """Rewrite a sweep folder's summary and figures from its stored rows."""
    import time

    from sumoshield.errors import SumoShieldError
    from sumoshield.sweep.driver import report_set_aside, write_outputs
    from sumoshield.sweep.store import ResultStore

    start = time.perf_counter()
    out = Path(args.dir)
    store = ResultStore(out)
    if not store.runs_dir.is_dir():
        raise SumoShieldError(f"{out} is not a sweep output folder (no {store.runs_dir}).")
    rows = store.read().to_pandas()
    report_set_aside(store, sys.stderr)
    if rows.empty:
        raise SumoShieldError(f"{store.runs_dir} holds no results to plot.")
    summary, figures = write_outputs(rows, out)
    print(
        f"read the {len(rows)} stored runs of {out} (nothing rerun); wrote {out}/summary.csv "
        f"({len(summary)} rows) and {len(figures)} figures in {out}/figures; plotting took "
        f"{time.perf_counter() - start:.1f} s"
    )
    for path in figures:
        print(f"  {path}")
    return 0


def add_parser(sub: Any) -> None:
    """Add ``sweep`` to the CLI's subparsers."""
    p = sub.add_parser("sweep", help="run a grid of scenarios x delays x densities x seeds")
    p.add_argument("sweep", help="sweep TOML (e.g. scenarios/sweep-smoke.toml)")
    p.add_argument(
        "--workers", type=inputs.int_in(1, 256), help="worker processes (default: the CPU count)"
    )
    p.add_argument(
        "--backend",
        choices=["local", "dask"],
        default="local",
        help="a local process pool (default) or dask.distributed",
    )
    p.add_argument(
        "--scheduler",
        type=inputs.scheduler_address,
        metavar="ADDRESS",
        help="an existing Dask scheduler (default: a local cluster on 127.0.0.1)",
    )
    p.add_argument("--out", metavar="DIR", help="output folder (default: sweeps/<sweep name>)")
    p.add_argument(
        "--record-interventions",
        action="store_true",
        help="keep rerun recordings of runs that intervened or collided",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("plot", help="rewrite a sweep folder's summary.csv and figures")
    p.add_argument("dir", metavar="DIR", help="a sweep output folder (holding runs/)")
    p.set_defaults(func=cmd_plot)
