"""From SUMO's subscription results to road users, without SUMO running."""

from __future__ import annotations

import dataclasses
import re

import pytest

from sumoshield.errors import SimulationError
from sumoshield.sim.geometry import conflict_geometry
from sumoshield.sim.ids import EGO_ID
from sumoshield.sim.observation import ObservationMap
from sumoshield.sim.scenario import load_scenario


class C:
    """The backend's variable ids (any distinct keys do)."""

    VAR_POSITION, VAR_ANGLE, VAR_SPEED, VAR_LANE_ID, VAR_LANEPOSITION, VAR_ROAD_ID = range(6)


@pytest.fixture(scope="module")
def mapping() -> ObservationMap:
    sc = load_scenario("intersection")
    return ObservationMap(sc, conflict_geometry(sc))


def _values(lane: str, pos: float, speed: float = 10.0) -> dict[int, object]:
    return {C.VAR_POSITION: (1.0, 2.0), C.VAR_ANGLE: 90.0, C.VAR_SPEED: speed,
            C.VAR_LANE_ID: lane, C.VAR_LANEPOSITION: pos}  # fmt: skip


def test_ids_map_to_their_flows(mapping: ObservationMap) -> None:
    flow = mapping.flow_of("west_east.12")
    assert flow is not None and flow.id == "west_east"
    assert mapping.flow_of("nobody.3") is None and mapping.flow_of(EGO_ID) is None
    assert mapping.crosses(flow) and mapping.tracks_vehicles_of(flow)


def test_the_ego_is_placed_on_its_path_and_off_it_is_refused(mapping: ObservationMap) -> None:
    path = mapping.geometry.ego_path
    lane = path.lane_ids[0]
    ego_vars = _values(lane, 20.0)
    snap = mapping.snapshot(3.0, {}, {EGO_ID: ego_vars}, {}, C)
    assert snap is not None and snap.time_s == 3.0 and snap.others == ()
    assert snap.ego.path_m == path.coordinate(lane, 20.0)
    assert snap.ego.dist_to_zone_m == mapping.geometry.ego_zone.entry_m - snap.ego.path_m
    assert mapping.snapshot(3.0, {}, {}, {}, C) is None  # no results for the ego yet
    with pytest.raises(SimulationError, match=re.escape("The ego left its route (lane nowhere_0)")):
        mapping.snapshot(3.0, {}, {EGO_ID: _values("nowhere_0", 1.0)}, {}, C)


def test_only_road_users_within_the_sensing_range_are_seen(mapping: ObservationMap) -> None:
    flow = mapping.flow_of("west_east.0")
    assert flow is not None
    conflict = mapping.places[flow.id][0]
    lane = conflict.path.lane_ids[0]
    user = mapping.vehicle_user("west_east.0", flow.id, flow.length_m, _values(lane, 0.0), C)
    assert user is not None and user.dist_to_zone_m == conflict.dist_to_zone(lane, 0.0)
    limit = mapping.scenario.sensing_range_m
    near = dataclasses.replace(user, dist_to_zone_m=limit, path_m=None, places=())
    far = dataclasses.replace(near, dist_to_zone_m=limit + 0.1)
    assert mapping.sensed(near, flow, ego_path_m=0.0)
    assert not mapping.sensed(far, flow, ego_path_m=0.0)
    # In the ego's lanes and within the range of the ego: seen however far its zone.
    assert mapping.sensed(dataclasses.replace(far, path_m=limit + 5.0), flow, ego_path_m=5.0)
    # Tracked but out of range: left out of the snapshot.
    vehicles = {EGO_ID: _values(mapping.geometry.ego_path.lane_ids[0], 5.0),
                "west_east.0": _values(lane, 0.0)}  # fmt: skip
    for range_m, seen in ((1e6, ["west_east.0"]), (0.0, [])):
        sc = dataclasses.replace(mapping.scenario, sensing_range_m=range_m)
        snap = ObservationMap(sc, mapping.geometry).snapshot(
            0.0, {"west_east.0": flow}, vehicles, {}, C
        )
        assert snap is not None and [u.id for u in snap.others] == seen


@pytest.mark.parametrize("name", ["intersection", "junction"])
def test_a_lane_maps_once_as_the_geometry_maps_each_position(name: str) -> None:
    """What a lane maps to is worked out once per stream (``_OnLane``): a vehicle
    anywhere on it gets the path coordinate, ``d`` and places of the geometry's own
    per-position mapping, at the first sighting and at later ones."""
    sc = load_scenario(name)
    mapping = ObservationMap(sc, conflict_geometry(sc))
    geometry, checked = mapping.geometry, 0
    for stream, places in mapping.places.items():
        flow = mapping._flows[stream]
        for lane in {lane for place in places for lane in place.path.lane_ids}:
            for pos in (0.0, 3.25, 0.0):
                values = _values(lane, pos)
                user = mapping.vehicle_user(f"{stream}.0", stream, flow.length_m, values, C)
                assert user is not None
                assert user.dist_to_zone_m == places[0].dist_to_zone(lane, pos)
                assert list(user.places) == [
                    (p.dist_to_zone(lane, pos), p.zone_length_m) for p in places[1:]
                ]
                on_path = geometry.ego_path.coordinate(lane, pos)
                split = geometry.diverging_at(lane)
                if on_path is None and split is not None:  # leaving the ego's lanes
                    assert (user.path_m, user.diverging) == (split + pos, True)
                else:
                    assert (user.path_m, user.diverging) == (on_path, False)
                checked += 1
    for lane in geometry.ego_path.lane_ids:
        ego = mapping.vehicle_user(EGO_ID, EGO_ID, sc.ego.length_m, _values(lane, 1.5), C)
        assert ego is not None and ego.path_m == geometry.ego_path.coordinate(lane, 1.5)
    assert checked > 10
