"""Arrival share and travel time of the shielded ego (and of the reckless one, unshielded).

For each scenario, density and delay, runs seeds in a process pool (spawn) and
prints: runs, arrival share (reached the end of its route without a collision),
mean travel time of arrivals, collisions, empty allowed sets. ``--unshielded``
adds the reckless ego alone (one row per density: it ignores observations);
``--sumo-driver`` adds SUMO's own driver (the baseline).

    uv run python tools/measure_permissiveness.py --scenario crosswalk --density 150 450 \\
        --delays 0 2 --seeds 100:120
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

from sumoshield.abstraction.binding import ShieldCache
from sumoshield.games.solve import InfoModel
from sumoshield.runtime.loop import EgoDriver, RunConfig, run
from sumoshield.sim.ids import EGO_ID
from sumoshield.sim.scenario import PedestrianAssumption, load_scenario
from sumoshield.sim.session import OthersMode
from sumoshield.sweep.lifeline import spawn_pool

_CACHE: ShieldCache | None = None
"""This worker's shield cache (loaded and checked shields are reused between its runs)."""


def one(
    job: tuple[
        str, float | None, int | None, int, str, str, str, str | None, float | None, str, bool
    ],
) -> dict[str, Any]:
    global _CACHE
    _CACHE = _CACHE or ShieldCache()
    name, density, delay, seed, mode, info, others, shield, pos, walkers, breaks = job
    sc = load_scenario(name)
    if pos is not None:
        sc = replace(sc, flows=tuple(replace(f, depart_pos_m=pos) for f in sc.flows))
    assumed = PedestrianAssumption(walkers) if walkers else None
    sc = sc.with_overrides(delay=delay or 0, seed=seed, pedestrians=assumed, density_per_h=density)
    r = run(
        RunConfig(
            sc,
            shielded=mode == "shield",
            info_model=InfoModel(info),
            others=OthersMode(others),
            shield_spec=None if shield is None else Path(shield).resolve(),
            ego_driver=EgoDriver.SUMO if mode == "sumo" else EgoDriver.RECKLESS,
            stress_breaks_assumptions=breaks,
        ),
        quiet=True,
        cache=_CACHE,
    )
    arrived = r.arrived
    return {
        "key": (name, density, mode, delay if mode == "shield" else None),
        "arrived": arrived,
        "time": r.ego_travel_time_s if arrived else None,
        "collided": r.collisions > 0,
        "empty": r.empty_allowed_steps,
        # In-lane collisions (SUMO's type "collision", not "junction"/"crossing"): the
        # ego ran into a vehicle ahead, or one behind ran into the ego.
        "rear": any(c[3] == "collision" and c[1] != EGO_ID for c in r.collision_records),
        "ego_rear": any(c[3] == "collision" and c[1] == EGO_ID for c in r.collision_records),
    }


def seeds(text: str) -> range:
    lo, _, hi = text.partition(":")
    return range(int(lo), int(hi)) if hi else range(int(lo))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", nargs="+", default=["intersection", "crosswalk"])
    parser.add_argument("--density", nargs="+", type=float, default=None)
    parser.add_argument("--delays", nargs="+", type=int, default=[0, 2])
    parser.add_argument("--seeds", type=seeds, default=range(20), help="N or LO:HI")
    parser.add_argument("--info-model", default="ego-exact")
    parser.add_argument("--others", default="sumo")
    parser.add_argument("--unshielded", action="store_true")
    parser.add_argument("--sumo-driver", action="store_true")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--shield", default=None, help="shield spec (default: the scenario's)")
    parser.add_argument(
        "--depart-pos",
        type=float,
        default=None,
        help="every flow's depart_pos_m (m on its first edge)",
    )
    parser.add_argument(
        "--pedestrians",
        default="",
        help="the pedestrian assumption of a derived (shield = auto) shield",
    )
    parser.add_argument(
        "--stress-breaks-assumptions",
        action="store_true",
        help="stress-mode pedestrians stop on crossings even under keep-walking",
    )
    parser.add_argument(
        "--total",
        default=None,
        help="also one row per ego and delay over all the scenarios given, under this name",
    )
    args = parser.parse_args()
    jobs = []
    pos = args.depart_pos
    extra = (args.pedestrians, args.stress_breaks_assumptions)
    for name in args.scenario:
        densities: list[float | None] = list(args.density or [None])  # None: the scenario's
        for density in densities:
            for seed in args.seeds:
                base = (name, density)
                if args.sumo_driver:
                    jobs.append(
                        (*base, None, seed, "sumo", args.info_model, args.others, None, pos, *extra)
                    )
                if args.unshielded:
                    jobs.append(
                        (
                            *base,
                            None,
                            seed,
                            "reckless",
                            args.info_model,
                            args.others,
                            None,
                            pos,
                            *extra,
                        )
                    )
                for k in args.delays:
                    jobs.append(
                        (
                            *base,
                            k,
                            seed,
                            "shield",
                            args.info_model,
                            args.others,
                            args.shield,
                            pos,
                            *extra,
                        )
                    )
    start = time.perf_counter()
    rows: dict[Any, list[dict[str, Any]]] = {}
    with spawn_pool(args.workers) as pool:
        for row in pool.map(one, jobs, chunksize=4):
            rows.setdefault(row["key"], []).append(row)
    print(
        f"{len(jobs)} runs in {time.perf_counter() - start:.0f} s; seeds "
        f"{args.seeds.start}..{args.seeds.stop - 1}, {args.info_model}, others {args.others}"
    )
    print(
        f"{'scenario':12s} {'density':>7s} {'ego':8s} {'delay':>5s} {'runs':>4s} "
        f"{'arrive':>6s} {'time_s':>6s} {'collide':>7s} {'empty':>5s} {'hit_ahd':>7s} "
        f"{'hit_bhd':>7s}"
    )
    if args.total:
        for key, rs in list(rows.items()):
            rows.setdefault((args.total, *key[1:]), []).extend(rs)
    for key in sorted(rows, key=lambda k: (k[0], k[1] or 0, k[2], -1 if k[3] is None else k[3])):
        rs = rows[key]
        times = [r["time"] for r in rs if r["time"] is not None]
        mean = f"{sum(times) / len(times):6.1f}" if times else "     -"
        name, density, mode, delay = key
        name = Path(name).stem if name.endswith(".toml") else name
        per_h = "own" if density is None else f"{density:.0f}"
        print(
            f"{name:12s} {per_h:>7s} {mode:8s} {'-' if delay is None else delay:>5} "
            f"{len(rs):4d} {sum(r['arrived'] for r in rs) / len(rs):6.0%} {mean} "
            f"{sum(r['collided'] for r in rs) / len(rs):7.0%} {sum(r['empty'] for r in rs):5d} "
            f"{sum(r['ego_rear'] for r in rs):7d} {sum(r['rear'] for r in rs):7d}"
        )


if __name__ == "__main__":
    main()
