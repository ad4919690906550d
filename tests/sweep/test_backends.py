"""Backends: identical rows for any worker count and on Dask; failures recorded."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import pandas as pd
import pytest

from sumoshield.data import DATA_DIR
from sumoshield.sweep.backends import LocalBackend
from sumoshield.sweep.config import load_sweep
from sumoshield.sweep.driver import SweepOutcome, run_sweep
from sumoshield.sweep.task import RunTask, run_task
from tests.sweep.conftest import SMOKE, comparable

CRASH_KEY = "crosswalk_d2_rho900_s1_unshielded_ego-exact_sumo"


def crashing_task(task: RunTask) -> dict[str, Any]:
    """run_task, except that one grid point kills its worker process outright."""
    if task.point.key == CRASH_KEY:
        os._exit(3)
    return run_task(task)


def test_smoke_rows_are_complete(smoke_one_worker: tuple[Path, SweepOutcome]) -> None:
    out, outcome = smoke_one_worker
    assert (outcome.total, outcome.ran, outcome.failed) == (8, 8, 0), outcome.rows["error"]
    rows = outcome.rows
    assert set(rows["status"]) == {"ok"}
    assert rows["steps"].min() > 0
    assert (out / "summary.csv").is_file()
    assert {p.name for p in outcome.figures} == {
        "crosswalk-ego-exact.png",
        "crosswalk-ego-exact.svg",
    }
    # Unshielded runs ignore observations: the delay does not change them.
    unshielded = rows[~rows["shielded"]].sort_values(["seed", "delay"])
    assert unshielded.groupby("seed")["steps"].nunique().eq(1).all()


def test_two_workers_give_identical_rows(
    smoke_one_worker: tuple[Path, SweepOutcome], tmp_path: Path
) -> None:
    two = run_sweep(load_sweep(SMOKE), tmp_path, LocalBackend(2), progress=False)
    pd.testing.assert_frame_equal(comparable(two.rows), comparable(smoke_one_worker[1].rows))


def test_dask_local_cluster_gives_identical_rows(
    smoke_one_worker: tuple[Path, SweepOutcome], tmp_path: Path
) -> None:
    pytest.importorskip("distributed")
    from sumoshield.sweep.backends import DaskBackend

    dask = run_sweep(load_sweep(SMOKE), tmp_path, DaskBackend(2), progress=False)
    pd.testing.assert_frame_equal(comparable(dask.rows), comparable(smoke_one_worker[1].rows))


def test_failing_run_is_recorded_and_the_sweep_goes_on(tmp_path: Path) -> None:
    # The shield was derived for the bundled walkers; faster ones make run() raise
    # (a real error inside the worker), only for the shielded run.
    text = (DATA_DIR / "scenarios" / "crosswalk.toml").read_text(encoding="utf-8")
    (tmp_path / "fast-ego.toml").write_text(
        text.replace("max_speed_mps = 1.39", "max_speed_mps = 1.6"), encoding="utf-8"
    )
    sweep = tmp_path / "sweep.toml"
    sweep.write_text('scenarios = ["fast-ego.toml"]\ndelay_steps = 0\n', encoding="utf-8")
    outcome = run_sweep(load_sweep(sweep), tmp_path / "out", LocalBackend(2), progress=False)
    rows = outcome.rows.set_index("shielded")
    assert outcome.failed == 1
    assert rows.loc[True, "status"] == "failed"
    assert rows.loc[True, "error"].startswith(
        "ConfigError: The 'pedestrian.max_speed_mps' parameter of shield spec sumo-crosswalk.toml"
    )
    assert pd.isna(rows.loc[True, "steps"])
    assert rows.loc[False, "status"] == "ok"
    assert summary_runs(outcome) == {True: (0, 1), False: (1, 0)}


def summary_runs(outcome: SweepOutcome) -> dict[bool, tuple[int, int]]:
    s = outcome.summary
    return {bool(r.shielded): (int(r.runs), int(r.failed)) for r in s.itertuples()}


def test_killed_worker_is_recorded_and_the_pool_recreated(
    smoke_one_worker: tuple[Path, SweepOutcome], tmp_path: Path
) -> None:
    backend = LocalBackend(2, crashing_task)
    outcome = run_sweep(load_sweep(SMOKE), tmp_path, backend, progress=False)
    rows = outcome.rows.set_index("key")
    assert outcome.failed == 1
    assert rows.loc[CRASH_KEY, "status"] == "failed"
    assert "worker process died" in rows.loc[CRASH_KEY, "error"]
    assert backend.pools_created >= 3  # first, after the crash, after the solo rerun
    # The runs that shared the broken pool were rerun and match the reference.
    ok = comparable(outcome.rows[outcome.rows["key"] != CRASH_KEY])
    ref = smoke_one_worker[1].rows
    pd.testing.assert_frame_equal(ok, comparable(ref[ref["key"] != CRASH_KEY]))
