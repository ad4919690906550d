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
been red, the walker's waiting time, and whether SUMO had reported it *jammed*
before (its warning "Person '...' is jammed on edge ...", read from SUMO's log).
SUMO's striping model lets a walker that has stood still for
``--pedestrian.striping.jamtime`` (300 s), ``.jamtime.crossing`` on a crossing
(10 s) or ``.jamtime.narrow`` on a one-stripe lane (1 s) squeeze on at a quarter of
its speed, ignoring the walkers in front of it and a red light alike, until it can
walk freely again; the shield's ``pedestrian_signals = "obeyed"`` assumption
(docs/soundness.md, assumption 20) rests on every entry at red being such a one.
"""

from __future__ import annotations

import argparse
import collections
import os
import re
import tempfile
from pathlib import Path

CROSSING_LANE = re.compile(r"^:.*_c\d+_\d+$")
JAMMED = re.compile(r"Person '(.+)' is jammed on edge '.*', time=([0-9.]+)\.")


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


def jam_times(log: Path) -> dict[str, list[float]]:
    """Per walker, when SUMO reported it jammed (from a SUMO log file)."""
    out: dict[str, list[float]] = {}
    for m in JAMMED.finditer(log.read_text(errors="replace")):
        out.setdefault(m.group(1), []).append(float(m.group(2)))
    return out


def measure(cfg: Path, end_s: float, seed: int) -> tuple[collections.Counter[str], list[str], int]:
    """Entries onto signalised crossings by state, a line for each entry at red, and
    how many of those were by a walker SUMO had not reported jammed before."""
    import libsumo as ls

    log = Path(tempfile.mkstemp(suffix=".log")[1])
    # SUMO's warnings go to the log (read below), not to this tool's output.
    stderr = os.dup(2)
    os.dup2(os.open(os.devnull, os.O_WRONLY), 2)
    ls.start(["sumo", "-c", str(cfg), "--no-step-log", "--seed", str(seed), "--log", str(log)])
    pending: list[tuple[float, str, str]] = []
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
                    pending.append(
                        (
                            t,
                            p,
                            f"{t:8.1f} s  {p}  from {prev}  onto {lane} at "
                            f"{ls.person.getLanePosition(p):.2f} m, red for {t - since:.1f} s, "
                            f"waited {ls.person.getWaitingTime(p):.1f} s",
                        )
                    )
    finally:
        ls.close()
        os.dup2(stderr, 2)
    jams = jam_times(log)
    log.unlink()
    red, unjammed = [], 0
    for t, p, line in pending:
        before = [j for j in jams.get(p, []) if j <= t]
        unjammed += not before
        red.append(line + (f", jammed since {before[-1]:.1f} s" if before else ", NOT JAMMED"))
    return counts, red, unjammed


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config", type=Path)
    parser.add_argument("--end", type=float, default=3600.0, help="stop at this time (s)")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    args = parser.parse_args(argv)
    for seed in args.seeds:
        counts, red, unjammed = measure(args.config, args.end, seed)
        total = sum(counts.values())
        at_red = sum(n for s, n in counts.items() if set(s) & set("rR"))
        print(
            f"seed {seed}: {total} entries onto signalised crossings, {at_red} at red, "
            f"{unjammed} of them by a walker SUMO had not reported jammed"
        )
        print("  by state: " + ", ".join(f"{s} {n}" for s, n in counts.most_common()))
        for line in red:
            print("  " + line)


if __name__ == "__main__":
    main()
