"""The ego departs clear of the crossing its first lane starts at.

SUMO inserts a vehicle with its back at its first lane's start. Where that lane
starts at a junction with a pedestrian crossing, the crossing's zone (its margins)
reaches past the lane's start, so the ego departed inside it, and an ego departing
at a standstill had no safe commitment at its first decisions (counted empty sets:
2 to 3 in most runs on generated grids with walkers). The harness now inserts it
just past every such zone (:meth:`ConflictGeometry.clear_departure_m`).
"""

from __future__ import annotations

import pytest

from sumoshield.abstraction.binding import ShieldCache
from sumoshield.runtime.loop import RunConfig, run
from sumoshield.sim.geometry import POSITION_EPS_M, ConflictGeometry, conflict_geometry
from sumoshield.sim.scenario import Scenario, load_scenario
from sumoshield.sim.session import SumoSession
from tests.sim.generated import WALKING_GRID, grid_scenario, netgenerate, write_walkers

WALKS = [["B0B1", "B1B2"], ["B2B1", "B1B0"], ["C1B1", "B1B0"], ["B0B1", "B1C1"]]
"""Walks through B1, over its crossings."""


@pytest.fixture(scope="module")
def scenario(tmp_path_factory: pytest.TempPathFactory) -> Scenario:
    """The ego departs at a standstill on B1C1, which starts at B1's east crossing,
    among 40 walkers through B1."""
    root = tmp_path_factory.mktemp("departure")
    netgenerate(root / "g.net.xml", *WALKING_GRID)
    walkers = [(f"w{k}", 1.0 + 2.0 * k, (70.0, 125.0)[k % 2], WALKS[k % len(WALKS)])
               for k in range(40)]  # fmt: skip
    write_walkers(root / "w.rou.xml", walkers)
    text = grid_scenario("g.net.xml", 60.0, 20.0, 'demand = ["w.rou.xml"]\n', ("B1C1", "C1C2"))
    (root / "s.toml").write_text(text.replace("depart_speed_mps = 10.0", "depart_speed_mps = 0.0"))
    return load_scenario(root / "s.toml")


def _overlaps(geometry: ConflictGeometry, front_m: float, length_m: float) -> list[str]:
    """The crossings whose zone the ego's body overlaps with its front at ``front_m``."""
    return [
        c.crossing_lane_id
        for c in geometry.crossings
        for z in c.ego_zones
        if z.entry_m <= front_m and z.exit_m >= front_m - length_m
    ]


def test_sumos_default_departure_is_in_a_crossing_zone_and_the_harness_clears_it(
    scenario: Scenario,
) -> None:
    """With SUMO's default the ego's body is in B1's east crossing's zone; with the
    harness's position in none, and SUMO inserts it there."""
    geometry = conflict_geometry(scenario)
    length = scenario.ego.length_m
    assert _overlaps(geometry, length + POSITION_EPS_M, length) == [":B1_c1_0"]
    front = geometry.clear_departure_m(length)
    assert front is not None and front <= geometry.ego_path.lengths_m[0]
    assert _overlaps(geometry, front, length) == []
    with SumoSession(scenario, geometry=geometry) as sim:
        while not sim.ego_departed:
            sim.step()
        snap = sim.observe()
        assert snap is not None
        assert geometry.ego_zone.entry_m - snap.ego.dist_to_zone_m == pytest.approx(front, abs=0.01)


def test_a_standstill_departure_by_a_crossing_has_no_empty_set(
    scenario: Scenario, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Shielded runs at delay 2 (the first decisions know nothing yet): no empty set,
    no collision; with SUMO's default position the same runs have empty sets."""
    cache = ShieldCache()
    runs = [
        run(RunConfig(scenario.with_overrides(seed=s, delay=2)), quiet=True, cache=cache)
        for s in (0, 1)
    ]
    assert [(r.collisions, r.empty_allowed_steps) for r in runs] == [(0, 0)] * 2
    assert all(r.arrived for r in runs)
    monkeypatch.setattr(ConflictGeometry, "clear_departure_m", lambda self, length_m: None)
    before = [
        run(RunConfig(scenario.with_overrides(seed=s, delay=2)), quiet=True, cache=ShieldCache())
        for s in (0, 1)
    ]
    assert all(r.empty_allowed_steps > 0 for r in before), [r.empty_allowed_steps for r in before]
