"""Tabulate the SUMO issue's acceptance sweeps (sweep-safety and sweep-unshielded).

uv run sumoshield sweep scenarios/sweep-safety.toml --out sweeps/safety
uv run sumoshield sweep scenarios/sweep-unshielded.toml --out sweeps/unshielded
uv run python tools/summarize_safety.py sweeps/safety sweeps/unshielded
"""

from __future__ import annotations

import sys

import pandas as pd


def main() -> None:
    safety, unshielded = (pd.read_parquet(f"{d}/runs") for d in sys.argv[1:3])
    pd.set_option("display.width", 200)
    pd.set_option("display.max_rows", 500)
    ok = safety[safety.status == "ok"]
    print(
        f"shielded: {len(safety)} runs ({len(ok)} ok), collisions {int(ok.collisions.sum())}, "
        f"empty allowed steps {int(ok.empty_allowed_steps.sum())}"
    )
    table = ok.groupby(["scenario", "others", "info_model", "density_per_h", "delay"]).agg(
        runs=("seed", "size"),
        collisions=("collisions", "sum"),
        empty_steps=("empty_allowed_steps", "sum"),
        interventions=("interventions", "mean"),
        arrived=("ego_travel_time_s", lambda s: s.notna().mean()),
        travel_time_s=("ego_travel_time_s", "mean"),
        decide_us=("shield_decide_us_mean", "mean"),
        road_users=("road_users_mean", "mean"),
    )
    print(table.round(2).to_string())
    base = unshielded[unshielded.status == "ok"]
    print(f"\nunshielded: {len(unshielded)} runs")
    print(
        base.groupby(["scenario", "others", "density_per_h"])
        .agg(
            runs=("seed", "size"),
            collided_share=("collisions", lambda s: (s > 0).mean()),
            travel_time_s=("ego_travel_time_s", "mean"),
        )
        .round(3)
        .to_string()
    )


if __name__ == "__main__":
    main()
