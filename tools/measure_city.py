"""The shielded ego against SUMO's driver in a city's own traffic: arrivals, travel
time, collisions and empty allowed sets, per way of driving.

For a SUMO configuration, egos picked as ``tools/pick_egos.py`` picks them (or
given with ``--egos``), each run from its departure to ``--after`` seconds later,
in SUMO's traffic (every vehicle of the demand kept), for every seed and each
way of driving: shielded under ``right_of_way = "priority"`` at each delay,
shielded with no right-of-way assumption at delay 0, SUMO's own driver
(``--ego sumo``) and the reckless ego unshielded. One JSON row per run goes to
``--out``; the table printed at the end compares each with SUMO's driver in the
same traffic (travel: the mean, over the runs in which both arrived, of the
ratio of travel times)::

    uv run python tools/fetch_resco.py --out resco
    uv run python tools/measure_city.py resco/cologne1/cologne1.sumocfg --every 5 --count 10
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from pick_egos import pick

from sumoshield.errors import ConfigError
from sumoshield.runtime.loop import EgoDriver, RunConfig, run
from sumoshield.sim.scenario import RightOfWay, load_scenario
from sumoshield.sim.sumocfg import _depart_of, read_sumocfg, scenario_file


def ways(delays: list[int]) -> Iterator[tuple[str, dict[str, Any], dict[str, Any]]]:
    """``(tag, scenario overrides, RunConfig options)`` of each way of driving."""
    for d in delays:
        yield f"priority d{d}", {"delay": d, "right_of_way": RightOfWay.PRIORITY}, {}
    yield "no assumption d0", {"delay": 0, "right_of_way": RightOfWay.NONE}, {}
    yield "SUMO's driver", {}, {"shielded": False, "ego_driver": EgoDriver.SUMO}
    yield "reckless", {}, {"shielded": False}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config", type=Path)
    parser.add_argument("--egos", nargs="*", help="vehicle ids (default: picked)")
    parser.add_argument("--every", type=int, default=5)
    parser.add_argument("--count", type=int, default=10)
    parser.add_argument("--max-edges", type=int, default=4)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    parser.add_argument("--delays", type=int, nargs="+", default=[0, 1, 2, 3])
    parser.add_argument("--after", type=float, default=300.0, help="seconds after departure")
    parser.add_argument("--out", type=Path, help="JSON rows, one per run")
    args = parser.parse_args()
    cfg = read_sumocfg(args.config)
    egos = args.egos or [
        vid for _, vid, _ in pick(args.config, args.every, args.count, max_edges=args.max_edges)
    ]
    rows: list[dict[str, Any]] = []
    out = args.out.open("w", encoding="utf-8") if args.out else None
    for ego in egos:
        try:
            base = load_scenario(scenario_file(args.config, ego))
        except ConfigError as err:
            print(f"{ego}: refused: {err}", file=sys.stderr)
            rows.append({"ego": ego, "way": "every way", "refused": str(err)})
            continue
        base = dataclasses.replace(
            base, duration_s=_depart_of(cfg, ego) - base.begin_s + args.after
        )
        for seed in args.seeds:
            for tag, over, options in ways(args.delays):
                sc = base.with_overrides(seed=seed, **over)
                try:
                    r = run(RunConfig(sc, **options), quiet=True)
                except ConfigError as err:
                    print(f"{ego} {tag}: refused: {err}", file=sys.stderr)
                    rows.append({"ego": ego, "way": tag, "seed": seed, "refused": str(err)})
                    continue
                row = {"ego": ego, "way": tag, "seed": seed, **dataclasses.asdict(r)}
                rows.append(row)
                if out is not None:
                    out.write(json.dumps(row, default=str) + "\n")
                    out.flush()
                print(f"{ego} seed {seed} {tag}: arrived {r.arrived} "
                      f"travel {r.ego_travel_time_s} collisions {r.collisions} "
                      f"empty {r.empty_allowed_steps}", file=sys.stderr)  # fmt: skip
    table(rows)


def load(path: Path) -> list[dict[str, Any]]:
    """Rows written by ``--out`` (refusals are not written: re-run for them)."""
    return [json.loads(line) for line in path.read_text(encoding="utf-8").splitlines()]


def table(rows: list[dict[str, Any]]) -> None:
    """Print the comparison table of the rows."""
    ran = [r for r in rows if "refused" not in r]
    sumo = {(r["ego"], r["seed"]): r for r in ran if r["way"] == "SUMO's driver"}
    refused = sorted({r["ego"] for r in rows if "refused" in r})
    print(f"{len({r['ego'] for r in rows})} egos; refused (some way of driving): {refused}")
    for why in sorted({r["refused"] for r in rows if "refused" in r}):
        print(f"  refused: {why}")
    print(
        "| ego | runs | refused | arrived | runs with a collision | empty sets | travel vs SUMO |"
    )
    print("|---|---|---|---|---|---|---|")
    for way in dict.fromkeys(r["way"] for r in rows if "way" in r):
        mine = [r for r in ran if r["way"] == way]
        no = sum(1 for r in rows if r.get("way") == way and "refused" in r)
        if not mine:
            print(f"| {way} | 0 | {no} | - | - | - | - |")
            continue
        arrived = [r for r in mine if r["arrived"]]
        ratios = [
            r["ego_travel_time_s"] / base["ego_travel_time_s"]
            for r in arrived
            if (base := sumo.get((r["ego"], r["seed"]))) and base["arrived"]
        ]
        travel = f"{sum(ratios) / len(ratios):.2f}x over {len(ratios)}" if ratios else "-"
        collided = sum(1 for r in mine if r["collisions"])
        empty = sum(r["empty_allowed_steps"] for r in mine) if mine[0]["shielded"] else "-"
        print(f"| {way} | {len(mine)} | {no} | {len(arrived)} | {collided} | {empty} | {travel} |")


if __name__ == "__main__":
    main()
