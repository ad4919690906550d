"""Shielded runs on a scenario of one's own against SUMO's driver and the reckless ego.

For each ego departure time and SUMO seed: the shielded reckless ego (collisions,
empty allowed sets, arrival, travel time), SUMO's own driver (``--ego sumo``) and
the reckless ego unshielded. Prints one line per driver with the totals::

    uv run python tools/measure_own_network.py mynet/grid.toml --departures 30 50 70 --seeds 10 11
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time

from sumoshield.abstraction.binding import ShieldCache
from sumoshield.runtime.loop import EgoDriver, RunConfig, run
from sumoshield.sim.scenario import load_scenario


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario")
    parser.add_argument("--departures", type=float, nargs="+", default=[30.0, 50.0, 70.0, 90.0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[10, 11, 12])
    args = parser.parse_args()
    base = load_scenario(args.scenario)
    cache = ShieldCache()  # one load (and certificate check) of the shield for every run
    drivers = {
        "shielded": {},
        "sumo-driver": {"ego_driver": EgoDriver.SUMO},
        "unshielded": {"shielded": False},
    }
    for label, kw in drivers.items():
        rows = []
        start = time.perf_counter()
        for t in args.departures:
            ego = dataclasses.replace(base.ego, depart_s=t)
            sc = dataclasses.replace(base, ego=ego, duration_s=t + 90.0)
            for seed in args.seeds:
                rows.append(
                    run(RunConfig(sc.with_overrides(seed=seed), **kw), quiet=True, cache=cache)
                )
        travel = [r.ego_travel_time_s for r in rows if r.ego_travel_time_s is not None]
        median = statistics.median(travel) if travel else float("nan")
        print(
            f"{base.name} {label}: runs {len(rows)}, collisions {sum(r.collisions for r in rows)} "
            f"(runs hit {sum(r.collisions > 0 for r in rows)}), empty allowed sets "
            f"{sum(r.empty_allowed_steps for r in rows)}, arrived {sum(r.arrived for r in rows)}, "
            f"travel median {median:.1f} s "
            f"(max {max(travel, default=float('nan')):.1f}), "
            f"wall {time.perf_counter() - start:.0f} s"
        )


if __name__ == "__main__":
    main()
