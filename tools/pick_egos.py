"""Pick ego vehicles from a SUMO configuration's demand: every n-th that crosses a junction.

A vehicle whose route has two edges or more passes at least one junction; of those
departing within ``--window`` seconds after the configuration's begin, sorted by
departure, every ``--every``-th is printed with its departure and route (trips are
routed first, as ``sumoshield run`` routes them)::

    uv run python tools/pick_egos.py resco/cologne1/cologne1.sumocfg --every 25 --count 10
    uv run sumoshield run resco/cologne1/cologne1.sumocfg --ego-id <one of them>
"""

from __future__ import annotations

import argparse
import xml.etree.ElementTree as ET
from pathlib import Path

from sumoshield.sim.sumocfg import read_sumocfg
from sumoshield.sim.trips import routed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config", type=Path)
    parser.add_argument("--every", type=int, default=25)
    parser.add_argument("--count", type=int, default=10)
    parser.add_argument("--window", type=float, default=1800.0)
    args = parser.parse_args()
    cfg = read_sumocfg(args.config)
    found: list[tuple[float, str, str]] = []
    for file in cfg.demand:
        for el in ET.parse(routed(file, cfg.network)).getroot():
            route = el.find("route")
            if el.tag != "vehicle" or route is None:
                continue
            depart = float(el.get("depart", "nan"))
            edges = route.get("edges", "").split()
            if len(edges) >= 2 and cfg.begin_s <= depart < cfg.begin_s + args.window:
                found.append((depart, el.get("id", ""), " ".join(edges)))
    found.sort()
    for depart, vid, edges in found[:: args.every][: args.count]:
        print(f"{vid}\t{depart:g}\t{edges}")


if __name__ == "__main__":
    main()
