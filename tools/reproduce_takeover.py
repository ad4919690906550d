"""The paper's CARLA takeover figure in SUMO: how far away the shield takes over.

Usage::

    uv run python tools/reproduce_takeover.py [--seeds 50] [--delays 0,1,2,3]
        [--scenarios crosswalk,intersection] [--info-model ego-exact]
        [--workers 2] [--out runs/takeover]

For every scenario, delay and seed, one shielded run (the injected delay equal
to the shield's bound); at the first decision step where the shield overrides
the reckless agent, the distance from the ego (SUMO's reference point, its
front) to the nearest *conflicting* road user (a pedestrian; a vehicle whose
path crosses the ego's), at their true positions, and the ego's speed. Prints,
per delay, the runs, the runs with an intervention and with a conflicting road
user in the network at that moment, the median, quartiles and mean (with a
bootstrap 95 % interval) of that distance, the decision step and the ego's own
distance to its conflict zone at that moment, next to the paper's figures: the
first takeover in CARLA's pedestrian scenario at 17.7 m (delay 0), 22.5 m
(delays 1-2) and 27.1 m (delay 3) (``../shared/spec/paper-games.md``); for the
intersection, the same measure in the reference's CARLA car-car runs
(``reference/carla-runs/crossing_d*.csv``: 14.3, 18.4, 22.4, 22.4 m). Draws the
distribution per delay (``OUT/takeover.png`` and ``.svg``) and writes the
per-run table (``OUT/takeover.csv``).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sumoshield.runtime.loop import NullSink
from sumoshield.sweep.lifeline import spawn_pool

PAPER_M: dict[str, dict[int, float]] = {
    # The paper's CARLA pedestrian scenario (first takeover, distance to the pedestrian).
    "crosswalk": {0: 17.7, 1: 22.5, 2: 22.5, 3: 27.1},
    # The reference's CARLA car-car runs, same measure (not in the paper's text).
    "intersection": {0: 14.3, 1: 18.4, 2: 22.4, 3: 22.4},
}


@dataclass(frozen=True, slots=True)
class Takeover:
    """The first intervention of one run (None fields: no intervention, or nobody near)."""

    scenario: str
    delay: int
    seed: int
    step: int | None
    distance_m: float | None
    speed_mps: float | None
    ego_to_zone_m: float | None
    interventions: int
    collisions: int


class FirstTakeover(NullSink):
    """A run sink that keeps only the first step where the shield overrode the agent
    (a :class:`NullSink` otherwise, so that it follows the sink protocol as it changes)."""

    def __init__(self, conflicting: Any) -> None:
        self.conflicting = conflicting
        self.step: int | None = None
        self.distance_m: float | None = None
        self.speed_mps: float | None = None
        self.ego_to_zone_m: float | None = None

    def record(self, step: Any) -> None:
        if self.step is not None or step.verdict is None or not step.verdict.intervened:
            return
        ego = step.snapshot.ego
        self.step = step.step
        self.speed_mps = ego.speed_mps
        self.ego_to_zone_m = ego.dist_to_zone_m
        near = [
            math.hypot(u.x_m - ego.x_m, u.y_m - ego.y_m)
            for u in step.snapshot.others
            if self.conflicting(u)
        ]
        self.distance_m = min(near) if near else None


def one_run(job: tuple[str, int, int, str]) -> Takeover:
    """One shielded run of ``(scenario, delay, seed, info model)``; its first takeover."""
    from sumoshield.games.solve import InfoModel
    from sumoshield.record.scene import geometry_of
    from sumoshield.runtime.loop import RunConfig, run
    from sumoshield.sim.scenario import RoadUserKind, load_scenario

    name, delay, seed, info = job
    scenario = load_scenario(name).with_overrides(delay=delay, seed=seed)
    geometry = geometry_of(scenario)

    def conflicting(user: Any) -> bool:
        return bool(user.kind is RoadUserKind.PERSON or geometry.vehicle_conflict(user.stream_id))

    sink = FirstTakeover(conflicting)
    result = run(RunConfig(scenario, info_model=InfoModel(info)), sink, quiet=True)
    return Takeover(
        name,
        delay,
        seed,
        sink.step,
        sink.distance_m,
        sink.speed_mps,
        sink.ego_to_zone_m,
        result.interventions,
        result.collisions,
    )


def bootstrap_mean(x: np.ndarray, resamples: int = 2000) -> tuple[float, float]:
    if len(x) < 2:
        return math.nan, math.nan
    rng = np.random.default_rng(0)
    means = x[rng.integers(0, len(x), size=(resamples, len(x)))].mean(axis=1)
    lo, hi = np.percentile(means, [2.5, 97.5])
    return float(lo), float(hi)


def draw(rows: list[Takeover], scenarios: list[str], delays: list[int], out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(scenarios), figsize=(5.2 * len(scenarios), 4.4), squeeze=False)
    for ax, name in zip(axes[0], scenarios, strict=True):
        data = [
            [
                r.distance_m
                for r in rows
                if r.scenario == name and r.delay == d and r.distance_m is not None
            ]
            for d in delays
        ]
        ax.boxplot(data, positions=delays, widths=0.5, showfliers=False)
        rng = np.random.default_rng(1)
        for d, values in zip(delays, data, strict=True):
            jitter = rng.uniform(-0.12, 0.12, len(values))
            ax.scatter(np.full(len(values), d) + jitter, values, s=9, alpha=0.45, color="tab:blue")
        paper = PAPER_M.get(name, {})
        xs = [d for d in delays if d in paper]
        label = "paper (CARLA)" if name == "crosswalk" else "reference CARLA runs"
        ax.plot(xs, [paper[d] for d in xs], "D--", color="tab:red", label=label)
        ax.set_title(f"{name}: first takeover")
        ax.set_xlabel("observation delay [decision steps]")
        ax.set_ylabel("ego to nearest conflicting road user [m]")
        ax.set_xticks(delays)
        ax.set_ylim(bottom=0)
        ax.grid(alpha=0.3)
        ax.legend(loc="upper left", fontsize="small")
    fig.suptitle("Distance at the first shield intervention (SUMO, one dot per seed)")
    fig.tight_layout()
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / "takeover.png", out / "takeover.svg"]
    for path in paths:
        fig.savefig(path, dpi=110)
    plt.close(fig)
    return paths


def main(argv: list[str] | None = None) -> int:
    """Run the runs, print the table, draw the figure."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=50)
    parser.add_argument("--delays", default="0,1,2,3")
    parser.add_argument("--scenarios", default="crosswalk,intersection")
    parser.add_argument("--info-model", default="ego-exact", choices=["ego-exact", "full-state"])
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--out", type=Path, default=Path("runs/takeover"))
    args = parser.parse_args(argv)
    delays = [int(d) for d in args.delays.split(",")]
    scenarios = args.scenarios.split(",")

    from sumoshield.abstraction.binding import ShieldCache, shield_spec_for
    from sumoshield.games.solve import InfoModel
    from sumoshield.sim.scenario import load_scenario

    start = time.perf_counter()
    if InfoModel(args.info_model) is InfoModel.FULL_STATE:
        # The solved tables first, in this process (workers then only read the cache);
        # the composed ego-exact shield has nothing to synthesise.
        cache = ShieldCache()
        for name in scenarios:
            sc = load_scenario(name)
            spec = cache.spec(shield_spec_for(sc, InfoModel.FULL_STATE, None))
            cache.shield(spec, InfoModel.FULL_STATE, max(delays))
        cache.drop_shields()
    jobs = [
        (n, d, s, args.info_model) for n in scenarios for d in delays for s in range(args.seeds)
    ]
    with spawn_pool(args.workers) as pool:
        rows = list(pool.map(one_run, jobs, chunksize=8))
    wall = time.perf_counter() - start

    print(
        f"First takeover: {len(jobs)} shielded runs ({args.info_model}, seeds 0..{args.seeds - 1}, "
        f"SUMO's traffic at the scenarios' own densities) in {wall:.0f} s"
    )
    for name in scenarios:
        ref = "paper" if name == "crosswalk" else "CARLA ref"
        print(f"\n{name}: distance [m] from the ego to the nearest conflicting road user")
        print(
            f"  delay  runs  intervened  measured  median  [q1, q3]        mean [95% CI]"
            f"          speed m/s  step  ego to zone m  collisions  {ref}"
        )
        for d in delays:
            mine = [r for r in rows if r.scenario == name and r.delay == d]
            took = [r for r in mine if r.step is not None]
            dist = np.array([r.distance_m for r in took if r.distance_m is not None], dtype=float)
            speed = np.array([r.speed_mps for r in took if r.speed_mps is not None], dtype=float)
            paper = PAPER_M.get(name, {}).get(d)
            if len(dist):
                q1, med, q3 = np.percentile(dist, [25, 50, 75])
                lo, hi = bootstrap_mean(dist)
                stats = (
                    f"{med:6.1f}  [{q1:5.1f}, {q3:5.1f}]  {dist.mean():5.1f} [{lo:5.1f}, {hi:5.1f}]"
                )
                v = f"{speed.mean():9.1f}"
            else:
                stats, v = f"{'-':>6}  {'':14}  {'-':>5}{'':14}", f"{'-':>9}"
            steps = sorted({r.step for r in took if r.step is not None})
            zone = np.array([r.ego_to_zone_m for r in took if r.ego_to_zone_m is not None])
            where = (
                f"{steps[0]:4d}" if len(steps) == 1 else f"{steps[0]}-{steps[-1]}" if steps else "-"
            )
            to_zone = f"{zone.mean():13.1f}" if len(zone) else f"{'-':>13}"
            print(
                f"  {d:5d}  {len(mine):4d}  {len(took):10d}  {len(dist):8d}  {stats}  {v}"
                f"  {where:>4}  {to_zone}  {sum(r.collisions > 0 for r in mine):10d}  "
                + ("-" if paper is None else f"{paper:.1f}")
            )
    args.out.mkdir(parents=True, exist_ok=True)
    import csv

    with (args.out / "takeover.csv").open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(Takeover.__slots__)
        for r in rows:
            w.writerow([getattr(r, k) for k in Takeover.__slots__])
    paths = draw(rows, scenarios, delays, args.out)
    print(f"\nper-run table {args.out / 'takeover.csv'}; figure " + ", ".join(map(str, paths)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
