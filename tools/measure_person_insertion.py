"""How late after its ``depart`` does SUMO insert each person? In any SUMO configuration.

Why it matters: the composed shield drops the insertion phantoms of a walker of a
route file that SUMO must have inserted a decision period before the view it
decides on, and that the view does not hold (``docs/soundness.md``, assumption
15). That is sound only if SUMO inserts every person at its ``depart``, never
later (it does delay vehicles: an insertion backlog). This tool runs a
configuration with the harness's pedestrian model (striping) and prints, over the
explicit ``<person>``s of its route files, the largest and least delay from
``depart`` to the person's first step in the simulation, and those never inserted.

    uv run python tools/measure_person_insertion.py CFG.sumocfg [--end S]
"""

from __future__ import annotations

import argparse
import xml.etree.ElementTree as ET
from pathlib import Path

from sumoshield.sim.sumocfg import read_sumocfg


def departures(cfg: Path) -> dict[str, float]:
    """Per explicit ``<person>`` of the configuration's route files (as SUMO finds
    them: :func:`~sumoshield.sim.sumocfg.read_sumocfg`), its ``depart``."""
    out: dict[str, float] = {}
    for path in read_sumocfg(cfg).demand:
        for el in ET.parse(path).getroot().iter("person"):
            out[str(el.get("id"))] = float(el.get("depart", "0"))
    return out


def first_steps(cfg: Path, end_s: float) -> dict[str, float]:
    """Per person, the simulation time of the first step it is in."""
    import libsumo as ls

    ls.start(["sumo", "-c", str(cfg), "--no-step-log", "--no-warnings",
              "--pedestrian.model", "striping"])  # fmt: skip
    first: dict[str, float] = {}
    try:
        while ls.simulation.getTime() < end_s and ls.simulation.getMinExpectedNumber() > 0:
            ls.simulationStep()
            t = ls.simulation.getTime()
            for p in ls.person.getIDList():
                first.setdefault(p, t)
    finally:
        ls.close()
    return first


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config", type=Path)
    parser.add_argument("--end", type=float, default=3600.0, help="simulated seconds")
    args = parser.parse_args()
    departs = departures(args.config)
    first = first_steps(args.config, args.end)
    late = sorted((first[p] - d, p) for p, d in departs.items() if p in first)
    never = sorted(p for p, d in departs.items() if p not in first and d < args.end - 5.0)
    if not late:
        print(f"{args.config}: no explicit person was inserted")
        return
    print(
        f"{args.config}: {len(late)} persons inserted; from depart to first step: "
        f"largest {late[-1][0]:.2f} s ({late[-1][1]}), least {late[0][0]:.2f} s; "
        f"never inserted (depart more than 5 s before the end): {len(never)} {never[:5]}"
    )


if __name__ == "__main__":
    main()
