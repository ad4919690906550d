"""Do SUMO's walkers step onto a signalised crossing at red? Count it, in any SUMO configuration.

Why it matters: a shield could hold a crossing's zone free while the walkers' signal
shows red (as it holds vehicle streams at red, docs/soundness.md assumption 11) only
if no walker ever steps onto a crossing at red. This tool runs a configuration in
libsumo and, at every step at which a walker moves onto a crossing lane that a
traffic light controls, records the light's state for it (the links whose target
is that crossing lane) and how long that state has lasted.

    uv run python tools/measure_pedestrian_red.py CFG.sumocfg [--end S] [--seeds 0 1]

Prints per seed the entries by state, and each entry at red: time, walker, the
lane it came from, the crossing, where on it it entered, how long the crossing had
been red, and the walker's waiting time.
"""

from __future__ import annotations

import argparse
import collections
import re
from pathlib import Path

CROSSING_LANE = re.compile(r"^:.*_c\d+_\d+$")


def crossing_links(ls: object) -> dict[str, set[tuple[str, int]]]:
    """Per crossing lane, the (light, link index) pairs whose target it is."""
    out: dict[str, set[tuple[str, int]]] = {}
    tl = ls.trafficlight  # type: ignore[attr-defined]
    for tls in tl.getIDList():
        for i, triples in enumerate(tl.getControlledLinks(tls)):
            for _frm, to, _via in triples:
                if CROSSING_LANE.match(to):
                    out.setdefault(to, set()).add((tls, i))
    return out


def measure(cfg: Path, end_s: float, seed: int) -> tuple[collections.Counter[str], list[str]]:
    """Entries onto signalised crossings by state, and a line for each entry at red."""
    import libsumo as ls

    ls.start(["sumo", "-c", str(cfg), "--no-step-log", "--no-warnings", "--seed", str(seed)])
    try:
        links = crossing_links(ls)
        lane_of: dict[str, str] = {}
        states: dict[str, str] = {}
        changed: dict[tuple[str, int], float] = {}
        counts: collections.Counter[str] = collections.Counter()
        red: list[str] = []
        while ls.simulation.getTime() < end_s and ls.simulation.getMinExpectedNumber() > 0:
            ls.simulationStep()
            t = ls.simulation.getTime()
            for tls in ls.trafficlight.getIDList():
                now = ls.trafficlight.getRedYellowGreenState(tls)
                before = states.get(tls)
                for i, (a, b) in enumerate(zip(before or now, now, strict=True)):
                    if a != b:
                        changed[(tls, i)] = t
                states[tls] = now
            for p in ls.person.getIDList():
                lane = ls.person.getLaneID(p)
                prev = lane_of.get(p)
                lane_of[p] = lane
                if lane == prev or lane not in links:
                    continue
                state = "".join(states[tls][i] for tls, i in sorted(links[lane]))
                counts[state] += 1
                if set(state) & set("rR"):
                    since = max(changed.get(k, 0.0) for k in links[lane])
                    red.append(
                        f"{t:8.1f} s  {p}  from {prev}  onto {lane} at "
                        f"{ls.person.getLanePosition(p):.2f} m, red for {t - since:.1f} s, "
                        f"waited {ls.person.getWaitingTime(p):.1f} s"
                    )
    finally:
        ls.close()
    return counts, red


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config", type=Path)
    parser.add_argument("--end", type=float, default=3600.0, help="stop at this time (s)")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    args = parser.parse_args(argv)
    for seed in args.seeds:
        counts, red = measure(args.config, args.end, seed)
        total = sum(counts.values())
        at_red = sum(n for s, n in counts.items() if set(s) & set("rR"))
        print(f"seed {seed}: {total} entries onto signalised crossings, {at_red} at red")
        print("  by state: " + ", ".join(f"{s} {n}" for s, n in counts.most_common()))
        for line in red:
            print("  " + line)


if __name__ == "__main__":
    main()
