"""Stress mode keeps to the assumptions it tests: a follower is SUMO's driver.

Stress mode drives the vehicles of streams that cross the ego's path at the edge
of the shield's assumptions. Once such a vehicle is in the ego's lanes it keeps
SUMO's safe gap to the car ahead (assumption 6: followers are SUMO's drivers).
That switch was made only for streams that merge into the ego's lanes ahead of
it; a crossing stream whose cars join the ego's lanes behind it elsewhere drove on
at the stress driver's speed into the waiting ego (a random 3-lane grid, ego
c289, at delays 1 and 3).
"""

from __future__ import annotations

from pathlib import Path

from sumoshield.abstraction.binding import ShieldCache
from sumoshield.runtime.loop import RunConfig, run
from sumoshield.sim.scenario import load_scenario
from sumoshield.sim.session import OthersMode
from tests.sim.generated import PRIORITY_GRID, grid_scenario, netgenerate, vehicle_flow

LOOP = ["C1B1", "B1A1", "A1B1", "B1B0", "B0B1", "B1C1"]
"""West over B1 across the ego's path, back from A1 and south from B1, then
from B0 onto the ego's first lane behind it (U-turns at A1 and B0)."""


def test_a_crossing_streams_car_joining_behind_the_ego_keeps_its_gap(tmp_path: Path) -> None:
    """The loop stream crosses the ego at B1 (so stress mode drives it) and drives
    in the ego's first lane behind it; with the ego waiting for the crossing
    traffic at B1, stress-mode runs have no collision (switching only merging
    streams, each of these seeds has loop cars run into the ego)."""
    netgenerate(tmp_path / "g.net.xml", *PRIORITY_GRID)
    text = grid_scenario("g.net.xml", 200.0, 60.0)  # loop cars are about by then
    text += vehicle_flow("loop", LOOP, 1200.0, ignore_foe_prob=0.0)
    text += vehicle_flow("crossing", ["C1B1", "B1A1"], 1800.0)
    (tmp_path / "s.toml").write_text(text, encoding="utf-8")
    sc = load_scenario(tmp_path / "s.toml")
    cache = ShieldCache()
    g = cache.geometry(sc)
    assert "loop" in g.in_lane and g.vehicle_conflict("loop") is not None
    configs = [
        RunConfig(sc.with_overrides(seed=s, delay=1), others=OthersMode.STRESS) for s in (0, 1, 2)
    ]
    runs = [run(c, quiet=True, cache=cache) for c in configs]
    assert [r.collision_records for r in runs] == [()] * 3
