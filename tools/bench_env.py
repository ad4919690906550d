"""Environment steps per second, single and vectorised, against bare SUMO stepping.

Usage::

    uv run python tools/bench_env.py [SCENARIO] [--steps N] [--workers W] [--delay K]

One environment step is one decision period: the shield's allowed set, the
action, the SUMO steps of the period, the next observation. *Bare* is the same
decision period without sumoshield's runtime: one batched snapshot read, the
ego's speed command, the SUMO steps (``tools/bench_sumo_bare.py --observe``).
Both drive the ego like the reckless agent (accelerate below its target speed,
keep it there) and start a new episode when it arrives or the scenario ends;
steps are timed apart from episode starts (a SUMO start; a reset), and with them. Vectorised:
``W`` environments in spawned subprocesses (``sumoshield.envs.make_vector``),
against ``W`` bare processes; on a machine with fewer than ``W`` cores they
share them.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from sumoshield.runtime.agent import ACCELERATE, BRAKE, KEEP
from sumoshield.sim.scenario import Scenario, load_scenario
from sumoshield.sim.session import SumoSession
from sumoshield.sweep.lifeline import spawn_pool


def reckless(speed_mps: float, target_mps: float) -> int:
    """The reckless agent's rule on the ego's speed."""
    if speed_mps < target_mps - 0.5:
        return ACCELERATE
    return BRAKE if speed_mps > target_mps + 0.5 else KEEP


def bare(scenario: str, delay: int, steps: int, seed: int = 0) -> tuple[float, float, int]:
    """``steps`` bare decision periods: (stepping seconds, start seconds, episodes)."""
    base = load_scenario(scenario).with_overrides(delay=delay)
    done = episodes = 0
    wall = start_wall = 0.0
    while done < steps:
        sc: Scenario = base.with_overrides(seed=seed + episodes)
        episodes += 1
        t0 = time.perf_counter()
        with SumoSession(sc) as sim:
            while not sim.ego_departed:
                sim.step()
            start_wall += time.perf_counter() - t0
            t1 = time.perf_counter()
            accel = sc.ego.action_accelerations_mps2
            while done < steps and sim.time_s < sc.end_s and not sim.ego_arrived:
                snap = sim.observe()
                if snap is not None:
                    action = reckless(snap.ego.speed_mps, sc.ego.target_speed_mps)
                    sim.set_ego_speed_profile(accel[action])
                for _ in range(sc.steps_per_decision):
                    sim.step()
                    if sim.ego_arrived:
                        break
                done += 1
            wall += time.perf_counter() - t1
    return wall, start_wall, episodes


def single(scenario: str, delay: int, steps: int) -> tuple[float, float, int, float]:
    """``steps`` environment steps: (stepping seconds, reset seconds, episodes, seconds
    in the shield's decisions)."""
    import sumoshield.envs

    env = sumoshield.envs.make("sumoshield/Scenario-v0", scenario=scenario, delay=delay)
    inner = env.unwrapped
    assert isinstance(inner, sumoshield.envs.SumoShieldEnv)
    target = inner.scenario.ego.target_speed_mps
    wall = reset_wall = shield_s = 0.0
    episodes = 0
    done = steps
    while done > 0:
        t0 = time.perf_counter()
        obs, _ = env.reset(seed=episodes)
        reset_wall += time.perf_counter() - t0
        control = inner.control
        episodes += 1
        t1 = time.perf_counter()
        over = False
        while done > 0 and not over:
            obs, _, terminated, truncated, _ = env.step(reckless(float(obs[1]), target))
            over = terminated or truncated
            done -= 1
        wall += time.perf_counter() - t1
        if control is not None:
            shield_s += sum(control.decide_ns) / 1e9
    env.close()
    return wall, reset_wall, episodes, shield_s


def vector(scenario: str, delay: int, steps: int, workers: int) -> tuple[float, float]:
    """``steps`` steps of ``workers`` subprocess environments (autoreset): (seconds of
    stepping, of the first reset)."""
    import sumoshield.envs

    envs = sumoshield.envs.make_vector(
        "sumoshield/Scenario-v0", workers, scenario=scenario, delay=delay
    )
    target = load_scenario(scenario).ego.target_speed_mps
    t0 = time.perf_counter()
    obs, _ = envs.reset(seed=list(range(workers)))
    reset_wall = time.perf_counter() - t0
    t1 = time.perf_counter()
    for _ in range(steps):
        actions = np.array([reckless(float(o[1]), target) for o in obs])
        obs, *_ = envs.step(actions)
    wall = time.perf_counter() - t1
    envs.close()
    return wall, reset_wall


def bare_vector(scenario: str, delay: int, steps: int, workers: int) -> float:
    """``workers`` bare processes of ``steps`` decision periods each, at once: the
    longest one's seconds of stepping and of SUMO starts (process starts left out)."""
    with spawn_pool(workers) as pool:
        outs = list(
            pool.map(bare, [scenario] * workers, [delay] * workers, [steps] * workers,
                     [100 * i for i in range(workers)])
        )  # fmt: skip
    return max(wall + start for wall, start, _ in outs)


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print what it measured."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default="intersection")
    parser.add_argument("--steps", type=int, default=2000, help="decision steps per measurement")
    parser.add_argument("--workers", type=int, default=4, help="vectorised environments")
    parser.add_argument("--delay", type=int, default=2)
    args = parser.parse_args(argv)
    sc, k, n, w = args.scenario, args.delay, args.steps, args.workers

    b_wall, b_start, b_eps = bare(sc, k, n)
    e_wall, e_reset, e_eps, e_shield = single(sc, k, n)
    bare_sps, env_sps = n / b_wall, n / e_wall
    bare_all, env_all = n / (b_wall + b_start), n / (e_wall + e_reset)
    print(f"{sc}, delay {k}: {n} decision steps each")
    print(
        f"  bare SUMO:   {bare_sps:6.0f} steps/s stepping ({1e3 / bare_sps:.2f} ms/step), "
        f"{bare_all:.0f} with {b_eps} episode starts ({1e3 * b_start / b_eps:.0f} ms each)"
    )
    print(
        f"  environment: {env_sps:6.0f} steps/s stepping ({1e3 / env_sps:.2f} ms/step), "
        f"{env_all:.0f} with {e_eps} resets ({1e3 * e_reset / e_eps:.0f} ms each); "
        f"{bare_sps / env_sps:.2f}x bare per step"
    )
    rest = (e_wall - e_shield) / n
    print(
        f"    of which the shield's decisions {1e3 * e_shield / n:.2f} ms/step; the rest "
        f"{1e3 * rest:.2f} ms/step, {rest * bare_sps:.2f}x bare"
    )
    per = max(1, n // w)
    v_wall, v_reset = vector(sc, k, per, w)
    bv_wall = bare_vector(sc, k, per, w)
    vec_sps, bare_vec_sps = per * w / v_wall, per * w / bv_wall
    print(
        f"  vectorised, {w} processes ({per} steps each, autoresets included; first reset "
        f"{v_reset:.1f} s): {vec_sps:.0f} steps/s in all; bare in {w} processes, starts "
        f"included, {bare_vec_sps:.0f} steps/s; {bare_vec_sps / vec_sps:.2f}x bare"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
