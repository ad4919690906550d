"""Shared sweep fixtures: the smoke sweep, run once on one local worker."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from sumoshield.data import DATA_DIR
from sumoshield.sweep.backends import LocalBackend
from sumoshield.sweep.config import load_sweep
from sumoshield.sweep.driver import SweepOutcome, run_sweep

SMOKE = DATA_DIR / "scenarios" / "sweep-smoke.toml"

VOLATILE = ("wall_s", "shield_decide_us_mean", "recording")
"""Columns that measure the machine, not the run."""


def comparable(rows: pd.DataFrame) -> pd.DataFrame:
    """The rows without machine-dependent columns, sorted by key, numbers as floats
    (a column with a failed run's null is float, the same column without is int)."""
    out = rows.drop(columns=list(VOLATILE)).sort_values("key").reset_index(drop=True)
    numeric = out.select_dtypes("number").columns
    # A failed run's null makes a boolean column object-typed.
    return out.astype(
        {**dict.fromkeys(numeric, "float64"), "arrived": "boolean", "unsound": "boolean"}
    )


@pytest.fixture(scope="session")
def smoke_one_worker(
    shield_cache: Path, tmp_path_factory: pytest.TempPathFactory
) -> tuple[Path, SweepOutcome]:
    """The smoke sweep on a one-worker local pool (the reference rows)."""
    out = tmp_path_factory.mktemp("smoke-1")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("SUMOSHIELD_CACHE", str(shield_cache))
        outcome = run_sweep(load_sweep(SMOKE), out, LocalBackend(1), progress=False)
    return out, outcome
