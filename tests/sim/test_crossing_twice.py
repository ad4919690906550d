"""A route that passes a crossing twice (a U-turn): a zone per pass, not their hull.

Before, a crossing's zone on the ego's path was the hull of every stretch near it:
on a route out of a junction, round a U-turn and back through the same crossing,
the ego was "in the zone" on the whole road between. Every step there had an empty
allowed set, and the fail-safe, which drives the ego out of a zone it is in, drove
it through crossings and into a car queued ahead (measured on a generated grid with
random trips and walkers: 76 empty sets, 2 collisions in one shielded run).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from sumoshield.abstraction.binding import ShieldCache
from sumoshield.abstraction.occupancy import ego_zones
from sumoshield.runtime.loop import RunConfig, run
from sumoshield.sim.scenario import RoadUserKind, load_scenario
from tests.sim.generated import WALKING_GRID, grid_scenario, netgenerate

ROUTE = ("C1B1", "B1A1", "A1B1", "B1C1")
"""West over B1, a U-turn at A1, and back east over B1: B1's crossings twice each."""

WALKERS = """
[[flows]]
id = "{id}"
kind = "person"
route = {route}
persons_per_h = 200.0
depart_pos_m = 110.0
length_m = 0.21
width_m = 0.48
max_speed_mps = 1.39
speed_factor_max = 1.3
speed_factor_min = 0.7
speed_dev = 0.1
"""


@pytest.fixture(scope="module")
def u_turn(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("u_turn")
    netgenerate(root / "g.net.xml", *WALKING_GRID)
    text = grid_scenario("g.net.xml", 150.0, 20.0, route=ROUTE)
    # Walkers along both sides of B1's north-south road: over B1's west and east arms.
    for fid, route in [("southwards", ["B2B1", "B1B0"]), ("northwards", ["B0B1", "B1B2"])]:
        text += WALKERS.format(id=fid, route=repr(route).replace("'", '"'))
    (root / "s.toml").write_text(text)
    return root / "s.toml"


def test_a_crossing_passed_twice_has_a_zone_per_pass(u_turn: Path) -> None:
    """Each of B1's west and east crossings is near the route twice; the road to the
    U-turn and back lies in neither of its zones, nor does the pedestrian band
    reach beyond the crossing's own width for the road between."""
    sc = load_scenario(u_turn)
    geometry = ShieldCache().geometry(sc)
    twice = [c for c in geometry.crossings if len(c.ego_zones) == 2]
    assert {c.crossing_lane_id for c in twice} >= {":B1_c1_0", ":B1_c3_0"}
    zones = ego_zones(geometry, sc.ego.length_m)
    for c in twice:
        first, second = c.ego_zones
        assert first.exit_m + 100.0 < second.entry_m  # the U-turn lies between
        assert c.ego_zone.entry_m == first.entry_m and c.ego_zone.exit_m == second.exit_m
        mine = [z for z in zones if z.key == c.crossing_lane_id]
        assert len(mine) == 2 and all(z.kind is RoadUserKind.PERSON for z in mine)
        # (an EgoZone ends where the ego's back has left the crossing: its length on)
        back_off = first.exit_m + sc.ego.length_m + 1.0
        between = [back_off, (first.exit_m + second.entry_m) / 2, second.entry_m - 1.0]
        assert not any(z.entry_m <= x <= z.exit_m for z in mine for x in between)
        assert not any(z.entry_m <= back_off + 30.0 <= z.exit_m for z in zones)
        assert c.pedestrian_zone.length_m < c.crossing_length_m + 2.0


def test_a_u_turn_over_a_crossing_is_shielded_in_sumo(u_turn: Path) -> None:
    """Shielded runs with walkers on both crossings: no collision, no empty set (the
    hull made every step between the passes one: 45 or 46 a run, and the fail-safe
    drove the ego through at full speed), and the ego gets through."""
    sc = load_scenario(u_turn)
    runs = [run(RunConfig(sc.with_overrides(seed=s, delay=0)), quiet=True) for s in range(4)]
    assert [(r.collisions, r.empty_allowed_steps) for r in runs] == [(0, 0)] * 4
    assert sum(r.arrived for r in runs) >= 3, [r.ego_travel_time_s for r in runs]
