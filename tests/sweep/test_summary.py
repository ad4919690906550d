"""The summary table with its intervals, the SUMO-driver reference, CSV and figures."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from sumoshield.sweep.figures import write_figures
from sumoshield.sweep.summary import (
    COLUMNS,
    bootstrap_ratio,
    format_table,
    summarise,
    wilson,
    write_csv,
)


def _rows() -> pd.DataFrame:
    base = {
        "scenario": "intersection",
        "density_per_h": 900.0,
        "info_model": "ego-exact",
        "others": "sumo",
        "decision_period_s": 0.5,
        "empty_allowed_steps": 0,
        "seed": 0,
    }
    rows = [
        # two ok shielded runs at delay 1: 60 interventions over 2 minutes of ego time
        {
            **base,
            "delay": 1,
            "shielded": True,
            "status": "ok",
            "steps": 120,
            "collisions": 0,
            "interventions": 20,
            "ego_travel_time_s": 50.0,
        },
        {
            **base,
            "delay": 1,
            "shielded": True,
            "status": "ok",
            "steps": 120,
            "collisions": 1,
            "interventions": 40,
            "ego_travel_time_s": None,
            "empty_allowed_steps": 3,
        },
        {
            **base,
            "delay": 1,
            "shielded": True,
            "status": "failed",
            "steps": None,
            "collisions": None,
            "interventions": None,
            "ego_travel_time_s": None,
        },
        {
            **base,
            "delay": 1,
            "shielded": False,
            "status": "ok",
            "steps": 60,
            "collisions": 2,
            "interventions": 0,
            "ego_travel_time_s": 30.0,
        },
        {
            **base,
            "delay": 2,
            "shielded": False,
            "status": "ok",
            "steps": 60,
            "collisions": 0,
            "interventions": 0,
            "ego_travel_time_s": 30.0,
            "density_per_h": None,
        },
    ]
    return pd.DataFrame(rows)


def test_summary_rates() -> None:
    s = summarise(_rows())
    assert list(s.columns) == list(COLUMNS)
    row = s[(s["delay"] == 1) & s["shielded"]].iloc[0]
    assert (row["runs"], row["failed"]) == (2, 1)
    assert row["collision_rate"] == pytest.approx(0.5)
    assert row["interventions_per_min"] == pytest.approx(60 / 2.0)
    assert row["arrived_rate"] == pytest.approx(0.5)
    assert row["travel_time_s_mean"] == pytest.approx(50.0)
    assert row["empty_allowed_steps_mean"] == pytest.approx(1.5)
    assert len(s) == 3
    text = format_table(s)
    assert "default" in text  # the scenario's own density
    assert summarise(_rows().iloc[0:0]).empty


def test_wilson_interval_golden() -> None:
    # Textbook values (Agresti & Coull; Newcombe 1998, table I): 0/10, 1/10, 10/10.
    assert wilson(0, 10) == pytest.approx((0.0, 0.2775), abs=1e-4)
    assert wilson(1, 10) == pytest.approx((0.0179, 0.4042), abs=1e-4)
    assert wilson(10, 10) == pytest.approx((0.7225, 1.0), abs=1e-4)
    assert all(v != v for v in wilson(0, 0))


def test_bootstrap_interval_covers_the_mean_and_is_reproducible() -> None:
    x = np.array([10.0, 12.0, 11.0, 30.0, 9.0, 10.5])
    lo, hi = bootstrap_ratio(x, np.ones_like(x))
    assert lo < x.mean() < hi
    assert (lo, hi) == bootstrap_ratio(x, np.ones_like(x))
    assert all(v != v for v in bootstrap_ratio(x[:1], np.ones(1)))


def test_summary_intervals_and_arrivals() -> None:
    s = summarise(_rows())
    row = s[(s["delay"] == 1) & s["shielded"]].iloc[0]
    assert (row["collision_rate_lo"], row["collision_rate_hi"]) == pytest.approx(wilson(1, 2))
    assert (row["arrived_rate_lo"], row["arrived_rate_hi"]) == pytest.approx(wilson(1, 2))
    # One arrival: no spread, no bootstrap interval.
    assert row["travel_time_s_lo"] != row["travel_time_s_lo"]
    # The unshielded run at delay 1 left the network after colliding: not an arrival.
    hit = s[(s["delay"] == 1) & ~s["shielded"]].iloc[0]
    assert hit["arrived_rate"] == 0.0
    assert hit["travel_time_s_mean"] != hit["travel_time_s_mean"]


def _traffic(seed: int, driver: str, arrived: bool, travel: float | None, **kw: object) -> dict:
    return {
        "scenario": "crosswalk",
        "delay": None if driver == "sumo" else 2,
        "density_per_h": 150.0,
        "info_model": None if driver == "sumo" else "ego-exact",
        "others": "sumo",
        "ego_driver": driver,
        "shielded": driver != "sumo",
        "seed": seed,
        "status": "ok",
        "decision_period_s": 0.5,
        "steps": 100,
        "collisions": 0,
        "interventions": 10,
        "empty_allowed_steps": 0,
        "arrived": arrived,
        "ego_travel_time_s": travel,
        **kw,
    }


def test_relative_to_sumo_driver_over_the_same_seeds() -> None:
    rows = pd.DataFrame(
        [
            _traffic(0, "reckless", True, 60.0),
            _traffic(1, "reckless", False, None),
            _traffic(0, "sumo", True, 40.0),
            _traffic(1, "sumo", True, 50.0),
            # Another seed of SUMO's driver that the shielded cell did not run.
            _traffic(2, "sumo", False, None),
            # Other traffic (another density): never the reference.
            _traffic(0, "sumo", False, None, density_per_h=450.0),
        ]
    )
    s = summarise(rows)
    cell = s[s["ego_driver"] == "reckless"].iloc[0]
    assert cell["sumo_arrived_rate"] == pytest.approx(1.0)
    assert cell["arrived_vs_sumo"] == pytest.approx(0.5)
    assert cell["sumo_travel_time_s_mean"] == pytest.approx(45.0)
    assert cell["travel_time_vs_sumo"] == pytest.approx(60.0 / 45.0)
    ref = s[(s["ego_driver"] == "sumo") & (s["density_per_h"] == 150.0)].iloc[0]
    assert ref["runs"] == 3 and ref["delay"] != ref["delay"]  # one cell, whatever the delay
    assert "arrived_vs_sumo" in format_table(s)


def test_csv_and_figures(tmp_path: Path) -> None:
    s = summarise(_rows())
    csv = write_csv(s, tmp_path / "summary.csv")
    back = pd.read_csv(csv)
    assert list(back.columns) == list(COLUMNS)
    assert len(back) == len(s)
    assert "collision_rate_lo" in back and "travel_time_s_hi" in back
    files = write_figures(s, tmp_path / "figures")
    assert sorted(p.name for p in files) == [
        "intersection-ego-exact.png",
        "intersection-ego-exact.svg",
    ]
    assert all(p.stat().st_size > 1000 for p in files)
    assert files[0].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert b"<svg" in files[1].read_bytes()[:2000]
    assert not list((tmp_path / "figures").glob(".*"))


def test_figures_draw_the_sumo_driver_reference(tmp_path: Path) -> None:
    rows = pd.DataFrame(
        [_traffic(i, "reckless", True, 60.0 + i) for i in range(3)]
        + [_traffic(i, "sumo", True, 40.0 + i) for i in range(3)]
    )
    [png, svg] = write_figures(summarise(rows), tmp_path)
    assert png.name == "crosswalk-ego-exact.png"
    assert b"SUMO&#39;s driver" in svg.read_bytes() or b"SUMO's driver" in svg.read_bytes()
