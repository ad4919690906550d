"""Walkers walk a sidewalk either way: "walked past" looks ahead in their direction.

Route-following takes a walker on an edge of its route after the first as past
every crossing for good when the rest of its route keeps clear of every conflict
region. The rest of the route on that edge was taken to lie towards the edge's
end; a walker walking against the edge (SUMO's walks take an edge whichever way
leads on) was then "past" while it walked towards the junction at the edge's
start. On a generated grid with random walkers the ego entered a crossing's zone
that such a walker reached 0.5 s later (5 empty sets, one run).
"""

from __future__ import annotations

import pytest

from sumoshield.abstraction.binding import ShieldCache
from sumoshield.runtime.loop import RunConfig
from sumoshield.runtime.loop import bind as bind_run
from sumoshield.sim.geometry import conflict_geometry, nearest_crossing_distance
from sumoshield.sim.scenario import RoadUserKind, Scenario, load_scenario
from sumoshield.sim.session import OthersMode, SumoSession
from tests.sim.generated import WALKING_GRID, grid_scenario, netgenerate, write_walkers

WALKS = {
    "against": ["C1C2", "B1C1", "A1B1"],  # B1C1 walked from C1 towards B1: against it
    "along": ["A0A1", "A1B1", "B1C1"],  # A1B1 walked from A1 towards B1: along it
}
"""Three-edge walks through B1, where the ego crosses (B0B1 to B1B2)."""


@pytest.fixture(scope="module")
def scenario(tmp_path_factory: pytest.TempPathFactory) -> Scenario:
    """Six walkers of each walk, one pair every 4 s (in departure order), on a
    priority grid with sidewalks and crossings; the ego crosses B1 northwards."""
    root = tmp_path_factory.mktemp("walk_direction")
    netgenerate(root / "g.net.xml", *WALKING_GRID)
    walkers = [(f"{name}{k}", 1.0 + 4.0 * k, 100, walk)
               for k in range(6) for name, walk in WALKS.items()]  # fmt: skip
    write_walkers(root / "w.rou.xml", walkers, walker_type=False)
    text = grid_scenario("g.net.xml", 300.0, 1.0, 'demand = ["w.rou.xml"]\n')
    (root / "s.toml").write_text(text)
    return load_scenario(root / "s.toml")


def test_the_direction_of_each_edge_of_a_walk(scenario: Scenario) -> None:
    """Against B1C1 and A1B1 in the first walk, along A1B1 and B1C1 in the second."""
    geometry = conflict_geometry(scenario)
    directions = {(f, e): d for f, e, d, _, _ in geometry.walk_clearance}
    by_walk = {f.route: f.id for f in scenario.flows if f.kind is RoadUserKind.PERSON}
    against, along = by_walk[tuple(WALKS["against"])], by_walk[tuple(WALKS["along"])]
    assert directions[(against, "B1C1")] == -1 and directions[(against, "A1B1")] == -1
    assert directions[(along, "A1B1")] == 1 and directions[(along, "B1C1")] == 1


def test_a_walker_taken_as_past_never_comes_near_a_region_again(scenario: Scenario) -> None:
    """In SUMO, with the ego waiting before B1: every walker, once the shield takes
    it as walked past, stays off every conflict region for the rest of the run;
    and walkers of both walks are taken as past somewhere (after B1)."""
    bound = bind_run(RunConfig(scenario, others=OthersMode.SUMO), ShieldCache(), quiet=True)
    assert bound is not None
    game = next(k for k in bound.kinds if k.kind is RoadUserKind.PERSON).game
    crossings = bound.geometry.crossings
    past_since: dict[str, float] = {}
    came_back: list[tuple[str, float, float]] = []
    with SumoSession(scenario, OthersMode.SUMO, geometry=bound.geometry) as sim:
        while sim.time_s < scenario.duration_s:
            sim.set_ego_speed_profile(-4.5)
            snap = sim.observe()
            for u in () if snap is None else snap.others:
                if u.kind is not RoadUserKind.PERSON:
                    continue
                q = nearest_crossing_distance(crossings, u.length_m, u.x_m, u.y_m)
                if u.id in past_since and q <= 0.0:
                    came_back.append((u.id, past_since[u.id], sim.time_s))
                if u.id not in past_since and game.walked_past(u):
                    past_since[u.id] = sim.time_s
            for _ in range(scenario.steps_per_decision):
                sim.step()
    assert came_back == [], came_back
    assert any(p.startswith("against") for p in past_since), sorted(past_since)
    assert any(p.startswith("along") for p in past_since), sorted(past_since)
