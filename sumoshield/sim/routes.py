"""Generate the SUMO route/person file of a scenario (seeded, deterministic).

Each flow is a Poisson process at its density (``per_h``), sampled with numpy from
its own stream of the scenario's seed (:func:`flow_rng`), and written as explicit
``<vehicle>`` / ``<person>`` elements sorted by departure time, so that a run depends
only on the scenario, and a shorter run departs a prefix of a longer one's road users.
A scenario's demand files (:mod:`sumoshield.sim.demand`) are merged in: their
vTypes (with the bound of each as its ``maxSpeed``) and routes first, their road
users (the ego picked from them removed) in departure order among the others.
"""

from __future__ import annotations

import zlib
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from sumoshield.sim.ids import EGO_ID, EGO_TYPE
from sumoshield.sim.scenario import RoadUserKind, Scenario


def flow_rng(seed: int, flow_id: str) -> np.random.Generator:
    """The random stream of one flow: the scenario's seed and the flow's id.

    Each flow draws from its own stream, so the departures of one flow do not
    depend on how many another drew before it reached the end of the run: a
    shorter run of the same scenario and seed departs a prefix of the road
    users of a longer one (the same ids at the same times).
    """
    return np.random.default_rng([seed, zlib.crc32(flow_id.encode("utf-8"))])


def departures(scenario: Scenario) -> list[tuple[float, str, int]]:
    """Departure times as ``(time_s, flow_id, n)``, sorted, within the duration.

    Independent of the duration but for where it cuts: each flow's times come
    from its own stream (:func:`flow_rng`), drawn in order until the end.
    """
    result: list[tuple[float, str, int]] = []
    for flow in scenario.flows:
        if flow.per_h <= 0 or flow.from_demand:
            continue
        rng = flow_rng(scenario.seed, flow.id)
        rate = flow.per_h / 3600.0
        t = max(flow.begin_s, scenario.begin_s)
        n = 0
        while True:
            t += float(rng.exponential(1.0 / rate))
            depart = round(t, 1)  # as written, so the end cuts what SUMO reads
            if depart >= scenario.end_s:
                break
            result.append((depart, flow.id, n))
            n += 1
    result.sort()
    return result


def _speed_factor(dev: float, low: float, top: float) -> str:
    if dev == 0.0:
        return "1"
    return f"normc(1,{dev},{low},{top})"


def routes_xml(scenario: Scenario, ego_lane: int = 0, ego_pos_m: float | None = None) -> str:
    """The route file's text; the ego departs on lane ``ego_lane`` of its first edge,
    with its front at ``ego_pos_m`` (None: SUMO's default, its back at the lane's start)."""
    ego = scenario.ego
    lines = ["<routes>"]
    lines.append(
        f'  <vType id="{EGO_TYPE}" vClass="passenger" length="{ego.length_m}" '
        f'width="{ego.width_m}" maxSpeed="{ego.max_speed_mps}" accel="{ego.accel_mps2}" '
        f'decel="{ego.decel_mps2}" emergencyDecel="{ego.emergency_decel_mps2}" '
        f'sigma="0" speedFactor="1" minGap="0.5"/>'
    )
    demand = scenario.demand
    if demand is not None:
        lines += [f"  {d}" for d in demand.definitions]
    for f in scenario.flows:
        if f.from_demand:
            continue
        sf = _speed_factor(f.speed_dev, f.speed_factor_min, f.speed_factor_max)
        if f.kind is RoadUserKind.VEHICLE:
            lines.append(
                f'  <vType id="{f.id}_type" vClass="passenger" length="{f.length_m}" '
                f'width="{f.width_m}" maxSpeed="{f.top_speed_mps}" '
                f'desiredMaxSpeed="{f.max_speed_mps}" accel="{f.accel_mps2}" '
                f'decel="{f.decel_mps2}" emergencyDecel="{f.emergency_decel_mps2}" '
                f'sigma="{f.sigma}" speedFactor="{sf}" jmIgnoreFoeProb="{f.ignore_foe_prob}" '
                f'jmIgnoreFoeSpeed="100" jmIgnoreJunctionFoeProb="{f.ignore_foe_prob}"/>'
            )
        else:
            lines.append(
                f'  <vType id="{f.id}_type" vClass="pedestrian" length="{f.length_m}" '
                f'width="{f.width_m}" maxSpeed="{f.top_speed_mps}" '
                f'desiredMaxSpeed="{f.max_speed_mps}" speedFactor="{sf}"/>'
            )
    pos = "" if ego_pos_m is None else f' departPos="{ego_pos_m}"'
    events: list[tuple[float, str]] = [
        (
            ego.depart_s,
            f'  <vehicle id="{EGO_ID}" type="{EGO_TYPE}" depart="{ego.depart_s}" '
            f'departSpeed="{ego.depart_speed_mps}" departLane="{ego_lane}"{pos}>'
            f"<route edges={quoteattr(' '.join(ego.route))}/></vehicle>",
        )
    ]
    flows = {f.id: f for f in scenario.flows}
    for t, fid, n in departures(scenario):
        f = flows[fid]
        edges = quoteattr(" ".join(f.route))
        pos = "" if f.depart_pos_m is None else f' departPos="{f.depart_pos_m}"'
        arr = "" if f.arrival_pos_m is None else f' arrivalPos="{f.arrival_pos_m}"'
        if f.kind is RoadUserKind.VEHICLE:
            events.append(
                (
                    t,
                    f'  <vehicle id="{fid}.{n}" type="{fid}_type" depart="{t}"{pos}{arr} '
                    f'departSpeed="max" departLane="random"><route edges={edges}/>'
                    "</vehicle>",
                )
            )
        else:
            events.append(
                (
                    t,
                    f'  <person id="{fid}.{n}" type="{fid}_type" depart="{t}"{pos}>'
                    f"<walk edges={edges}{arr}/></person>",
                )
            )
    if demand is not None:
        events += [(t, f"  {xml}") for t, xml in demand.timed]
    events.sort(key=lambda e: e[0])
    lines += [e[1] for e in events]
    lines.append("</routes>")
    return "\n".join(lines) + "\n"


def write_routes(
    scenario: Scenario, path: Path, ego_lane: int = 0, ego_pos_m: float | None = None
) -> Path:
    """Write the route file to ``path`` and return it."""
    path.write_text(routes_xml(scenario, ego_lane, ego_pos_m), encoding="utf-8")
    return path
