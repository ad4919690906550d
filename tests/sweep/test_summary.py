"""The summary table, its CSV and the rerun plots (read back with rerun's reader)."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest
import rerun.chunk as rrc

from sumoshield.sweep.summary import COLUMNS, format_table, summarise, write_csv, write_plots


def _rows() -> pd.DataFrame:
    base = {
        "scenario": "intersection",
        "density_per_h": 900.0,
        "info_model": "ego-exact",
        "others": "sumo",
        "decision_period_s": 0.5,
        "empty_allowed_steps": 0,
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


def test_csv_and_plots(tmp_path: Path) -> None:
    s = summarise(_rows())
    csv = write_csv(s, tmp_path / "summary.csv")
    back = pd.read_csv(csv)
    assert list(back.columns) == list(COLUMNS)
    assert len(back) == len(s)
    rrd = write_plots(s, tmp_path / "summary.rrd")
    assert not list(tmp_path.glob(".*.tmp"))
    reader = rrc.RrdReader(rrd)
    assert reader.recordings()
    schema = str(reader.store().schema())
    assert "/collision_rate/intersection/ego-exact/sumo/shielded/rho_900" in schema
    assert "/interventions_per_min/intersection/ego-exact/sumo/unshielded/rho_default" in schema
    assert "delay_steps" in schema
