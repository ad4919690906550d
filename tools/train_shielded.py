"""Learning curve: PPO unshielded, PPO shielded, MaskablePPO masked; collisions while learning.

Needs the ``rl`` extra (stable-baselines3, sb3-contrib, gymnasium, and torch: a
CPU build is enough, see docs/gymnasium.md)::

    uv run --no-sync python tools/train_shielded.py --timesteps 12000 --seeds 2 \\
        --eval-seeds 1000:1020 --delays 0 2 --out /tmp/rl_out

Three variants on ``sumoshield/Intersection-v0`` (the bundled intersection), each
with the same budget (``--timesteps`` environment steps, one decision period each)
and the same training seeds, at each delay (the shield is bound for the delay):

* ``ppo``: PPO, ``shield="off"``: the learner's action is applied as given;
* ``ppo-shield``: PPO, ``shield="substitute"``: the shield replaces a disallowed
  action by its own (the paper's setting; ``info["intervened"]``);
* ``maskable``: sb3-contrib's MaskablePPO, ``shield="off"``, the policy's
  distribution restricted to ``env.action_masks()`` (the shield's allowed set; all
  three actions when the set is empty, where the fail-safe brakes in the shield's
  runs but here the sampled action is applied). A forbidden action is never
  sampled, so nothing needs replacing; the environment would apply one as given.

Training episodes take their seeds from a sequence of their own per training seed
(``1_000_000 * (seed + 1) + episode``); evaluation runs the trained policy
(deterministic) on ``--eval-seeds``, which must be disjoint from every training
episode's seed (checked), next to SUMO's driver and the reckless agent (unshielded,
and shielded at each delay) run by ``sumoshield.run`` on the same seeds.

Prints per variant and delay the collisions during training and the evaluation
table (arrival share, mean travel time of arrivals, collisions, interventions and
actions outside the shield's allowed set per episode), and writes atomically into
``--out``: ``training.csv`` (one row per training episode), ``evaluation.csv`` (one
row per evaluation episode), ``summary.json`` and ``learning_curve.png``
(cumulative collisions during training and the arrival share of training episodes,
mean over training seeds with a 95 % Student-t band).

Training runs go one after another in this process, on one torch thread, or with
``--jobs N`` in N spawned processes (one libsumo and one torch thread each).
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import platform
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import sumoshield
import sumoshield.envs
from sumoshield.inputs import write_atomically

ENV_ID = "sumoshield/Intersection-v0"
SCENARIO = "intersection"
VARIANTS: dict[str, tuple[str, bool]] = {
    "ppo": ("off", False),
    "ppo-shield": ("substitute", False),
    "maskable": ("off", True),
}
"""Variant -> (the environment's shield mode, masked policy)."""

TRAIN_SEED_STRIDE = 1_000_000
"""Training seed ``s`` runs episodes with seeds ``STRIDE * (s + 1) + i``."""

T_975 = (12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228)
"""Student-t 97.5 % quantiles for 1..10 degrees of freedom (1.96 beyond)."""

PPO_KWARGS: dict[str, Any] = {
    "n_steps": 512,
    "batch_size": 64,
    "n_epochs": 10,
    "learning_rate": 3e-4,
    "gamma": 0.99,
}


class Tally(gym.Wrapper[np.ndarray, Any, np.ndarray, Any]):
    """Seeds episodes from its own sequence and keeps one row per finished episode."""

    def __init__(self, env: Any, first_seed: int) -> None:
        super().__init__(env)
        self.next_seed = first_seed
        self.timestep = 0
        self.episodes: list[dict[str, Any]] = []
        self._mask = np.ones(3, np.bool_)
        self._row: dict[str, Any] = {}
        self._t0 = 0.0

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        episode_seed = self.next_seed
        self.next_seed += 1
        obs, info = self.env.reset(seed=episode_seed, options=options)
        self._mask, self._t0 = info["action_mask"], info["time_s"]
        self._row = {"episode_seed": episode_seed, "steps": 0, "return": 0.0}
        self._row |= {"intervened": 0, "outside_mask": 0}
        return obs, info

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        a = int(np.asarray(action).reshape(()))
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.timestep += 1
        row = self._row
        row["steps"] += 1
        row["return"] += reward
        row["intervened"] += bool(info["intervened"])
        row["outside_mask"] += bool(self._mask.any() and not self._mask[a])
        self._mask = info["action_mask"]
        if terminated or truncated:
            row["end_timestep"] = self.timestep
            row["collision"] = bool(info["collision"])
            row["arrived"] = bool(info["arrived"])
            row["travel_s"] = round(info["time_s"] - self._t0, 1) if info["arrived"] else None
            row["return"] = round(row["return"], 4)
            self.episodes.append(row)
        return obs, reward, terminated, truncated, info

    def action_masks(self) -> np.ndarray:
        """The shield's allowed set (MaskablePPO asks the outermost env)."""
        return self.env.action_masks()  # type: ignore[no-any-return]


def make_env(variant: str, delay: int, first_seed: int) -> Tally:
    shield, _ = VARIANTS[variant]
    return Tally(sumoshield.envs.make(ENV_ID, delay=delay, shield=shield), first_seed)


def train(
    variant: str, delay: int, seed: int, timesteps: int
) -> tuple[Any, Any, list[dict[str, Any]], float]:
    """One training run: (model, its VecNormalize, the training episodes, wall seconds)."""
    from sb3_contrib import MaskablePPO
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    tally = make_env(variant, delay, TRAIN_SEED_STRIDE * (seed + 1))
    venv = VecNormalize(DummyVecEnv([lambda: tally]), norm_obs=True, norm_reward=False)
    cls = MaskablePPO if VARIANTS[variant][1] else PPO
    kwargs = dict(PPO_KWARGS, n_steps=min(PPO_KWARGS["n_steps"], timesteps))
    kwargs["batch_size"] = min(kwargs["batch_size"], kwargs["n_steps"])
    model = cls("MlpPolicy", venv, seed=seed, device="cpu", verbose=0, **kwargs)
    start = time.perf_counter()
    model.learn(total_timesteps=timesteps)
    wall = time.perf_counter() - start
    # The episode cut off at the budget's end is not counted (it did not finish).
    venv.close()
    venv.training = False
    return model, venv, tally.episodes, wall


def evaluate(
    variant: str, delay: int, model: Any, norm: Any, seeds: Sequence[int]
) -> list[dict[str, Any]]:
    """The trained policy (deterministic) on each evaluation seed."""
    masked = VARIANTS[variant][1]
    tally = make_env(variant, delay, 0)
    rows = []
    try:
        for s in seeds:
            tally.next_seed = s
            obs, _ = tally.reset()
            done = False
            while not done:
                x = norm.normalize_obs(obs[None, :])
                if masked:
                    mask = tally.action_masks()[None, :]
                    action, _ = model.predict(x, deterministic=True, action_masks=mask)
                else:
                    action, _ = model.predict(x, deterministic=True)
                obs, _, terminated, truncated, _ = tally.step(int(action[0]))
                done = terminated or truncated
            rows.append(tally.episodes[-1])
    finally:
        tally.close()
    return rows


def baselines(delays: Sequence[int], seeds: Sequence[int]) -> list[dict[str, Any]]:
    """SUMO's driver and the reckless agent (unshielded; shielded at each delay)."""
    from sumoshield.runtime.loop import EgoDriver

    jobs: list[tuple[str, int | None, bool, Any]] = [("sumo", None, False, EgoDriver.SUMO)]
    jobs.append(("reckless", None, False, EgoDriver.RECKLESS))
    jobs += [("reckless-shield", d, True, EgoDriver.RECKLESS) for d in delays]
    rows = []
    base = sumoshield.load_scenario(SCENARIO)
    for agent, delay, shielded, driver in jobs:
        for s in seeds:
            sc = base.with_overrides(delay=delay or 0, seed=s)
            r = sumoshield.run(sumoshield.RunConfig(sc, shielded=shielded, ego_driver=driver))
            rows.append(
                {
                    "agent": agent,
                    "delay": delay,
                    "train_seed": None,
                    "episode_seed": s,
                    "steps": r.steps,
                    "arrived": r.arrived,
                    "collision": r.collisions > 0,
                    "travel_s": r.ego_travel_time_s,
                    "intervened": r.interventions,
                    "outside_mask": None,
                }
            )
    return rows


Run = tuple[str, int, int]
"""(variant, delay, training seed)."""
Outcome = tuple[list[dict[str, Any]], list[dict[str, Any]], float]
"""(training episodes, evaluation episodes, training wall seconds)."""


def train_and_evaluate(run: Run, timesteps: int, eval_seeds: Sequence[int]) -> Outcome:
    """One training run, checked against the evaluation seeds, then evaluated."""
    import torch

    torch.set_num_threads(1)
    variant, d, seed = run
    model, norm, episodes, wall = train(variant, d, seed, timesteps)
    used = {e["episode_seed"] for e in episodes} | {
        TRAIN_SEED_STRIDE * (seed + 1) + len(episodes)
    }  # and the one cut off at the budget's end
    if used & set(eval_seeds):
        raise SystemExit(f"evaluation seeds overlap training seeds of {variant} seed {seed}")
    return episodes, evaluate(variant, d, model, norm, eval_seeds), wall


def _run_all(runs: list[Run], args: argparse.Namespace) -> Iterator[tuple[Run, Outcome]]:
    """Every run, in this process (``--jobs 1``) or in that many spawned processes.

    Each run is independent (its own environment, libsumo and torch thread), so
    with ``--jobs N`` the runs go to N processes (libsumo: one simulation per
    process) and are reported as they finish; the results do not depend on N.
    """
    if args.jobs == 1:
        for run in runs:
            yield run, train_and_evaluate(run, args.timesteps, args.eval_seeds)
        return
    from concurrent.futures import as_completed

    from sumoshield.sweep.lifeline import spawn_pool

    with spawn_pool(args.jobs) as pool:
        futures = {
            pool.submit(train_and_evaluate, run, args.timesteps, args.eval_seeds): run
            for run in runs
        }
        for fut in as_completed(futures):
            yield futures[fut], fut.result()


# -- summaries ---------------------------------------------------------------------
def band(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and the half-width of a 95 % Student-t interval over axis 0."""
    n = values.shape[0]
    mean = values.mean(axis=0)
    if n < 2:
        return mean, np.zeros_like(mean)
    t = T_975[n - 2] if n - 1 <= len(T_975) else 1.96
    return mean, t * values.std(axis=0, ddof=1) / math.sqrt(n)


def cumulative(episodes: list[dict[str, Any]], grid: np.ndarray) -> np.ndarray:
    ends = np.array([e["end_timestep"] for e in episodes if e["collision"]], dtype=float)
    return np.searchsorted(np.sort(ends), grid, side="right").astype(float)


def binned_arrivals(episodes: list[dict[str, Any]], edges: np.ndarray) -> np.ndarray:
    ends = np.array([e["end_timestep"] for e in episodes], dtype=float)
    arrived = np.array([e["arrived"] for e in episodes], dtype=float)
    out = np.full(len(edges) - 1, np.nan)
    for i in range(len(edges) - 1):
        sel = (ends > edges[i]) & (ends <= edges[i + 1])
        if sel.any():
            out[i] = arrived[sel].mean()
    return out


def table(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One line per (agent, delay): arrival share, mean travel time, ... per episode."""
    groups: dict[tuple[str, Any], list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r["agent"], r["delay"]), []).append(r)
    order = [*VARIANTS, "sumo", "reckless", "reckless-shield"]
    out = []
    for (agent, delay), rs in sorted(
        groups.items(), key=lambda kv: (order.index(kv[0][0]), kv[0][1] or 0)
    ):
        times = [r["travel_s"] for r in rs if r["travel_s"] is not None]
        outside = [r["outside_mask"] for r in rs if r["outside_mask"] is not None]
        out.append(
            {
                "agent": agent,
                "delay": delay,
                "episodes": len(rs),
                "arrival_share": round(sum(r["arrived"] for r in rs) / len(rs), 4),
                "travel_s_mean": round(sum(times) / len(times), 2) if times else None,
                "collision_share": round(sum(r["collision"] for r in rs) / len(rs), 4),
                "interventions_per_episode": round(sum(r["intervened"] for r in rs) / len(rs), 2),
                "outside_mask_per_episode": round(sum(outside) / len(outside), 2)
                if outside
                else None,
            }
        )
    return out


def _fmt(value: Any, spec: str) -> str:
    return "-" if value is None else format(value, spec)


def print_table(lines: list[dict[str, Any]], train_collisions: dict[str, Any]) -> str:
    buf = io.StringIO()
    head = (
        f"{'agent':15s} {'delay':>5s} {'train_coll':>14s} {'eval_eps':>8s} {'arrive':>6s} "
        f"{'time_s':>6s} {'collide':>7s} {'interv/ep':>9s} {'outside/ep':>10s}"
    )
    print(head, file=buf)
    for row in lines:
        key = f"{row['agent']}@{row['delay']}"
        tc = train_collisions.get(key)
        tc_text = "-" if tc is None else "+".join(str(c) for c in tc)
        print(
            f"{row['agent']:15s} {_fmt(row['delay'], 'd'):>5s} {tc_text:>14s} "
            f"{row['episodes']:8d} {row['arrival_share']:6.0%} "
            f"{_fmt(row['travel_s_mean'], '6.1f'):>6s} {row['collision_share']:7.0%} "
            f"{row['interventions_per_episode']:9.2f} "
            f"{_fmt(row['outside_mask_per_episode'], '10.2f'):>10s}",
            file=buf,
        )
    return buf.getvalue()


def plot(
    training: dict[tuple[str, int], list[list[dict[str, Any]]]],
    delays: Sequence[int],
    timesteps: int,
    path: Path,
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    grid = np.linspace(0, timesteps, 201)
    edges = np.linspace(0, timesteps, 11)
    mids = (edges[:-1] + edges[1:]) / 2
    colors = {"ppo": "tab:red", "ppo-shield": "tab:blue", "maskable": "tab:green"}
    # The two shielded variants often lie on one another (0 collisions): dashes show both.
    styles = {"ppo": "-", "ppo-shield": "--", "maskable": ":"}
    fig, axes = plt.subplots(2, len(delays), figsize=(5 * len(delays), 7), squeeze=False)
    for j, d in enumerate(delays):
        top, bottom = axes[0][j], axes[1][j]
        for variant in VARIANTS:
            runs = training.get((variant, d))
            if not runs:
                continue
            n = len(runs)
            mean, half = band(np.stack([cumulative(eps, grid) for eps in runs]))
            label = f"{variant} (n={n})"
            top.plot(grid, mean, styles[variant], color=colors[variant], label=label, lw=2)
            top.fill_between(grid, mean - half, mean + half, color=colors[variant], alpha=0.2)
            share = np.stack([binned_arrivals(eps, edges) for eps in runs])
            m, h = band(share)
            bottom.plot(mids, m, styles[variant], marker="o", color=colors[variant], label=label)
            bottom.fill_between(mids, m - h, m + h, color=colors[variant], alpha=0.2)
        top.set_title(f"{SCENARIO}, delay {d} (shield bound {d})")
        top.set_ylabel("collisions during training (cumulative)")
        top.set_ylim(bottom=0)
        bottom.set_ylabel("arrival share of training episodes")
        bottom.set_ylim(-0.05, 1.05)
        bottom.set_xlabel("environment steps")
        for ax in (top, bottom):  # 140k, not 140000 (long labels ran together)
            ax.xaxis.set_major_formatter(
                matplotlib.ticker.FuncFormatter(lambda x, _: f"{x / 1000:g}k" if x else "0")
            )
        top.legend(loc="upper left")
        bottom.legend(loc="lower right")
    fig.suptitle("mean over training seeds, band: 95 % Student-t interval", fontsize=9)
    fig.tight_layout()
    write_atomically(path, lambda tmp: fig.savefig(tmp, format="png", dpi=110))
    plt.close(fig)


def write_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    def write(tmp: Path) -> None:
        with tmp.open("w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)

    write_atomically(path, write)


def seed_list(text: str) -> list[int]:
    """``N`` (0..N-1) or ``LO:HI`` (LO..HI-1)."""
    lo, _, hi = text.partition(":")
    return list(range(int(lo), int(hi)) if hi else range(int(lo)))


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--timesteps", type=int, default=12000, help="per training run")
    parser.add_argument("--seeds", type=seed_list, default=seed_list("2"), help="N or LO:HI")
    parser.add_argument("--eval-seeds", type=seed_list, default=seed_list("1000:1020"))
    parser.add_argument("--delays", type=int, nargs="+", default=[0, 2])
    parser.add_argument("--variants", nargs="+", choices=list(VARIANTS), default=list(VARIANTS))
    parser.add_argument("--out", type=Path, default=Path("rl_out"))
    parser.add_argument(
        "--jobs", type=int, default=1, help="training runs in parallel processes (default 1)"
    )
    args = parser.parse_args(argv)
    if args.timesteps < 1 or not args.seeds or not args.eval_seeds:
        parser.error("--timesteps, --seeds and --eval-seeds need at least one")
    if args.jobs < 1:
        parser.error("--jobs needs at least one")

    import torch

    torch.set_num_threads(1)
    args.out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    train_rows: list[dict[str, Any]] = []
    eval_rows: list[dict[str, Any]] = []
    by_seed: dict[tuple[str, int], dict[int, list[dict[str, Any]]]] = {}
    walls: dict[str, float] = {}
    runs = [(v, d, seed) for d in args.delays for v in args.variants for seed in args.seeds]
    for (variant, d, seed), (episodes, evals, wall) in _run_all(runs, args):
        by_seed.setdefault((variant, d), {})[seed] = episodes
        walls[f"{variant}@{d}#{seed}"] = round(wall, 1)
        hits = sum(e["collision"] for e in episodes)
        print(
            f"{variant:10s} delay {d} seed {seed}: {args.timesteps} steps in {wall:.0f} s "
            f"({args.timesteps / wall:.0f} steps/s), {len(episodes)} episodes, "
            f"{hits} collisions, eval arrivals "
            f"{sum(e['arrived'] for e in evals)}/{len(evals)}",
            flush=True,
        )
        common = {"agent": variant, "delay": d, "train_seed": seed}
        for i, e in enumerate(episodes):
            train_rows.append({**common, "episode": i, **e})
        for e in evals:
            kept = {k: e[k] for k in e if k not in ("end_timestep", "return")}
            eval_rows.append({**common, **kept})
        # What is done so far, in case a later run fails or is stopped.
        write_csv(args.out / "training.csv", train_rows)
        write_csv(args.out / "evaluation.csv", eval_rows)
    # In the order of the arguments, whatever order the runs finished in.
    training = {key: [got[s] for s in sorted(got)] for key, got in by_seed.items()}
    order = {run: i for i, run in enumerate(runs)}
    train_rows.sort(key=lambda r: (order[(r["agent"], r["delay"], r["train_seed"])], r["episode"]))
    eval_rows.sort(key=lambda r: order[(r["agent"], r["delay"], r["train_seed"])])
    eval_rows += baselines(args.delays, args.eval_seeds)
    lines = table(eval_rows)
    train_collisions = {
        f"{v}@{d}": [sum(e["collision"] for e in eps) for eps in runs]
        for (v, d), runs in training.items()
    }
    text = print_table(lines, train_collisions)
    print(
        f"\n{SCENARIO}: {args.timesteps} steps per run, training seeds {args.seeds}, "
        f"evaluation seeds {args.eval_seeds[0]}..{args.eval_seeds[-1]} "
        f"({len(args.eval_seeds)}); train_coll: collisions during training per seed"
    )
    print(text, end="")
    write_csv(args.out / "training.csv", train_rows)
    write_csv(args.out / "evaluation.csv", eval_rows)
    png = args.out / "learning_curve.png"
    plot(training, args.delays, args.timesteps, png)
    summary = {
        "scenario": SCENARIO,
        "env_id": ENV_ID,
        "timesteps": args.timesteps,
        "train_seeds": args.seeds,
        "eval_seeds": args.eval_seeds,
        "delays": args.delays,
        "variants": args.variants,
        "ppo": PPO_KWARGS,
        "train_collisions": train_collisions,
        "train_wall_s": walls,
        "total_wall_s": round(time.perf_counter() - started, 1),
        "table": lines,
        "versions": _versions(),
    }
    write_atomically(
        args.out / "summary.json", lambda tmp: tmp.write_text(json.dumps(summary, indent=1))
    )
    print(f"wrote {args.out}/training.csv, evaluation.csv, summary.json, {png.name}")


def _versions() -> dict[str, str]:
    import sb3_contrib
    import stable_baselines3
    import torch

    mods: dict[str, Callable[[], str]] = {
        "sumoshield": lambda: sumoshield.__version__,
        "torch": lambda: str(torch.__version__),
        "stable_baselines3": lambda: stable_baselines3.__version__,
        "sb3_contrib": lambda: sb3_contrib.__version__,
        "gymnasium": lambda: gym.__version__,
        "python": platform.python_version,
    }
    return {k: f() for k, f in mods.items()}


if __name__ == "__main__":
    main()
