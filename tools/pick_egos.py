"""Pick ego vehicles from a SUMO configuration's demand: every n-th that crosses a junction.

A vehicle or trip of the route files (not one of a ``<flow>``: ``run --ego-id``
takes those) whose route has two edges or more passes at least one junction; of those
departing within ``--window`` seconds after the configuration's begin whose route
the ego can drive without a lane change (the shielded ego keeps its lane) and has
at most ``--max-edges`` edges, sorted by departure, every ``--every``-th is printed
with its departure and route (trips are routed first, as ``sumoshield run`` routes
them)::

    uv run python tools/pick_egos.py resco/cologne1/cologne1.sumocfg --every 25 --count 10
    uv run sumoshield run resco/cologne1/cologne1.sumocfg --ego-id <one of them>
"""

from __future__ import annotations

import argparse
import xml.etree.ElementTree as ET
from pathlib import Path

from sumoshield.errors import ConfigError
from sumoshield.sim.geometry import _read_net, route_path
from sumoshield.sim.sumocfg import read_sumocfg
from sumoshield.sim.trips import routed


def pick(
    config: Path, every: int = 25, count: int = 10, window: float = 1800.0, max_edges: int = 4
) -> list[tuple[float, str, str]]:
    """``(departure, id, route)`` of the picked vehicles (see the module docstring)."""
    cfg = read_sumocfg(config)
    net = _read_net(cfg.network)
    # Only vehicles and trips of the route files are egos (`run --ego-id` takes them),
    # not the vehicles of a <flow> that routing spells out.
    named = {
        el.get("id")
        for file in cfg.demand
        for el in ET.parse(file).getroot()
        if el.tag in ("vehicle", "trip")
    }
    drivable: dict[tuple[str, ...], bool] = {}
    found: list[tuple[float, str, str]] = []
    for file in cfg.demand:
        for el in ET.parse(routed(file, cfg.network)).getroot():
            route = el.find("route")
            if el.tag != "vehicle" or route is None or el.get("id") not in named:
                continue
            depart = float(el.get("depart", "nan"))
            edges = route.get("edges", "").split()
            if not (2 <= len(edges) <= max_edges):
                continue
            if not cfg.begin_s <= depart < cfg.begin_s + window:
                continue
            key = tuple(edges)
            if key not in drivable:
                try:
                    route_path(net, key)
                    drivable[key] = True
                except ConfigError:
                    drivable[key] = False
            if drivable[key]:
                found.append((depart, el.get("id", ""), " ".join(edges)))
    found.sort()
    return found[::every][:count]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config", type=Path)
    parser.add_argument("--every", type=int, default=25)
    parser.add_argument("--count", type=int, default=10)
    parser.add_argument("--window", type=float, default=1800.0)
    parser.add_argument("--max-edges", type=int, default=4)
    args = parser.parse_args()
    picked = pick(args.config, args.every, args.count, args.window, args.max_edges)
    for depart, vid, edges in picked:
        print(f"{vid}\t{depart:g}\t{edges}")


if __name__ == "__main__":
    main()
