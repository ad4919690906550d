"""A scenario's generated demand does not depend on its duration (issue 22, item 6)."""

from __future__ import annotations

import dataclasses
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from sumoshield.sim.backend import sumo_binary
from sumoshield.sim.geometry import conflict_geometry
from sumoshield.sim.routes import departures, routes_xml, write_routes
from sumoshield.sim.scenario import Scenario, load_scenario
from sumoshield.sim.session import sumo_options

DURATIONS_S = (60.0, 120.0, 180.0)


def _with_duration(scenario: Scenario, duration_s: float) -> Scenario:
    return dataclasses.replace(scenario, duration_s=duration_s)


def _departs(xml: str) -> list[tuple[str, str, float]]:
    """Every road user of a route file: ``(tag, id, depart)`` in file order."""
    root = ET.fromstring(xml)
    return [
        (e.tag, e.get("id", ""), float(e.get("depart", "nan")))
        for e in root
        if e.tag in ("vehicle", "person")
    ]


@pytest.mark.parametrize("name", ["intersection", "crosswalk", "junction"])
@pytest.mark.parametrize("seed", range(10))
def test_a_shorter_run_departs_a_prefix_of_a_longer_one(name: str, seed: int) -> None:
    base = load_scenario(name).with_overrides(seed=seed)
    files = {d: _departs(routes_xml(_with_duration(base, d))) for d in DURATIONS_S}
    longest = files[DURATIONS_S[-1]]
    assert len({fid for _, fid, _ in departures(_with_duration(base, 180.0))}) >= 1
    for d in DURATIONS_S:
        end = base.begin_s + d
        assert all(t < end for _, _, t in files[d])
        # The same road users at the same times, in the same order, up to its end.
        assert files[d] == [u for u in longest if u[2] < end], (name, seed, d)
    assert len(files[60.0]) < len(longest)  # the cut is real: the long run departs more


def _sumo_departures(scenario: Scenario, tmp: Path) -> dict[str, float]:
    ego_lane = int(conflict_geometry(scenario).ego_path.lane_ids[0].rsplit("_", 1)[1])
    routes = write_routes(scenario, tmp / f"routes-{scenario.duration_s:g}.rou.xml", ego_lane)
    trips = tmp / f"trips-{scenario.duration_s:g}.xml"
    proc = subprocess.run(
        [str(sumo_binary("sumo")), *sumo_options(scenario, routes),
         "--tripinfo-output", str(trips), "--tripinfo-output.write-unfinished", "true"],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    root = ET.parse(trips).getroot()
    found = {e.get("id", ""): float(e.get("depart", "-1")) for e in root}
    return {uid: t for uid, t in found.items() if t >= 0}


@pytest.mark.parametrize(("name", "seed"), [("crosswalk", 2), ("intersection", 3)])
def test_sumo_departs_the_same_road_users_while_both_runs_last(
    name: str, seed: int, tmp_path: Path
) -> None:
    """SUMO itself (SUMO drives the ego here): the issue's crosswalk seed 2 at 62 s and 180 s."""
    base = load_scenario(name).with_overrides(seed=seed)
    short = _sumo_departures(_with_duration(base, 62.0), tmp_path)
    long = _sumo_departures(_with_duration(base, 180.0), tmp_path)
    assert len(short) >= 3
    end = max(short.values())
    assert short == {u: t for u, t in long.items() if t <= end}
