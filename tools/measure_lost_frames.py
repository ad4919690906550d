"""Shielded runs with lost frames (drop mode): collisions, empty sets, beyond-bound steps.

For each scenario, loss probability and delay, runs the given seeds in drop mode
(at most ``max_consecutive_losses`` lost frames in a row are assumed, the
scenario's default) and prints one row: collisions, runs with a collision, empty
allowed sets (within the loss bound), steps beyond the loss bound, stale steps
and arrivals. Every number should be 0 in the first three columns.

    uv run python tools/measure_lost_frames.py [--scenarios S ...] [--drop P ...]
        [--delays K ...] [--seeds N] [--info-model M] [--others O]
"""

from __future__ import annotations

import argparse
import dataclasses

from sumoshield.errors import SumoShieldError
from sumoshield.games.solve import InfoModel
from sumoshield.runtime.loop import RunConfig, run
from sumoshield.sim.scenario import DelayMode, load_scenario
from sumoshield.sim.session import OthersMode


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", nargs="+", default=["crosswalk", "intersection"])
    parser.add_argument("--drop", nargs="+", type=float, default=[0.2, 0.9])
    parser.add_argument("--delays", nargs="+", type=int, default=[0, 1, 2, 3])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--info-model", default="ego-exact")
    parser.add_argument("--others", default="sumo")
    args = parser.parse_args()
    model, others = InfoModel(args.info_model), OthersMode(args.others)
    print(
        f"{'scenario':<13} {'drop':>4} {'delay':>5} {'H':>2} {'runs':>4} {'collisions':>10} "
        f"{'collided':>8} {'empty':>5} {'beyond':>6} {'stale':>6} {'arrived':>7}"
    )
    for name in args.scenarios:
        base = load_scenario(name)
        for p in args.drop:
            for k in args.delays:
                sc = dataclasses.replace(
                    base.with_overrides(delay=k), delay_mode=DelayMode.DROP, drop_probability=p
                )
                horizon = k + sc.max_consecutive_losses
                try:
                    results = [
                        run(
                            RunConfig(
                                sc.with_overrides(seed=seed), info_model=model, others=others
                            ),
                            quiet=True,
                        )
                        for seed in range(1, args.seeds + 1)
                    ]
                except SumoShieldError as exc:
                    print(f"{name:<13} {p:>4} {k:>5} {horizon:>2} refused: {exc}")
                    continue
                print(
                    f"{name:<13} {p:>4} {k:>5} {horizon:>2} {len(results):>4} "
                    f"{sum(r.collisions for r in results):>10} "
                    f"{sum(r.collisions > 0 for r in results):>8} "
                    f"{sum(r.empty_allowed_steps for r in results):>5} "
                    f"{sum(r.beyond_bound_steps for r in results):>6} "
                    f"{sum(r.stale_observation_steps for r in results):>6} "
                    f"{sum(r.arrived for r in results):>7}",
                    flush=True,
                )


if __name__ == "__main__":
    main()
