"""Shielded runs against the same scenario stepped bare; shield decision times.

For each seed, the shielded run (the full loop: observe, delay, shield, actuate)
is timed, then SUMO is stepped bare (no observation, no shield, the ego at a
constant speed) for exactly as many SUMO steps. The ratio is the loop's cost over
SUMO's own, in wall time and in this process's CPU time (libsumo runs in it; on a
shared machine the CPU ratio is the steadier one). The shield's decision time is
reported per step and per road user.

    uv run python tools/bench_runtime.py [SCENARIO] [--seeds N] [--info-model M] [--others O]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from sumoshield.abstraction.binding import ShieldCache
from sumoshield.games.solve import InfoModel
from sumoshield.runtime.loop import RunConfig, run
from sumoshield.sim.geometry import conflict_geometry
from sumoshield.sim.scenario import load_scenario
from sumoshield.sim.session import OthersMode, SumoSession


def bare(scenario_name: str, seed: int, sumo_steps: int, waiting: int) -> tuple[float, ...]:
    """Wall and CPU seconds of ``sumo_steps`` bare SUMO steps, and the CPU seconds of
    the first ``waiting`` of them (before the ego departs)."""
    sc = load_scenario(scenario_name).with_overrides(seed=seed)
    geometry = conflict_geometry(sc)  # a shielded run takes it from its cache: not timed
    start, cpu = time.perf_counter(), time.process_time()
    waited = 0.0
    with SumoSession(sc, geometry=geometry) as sim:
        for i in range(sumo_steps):
            if i == waiting:
                waited = time.process_time() - cpu
            sim.step()
    return time.perf_counter() - start, time.process_time() - cpu, waited


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default="intersection")
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--info-model", default="ego-exact")
    parser.add_argument("--others", default="sumo")
    args = parser.parse_args()
    base = load_scenario(args.scenario)
    model, others = InfoModel(args.info_model), OthersMode(args.others)
    # One cache for all runs, as a sweep worker has: the shield is loaded and checked once.
    cache = ShieldCache()
    run(RunConfig(base, info_model=model), quiet=True, cache=cache)
    shielded, bare_s, per_step, per_user = [], [], [], []
    shielded_cpu, bare_cpu, wait_cpu = [], [], []
    for seed in range(args.seeds):
        sc = base.with_overrides(seed=seed)
        start, cpu = time.perf_counter(), time.process_time()
        r = run(RunConfig(sc, info_model=model, others=others), quiet=True, cache=cache)
        shielded.append(time.perf_counter() - start)
        shielded_cpu.append(time.process_time() - cpu)
        # SUMO steps the run made: waiting for the ego, then its decision steps.
        waited = sc.ego.depart_s - sc.begin_s  # a configuration's begin is not 0
        waiting = round(waited / sc.step_length_s)
        sumo_steps = waiting + round(r.steps * sc.decision_period_s / sc.step_length_s)
        wall, used, before = bare(args.scenario, seed, sumo_steps, waiting)
        bare_s.append(wall)
        bare_cpu.append(used)
        wait_cpu.append(before)
        assert r.shield_decide_us_mean is not None
        per_step.append(r.shield_decide_us_mean)
        per_user.append(r.shield_decide_us_mean / max(r.road_users_mean, 1.0))
    ratio = np.sum(shielded) / np.sum(bare_s)
    cpu_ratio = np.sum(shielded_cpu) / np.sum(bare_cpu)
    print(
        f"{args.scenario} ({model.value}, others {others.value}), {args.seeds} seeds: "
        f"shielded {np.sum(shielded):.2f} s, bare {np.sum(bare_s):.2f} s, ratio {ratio:.2f}x; "
        f"CPU {np.sum(shielded_cpu):.2f} s against {np.sum(bare_cpu):.2f} s, {cpu_ratio:.2f}x "
        "(target <= 1.3x)"
    )
    # While the ego drives: the SUMO steps before it departs are the same bare and
    # shielded (the loop only steps SUMO then), so their CPU time is taken off both.
    if np.sum(wait_cpu) > 0:
        driving = (np.sum(shielded_cpu) - np.sum(wait_cpu)) / (np.sum(bare_cpu) - np.sum(wait_cpu))
        print(
            f"  while the ego drives (CPU, the {np.sum(wait_cpu):.2f} s before its "
            f"departure taken off both): {driving:.2f}x"
        )
    print(
        f"  shield decision: {np.mean(per_step):.0f} us per step, "
        f"{np.mean(per_user):.1f} us per road user (target < 50 us)"
    )


if __name__ == "__main__":
    main()
