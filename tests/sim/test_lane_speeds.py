"""Vehicles are no faster near the ego than its lanes let SUMO drive them.

A stream's top speed is its vType's (``maxSpeed`` times the speed factor), but
SUMO drives a vehicle on a lane no faster than the lane's limit times its speed
factor, and slows down before a slower lane. The vehicle game's top speed is the
fastest any stream may be while it is seen (``VehicleConflict.top_speed_mps``):
on RESCO's ingolstadt21 a stream with a motorway on its route made it 55.6 m/s on
50 km/h streets, and phantoms that fast could not stop at any red light.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from sumoshield.abstraction.binding import ShieldCache
from sumoshield.runtime.loop import RunConfig, bind
from sumoshield.sim.geometry import conflict_geometry
from sumoshield.sim.scenario import RoadUserKind, load_scenario
from sumoshield.sim.session import OthersMode, SumoSession
from tests.sim.generated import PRIORITY_GRID, grid_scenario, netgenerate, vehicle_flow

LANE_MPS = 13.89
"""The grid's speed limit."""


@pytest.fixture(scope="module")
def fast_types(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The priority grid with cars whose vType allows 30 m/s (factor up to 1.2)."""
    root = tmp_path_factory.mktemp("fast")
    netgenerate(root / "g.net.xml", *PRIORITY_GRID)
    text = grid_scenario("g.net.xml", 90.0, 20.0)
    for fid, route in (("west_east", ["A1B1", "B1C1"]), ("east_west", ["C1B1", "B1A1"])):
        text += vehicle_flow(fid, route, 900.0).replace(
            "max_speed_mps = 13.89", "max_speed_mps = 30.0"
        )
    (root / "s.toml").write_text(text, encoding="utf-8")
    return root / "s.toml"


def test_the_game_is_as_fast_as_the_lanes_near_the_ego(fast_types: Path) -> None:
    sc = load_scenario(fast_types)
    assert all(f.top_speed_mps == pytest.approx(36.0) for f in sc.flows)
    geo = conflict_geometry(sc)
    assert [c.top_speed_mps for c in geo.vehicles] == pytest.approx([LANE_MPS * 1.2] * 2)
    bound = bind(RunConfig(sc), ShieldCache(), quiet=True)
    assert bound is not None
    (vehicle,) = (k.game.params.vehicle for k in bound.kinds if k.game.params.vehicle)
    assert vehicle.max_speed_mps == pytest.approx(LANE_MPS * 1.2, abs=0.01)


@pytest.mark.parametrize("others", [OthersMode.SUMO, OthersMode.STRESS])
def test_no_vehicle_is_seen_faster(fast_types: Path, others: OthersMode) -> None:
    """Every observed crossing vehicle, SUMO's drivers and stress drivers (at the
    bound's edge), is at most its conflict's top speed; one a tenth lower is
    exceeded (the bound is tight, so the check can fail)."""
    sc = load_scenario(fast_types).with_overrides(seed=3)
    geo = conflict_geometry(sc)
    top = {c.stream_id: c.top_speed_mps for c in geo.vehicles}
    fastest, seen = 0.0, 0
    with SumoSession(sc, others, geometry=geo) as sim:
        while sim.time_s < sc.duration_s and not sim.ego_arrived:
            sim.set_ego_speed_profile(-4.5)
            snap = sim.observe()
            for u in () if snap is None else snap.others:
                if u.kind is RoadUserKind.VEHICLE and u.stream_id in top:
                    assert u.speed_mps <= top[u.stream_id] + 1e-6, (u.id, u.speed_mps)
                    fastest = max(fastest, u.speed_mps / top[u.stream_id])
                    seen += 1
            for _ in range(sc.steps_per_decision):
                sim.step()
    assert seen > 200 and fastest > 0.9, (seen, fastest)
