"""The share of crossing road users' observations that reach the shield, on generated networks.

Generates the test networks (a 2-lane grid with traffic lights guessed, a 5-arm
junction with 2 lanes per arm) with netgenerate, writes their scenarios as a
user would, and counts, per decision step, the crossing vehicles SUMO has within
the sensing range and how many of them are in the shield's snapshot.

    uv run python tools/measure_observation_share.py --seeds 5
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from sumoshield.sim.scenario import load_scenario
from tests.sim.generated import NETWORKS, generate, observation_share


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        for name in NETWORKS:
            scenario, _ = generate(name, Path(tmp))
            base = load_scenario(scenario)
            seen = present = 0
            for seed in range(args.seeds):
                s, p = observation_share(base.with_overrides(seed=seed))
                seen, present = seen + s, present + p
            print(
                f"{name}: {seen} of {present} observations reach the shield "
                f"({100 * seen / present:.1f} %), {args.seeds} seeds"
            )


if __name__ == "__main__":
    main()
