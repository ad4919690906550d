"""Golden conflict-zone numbers of the bundled networks."""

from __future__ import annotations

import pytest

from sumoshield.sim.geometry import conflict_geometry
from sumoshield.sim.scenario import load_scenario


def test_intersection_zones() -> None:
    g = conflict_geometry(load_scenario("intersection"))
    assert g.ego_path.lane_ids == ("S2C_0", ":C_2_0", "C2N_0")
    we = g.vehicle_conflict("west_east")
    ew = g.vehicle_conflict("east_west")
    assert we is not None and ew is not None
    # Lanes are 3.2 m wide and the ego 1.8 m: bodies within 0.9 + 1.6 + 0.5 m of the
    # centre lines (the ego keeps its lane's centre; others may be anywhere in theirs).
    assert (we.ego_zone.entry_m, we.ego_zone.exit_m) == pytest.approx((245.35, 251.45))
    assert (we.other_zone.entry_m, we.other_zone.exit_m) == pytest.approx((248.55, 254.60))
    assert (ew.ego_zone.entry_m, ew.ego_zone.exit_m) == pytest.approx((248.55, 254.60))
    assert (ew.other_zone.entry_m, ew.other_zone.exit_m) == pytest.approx((245.35, 251.45))
    assert (g.ego_zone.entry_m, g.ego_zone.exit_m) == pytest.approx((245.35, 254.60))


def test_crosswalk_zones() -> None:
    g = conflict_geometry(load_scenario("crosswalk"))
    assert g.vehicles == ()
    (c,) = g.crossings
    assert c.crossing_lane_id == ":X_c0_0"
    assert c.axis == pytest.approx((0.0, 1.0))
    # Crossing 4 m wide at x = 0, ego lane centre 1.6 m into the crossing.
    assert (c.ego_zone.entry_m, c.ego_zone.exit_m) == pytest.approx((246.35, 253.65))
    assert (c.pedestrian_zone.entry_m, c.pedestrian_zone.exit_m) == pytest.approx((0.2, 3.0))
    assert c.axial_direction(0.0) == 1 and c.axial_direction(180.0) == -1
