"""Time stepping a scenario bare (no shield): SUMO steps per second and wall time.

Usage::

    uv run python tools/bench_sumo_bare.py [SCENARIO] [--seeds N] [--observe]

With ``--observe`` the batched snapshot read is done every decision step, as the
runtime loop does; the ego is the unshielded reckless agent.
"""

from __future__ import annotations

import argparse
import time

from sumoshield.sim.ids import EGO_ID
from sumoshield.sim.scenario import load_scenario
from sumoshield.sim.session import SumoSession


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print what it measured."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default="intersection")
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--observe", action="store_true")
    args = parser.parse_args(argv)
    steps = 0
    collided = 0
    wall = 0.0
    for seed in range(args.seeds):
        sc = load_scenario(args.scenario).with_overrides(seed=seed)
        target = sc.ego.target_speed_mps
        start = time.perf_counter()
        with SumoSession(sc) as sim:
            hit = False
            while sim.time_s < sc.duration_s - 1e-9:
                snap = sim.observe() if args.observe else None
                if snap is not None:
                    v = snap.ego.speed_mps
                    a = sc.ego.accel_mps2 if v < target - 0.3 else 0.0
                    sim.set_ego_speed_profile(-sc.ego.decel_mps2 if v > target + 0.3 else a)
                for _ in range(sc.steps_per_decision):
                    hit |= any(EGO_ID in c.pair for c in sim.step())
                    steps += 1
        wall += time.perf_counter() - start
        collided += hit
    print(
        f"{args.scenario}: {args.seeds} runs, {steps} steps, wall {wall:.2f} s, "
        f"{steps / wall:.0f} steps/s, {wall / args.seeds:.3f} s/run, "
        f"ego collided in {collided}/{args.seeds} runs (observe={args.observe})"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
