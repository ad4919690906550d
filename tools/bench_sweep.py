"""Time a sweep on the local pool (1 and 2 workers) and on Dask (2 local workers).

The default sweep is ``scenarios/sweep-delay-density-ego-exact.toml`` (576 runs;
the full-state shields of the headline sweep do not fit this machine's memory).

Usage::

    uv run python tools/bench_sweep.py [SWEEP.toml] [--subset N] [--cold-cache]
        [--workers 1,2] [--no-dask]

Prints, per backend and worker count, the wall time of the runs (from starting
the pool to the last stored row, so pool and cluster start-up are included), of
the whole sweep invocation (the same plus finding the shields and writing the
summary and figures) and runs per second; the speed-up of 2 workers over 1 and
of Dask against the local pool at the same worker count; whether every backend gave the same per-run
results (all fields except wall_s and shield_decide_us_mean); the time to
prepare the shields (synthesis with ``--cold-cache``, else loading from the
cache) and the summary table. ``--subset N`` runs every k-th grid point only
(N of them), keeping the grid's order.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd  # type: ignore[import-untyped]

from sumoshield.data import DATA_DIR
from sumoshield.sweep.backends import Backend, DaskBackend, LocalBackend
from sumoshield.sweep.config import GridPoint, load_sweep
from sumoshield.sweep.driver import SweepOutcome, build_tasks, prepare_shields, run_sweep
from sumoshield.sweep.summary import format_table

REPO = Path(__file__).resolve().parents[1]
VOLATILE = ["wall_s", "shield_decide_us_mean", "recording"]


def subset(points: list[GridPoint], n: int) -> list[GridPoint]:
    """Every k-th grid point, n of them, in the grid's order."""
    return points[:: max(1, len(points) // n)][:n]


def _comparable(rows: pd.DataFrame) -> pd.DataFrame:
    out = rows.drop(columns=VOLATILE).sort_values("key").reset_index(drop=True)
    numeric = out.select_dtypes("number").columns
    # A failed run's null makes a boolean column object-typed.
    return out.astype({**dict.fromkeys(numeric, "float64"), "arrived": "boolean"})


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print what it measured."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    default = DATA_DIR / "scenarios" / "sweep-delay-density-ego-exact.toml"
    parser.add_argument("sweep", nargs="?", default=str(default))
    parser.add_argument("--subset", type=int, help="run only N grid points (every k-th)")
    parser.add_argument("--workers", default="1,2", help="local worker counts (default 1,2)")
    parser.add_argument("--no-dask", action="store_true", help="skip the Dask backend")
    parser.add_argument(
        "--cold-cache",
        action="store_true",
        help="synthesise every shield into a fresh cache first (timed)",
    )
    args = parser.parse_args(argv)

    import importlib.util

    spec = importlib.util.find_spec("libsumo.libsumo")
    cached = spec is not None and spec.cached is not None and Path(spec.cached).is_file()
    if not cached and os.environ.get("PYTHONDONTWRITEBYTECODE"):
        print(
            "note: PYTHONDONTWRITEBYTECODE is set and the packages have no bytecode, so every "
            "worker compiles libsumo from source (~2 s); `uv sync --compile-bytecode` once fixes it"
        )
    config = load_sweep(args.sweep)
    points = subset(config.points(), args.subset) if args.subset else config.points()
    n = len(points)
    tmp = Path(tempfile.mkdtemp(prefix="bench-sweep-"))
    if args.cold_cache:
        os.environ["SUMOSHIELD_CACHE"] = str(tmp / "shield-cache")
    print(
        f"sweep {Path(args.sweep).name}: {n} runs"
        + (f" (subset of {len(config.points())})" if args.subset else "")
        + f", {os.cpu_count()} CPUs"
    )
    t = time.perf_counter()
    prepared = prepare_shields(build_tasks(config, points, None))
    what = "synthesised" if args.cold_cache else "found in the cache and loaded"
    print(f"shields ({len(prepared)}) {what} in {time.perf_counter() - t:.1f} s")

    backends: list[tuple[str, int, Backend]] = [
        ("local", int(w), LocalBackend(int(w))) for w in args.workers.split(",")
    ]
    if not args.no_dask:
        try:
            backends.append(("dask", 2, DaskBackend(2)))
        except Exception as exc:
            print(f"dask: skipped ({exc})")
    results: dict[tuple[str, int], SweepOutcome] = {}
    whole: dict[tuple[str, int], float] = {}
    for name, workers, backend in backends:
        out = tmp / f"{name}-{workers}"
        start = time.perf_counter()
        outcome = run_sweep(config, out, backend, progress=sys.stderr.isatty(), points=points)
        whole[(name, workers)] = time.perf_counter() - start
        results[(name, workers)] = outcome
        load = ", ".join(f"{v:.2f}" for v in os.getloadavg())
        print(
            f"{name:5s} {workers} worker(s): {outcome.ran} runs in {outcome.wall_s:7.1f} s = "
            f"{outcome.ran / outcome.wall_s:6.2f} runs/s (whole invocation "
            f"{whole[(name, workers)]:.1f} s), {outcome.failed} failed; load average {load}"
        )

    rate = {k: o.ran / o.wall_s for k, o in results.items()}
    if ("local", 1) in rate and ("local", 2) in rate:
        print(
            f"2 workers / 1 worker (local): {rate[('local', 2)] / rate[('local', 1)]:.2f}x "
            f"(whole invocation {whole[('local', 1)] / whole[('local', 2)]:.2f}x; target >= 1.7x)"
        )
    if ("dask", 2) in rate and ("local", 2) in rate:
        print(
            f"dask / local at 2 workers: {rate[('dask', 2)] / rate[('local', 2)]:.2f}x "
            f"(whole invocation {whole[('local', 2)] / whole[('dask', 2)]:.2f}x; target >= 0.85x)"
        )
    ref_key = next(iter(results))
    ref = _comparable(results[ref_key].rows)
    same = all(_comparable(o.rows).equals(ref) for o in results.values())
    print(f"identical per-run results on every backend and worker count: {'yes' if same else 'NO'}")
    print()
    print(format_table(results[ref_key].summary))
    print(f"\n(outputs in {tmp})")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
