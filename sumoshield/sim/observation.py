"""From SUMO's subscription results to snapshots: which road users are tracked, where they are.

:class:`ObservationMap` holds what the mapping needs of a scenario (its flows and
the conflict geometry) and turns one step's subscription results into a
:class:`~sumoshield.sim.snapshot.Snapshot`: each vehicle's distance to its conflict
zones and its coordinate on the ego's path, each pedestrian's position on its
crossing, and only the road users within the sensing range.
:class:`~sumoshield.sim.session.SumoSession` owns the connection and the
subscriptions; this module never calls SUMO.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from sumoshield.errors import SimulationError
from sumoshield.sim.geometry import ConflictGeometry, nearest_crossing_distance
from sumoshield.sim.ids import EGO_ID
from sumoshield.sim.scenario import FlowSpec, RoadUserKind, Scenario
from sumoshield.sim.snapshot import RoadUser, Snapshot


@dataclass(frozen=True, slots=True)
class _OnLane:
    """What any position ``pos`` on one lane maps to for a vehicle of one stream
    (worked out once per stream and lane: a snapshot maps every vehicle).

    Attributes:
        tracked: The stream meets the ego (else: no road user).
        start_m: The ego path coordinate of the lane's start, ``path_m = start_m + pos``
            (on a lane leaving the ego's lanes, where it leaves them); None: off them.
        diverging: The lane leaves the ego's lanes.
        rems: Per place, the lane's remaining distance to the zone and the zone's
            length (``d = rem - pos``); None: on none of the stream's lane chains.
    """

    tracked: bool
    start_m: float | None
    diverging: bool
    rems: tuple[tuple[float, float], ...] | None


class ObservationMap:
    """Maps one scenario's SUMO state onto road users and snapshots.

    Args:
        scenario: The scenario run.
        geometry: Its conflict geometry.
    """

    def __init__(self, scenario: Scenario, geometry: ConflictGeometry) -> None:
        self.scenario = scenario
        self.geometry = geometry
        self.places = geometry.by_stream()
        self._flows = {f.id: f for f in scenario.flows}
        self._lanes: dict[tuple[str, str], _OnLane] = {}  # per (stream, lane)

    def flow_of(self, sumo_id: str) -> FlowSpec | None:
        """The flow (or demand stream) a SUMO id belongs to: TOML flows name their road
        users ``<flow id>.<n>``; the demand keeps its files' ids
        (:meth:`~sumoshield.sim.demand.Demand.stream_of`)."""
        demand = self.scenario.demand
        stream = None if demand is None else demand.stream_of(sumo_id)
        if stream is not None:
            return self._flows[stream]
        return self._flows.get(sumo_id.rpartition(".")[0])

    def crosses(self, flow: FlowSpec) -> bool:
        """The flow's path meets the ego's at a conflict zone."""
        return flow.id in self.places

    def tracks_vehicles_of(self, flow: FlowSpec) -> bool:
        """The flow's vehicles matter to the ego: they cross its path or drive in its lanes."""
        return self.crosses(flow) or flow.id in self.geometry.in_lane

    def snapshot(
        self,
        time_s: float,
        tracked: Mapping[str, FlowSpec],
        vehicles: Mapping[str, dict[int, Any]],
        persons: Mapping[str, dict[int, Any]],
        c: Any,
    ) -> Snapshot | None:
        """The snapshot of one step's subscription results (``c``: SUMO's constants).

        Args:
            time_s: The step's simulation time.
            tracked: The tracked road users' ids and flows.
            vehicles: The vehicles' subscription results (the ego's among them).
            persons: The persons'.
            c: The backend's constants (the variable ids).

        Returns:
            None when the ego's results are missing.
        """
        ego_vars = vehicles.get(EGO_ID)
        if ego_vars is None:
            return None
        ego = self.vehicle_user(EGO_ID, EGO_ID, self.scenario.ego.length_m, ego_vars, c)
        if ego is None or ego.path_m is None:
            raise SimulationError(f"The ego left its route (lane {ego_vars[c.VAR_LANE_ID]}).")
        others: list[RoadUser] = []
        for uid in sorted(tracked):
            flow = tracked[uid]
            # Out of range is found before a road user is built: the same as
            # building them all and keeping those sensed.
            if flow.kind is RoadUserKind.VEHICLE:
                values = vehicles.get(uid)
                user = (
                    None
                    if values is None
                    else self.vehicle_user(uid, flow.id, flow.length_m, values, c, ego.path_m)
                )
            else:
                values = persons.get(uid)
                user = (
                    None if values is None else self.person_user(uid, flow, values, c, sensed=True)
                )
            if user is not None:
                others.append(user)
        return Snapshot(time_s, ego, tuple(others))

    def sensed(self, user: RoadUser, flow: FlowSpec, ego_path_m: float) -> bool:
        """Within the scenario's sensing range of its conflict zone."""
        if user.kind is RoadUserKind.VEHICLE:
            return self._vehicle_sensed(user.path_m, user.dist_to_zone_m, user.places, ego_path_m)
        return self._person_sensed(flow, user.x_m, user.y_m)

    def _vehicle_sensed(
        self,
        path_m: float | None,
        dist_m: float,
        places: tuple[tuple[float, float], ...],
        ego_path_m: float,
    ) -> bool:
        limit = self.scenario.sensing_range_m
        if path_m is not None and abs(path_m - ego_path_m) <= limit:
            return True  # in the ego's lane, within the range of the ego
        # Within range of any place's zone: then seen at each (more than the
        # range promises at the farther places, never less).
        return dist_m <= limit or any(d <= limit for d, _ in places)

    def _person_sensed(self, flow: FlowSpec, x_m: float, y_m: float) -> bool:
        size = max(flow.length_m, flow.width_m)
        q = nearest_crossing_distance(self.geometry.crossings, size, x_m, y_m)
        return q <= self.scenario.sensing_range_m

    def vehicle_user(
        self,
        uid: str,
        stream: str,
        length: float,
        values: dict[int, Any],
        c: Any,
        sensed_from_m: float | None = None,
    ) -> RoadUser | None:
        """A vehicle's road user (None: its flow never meets the ego, or it is past its
        zone; given the ego's path coordinate ``sensed_from_m``, also when it is out of
        the sensing range, :meth:`sensed`)."""
        lane, pos = values[c.VAR_LANE_ID], float(values[c.VAR_LANEPOSITION])
        on = self._lanes.get((stream, lane))
        if on is None:
            on = self._lanes[stream, lane] = self._on_lane(stream, lane)
        if not on.tracked:
            return None
        path_m = None if on.start_m is None else on.start_m + pos
        places: tuple[tuple[float, float], ...] = ()
        if stream == EGO_ID:
            if path_m is None:
                return None
            zone = self.geometry.ego_zone
            dist, zone_length = zone.entry_m - path_m, zone.length_m
        elif on.rems is None:
            raise SimulationError(
                f"Vehicle {uid} of flow {stream!r} is on lane {lane}, which is on none "
                "of its route's lane chains."
            )
        else:
            dist, zone_length = on.rems[0][0] - pos, on.rems[0][1]
            places = tuple((rem - pos, z) for rem, z in on.rems[1:])
        if sensed_from_m is not None and not self._vehicle_sensed(
            path_m, dist, places, sensed_from_m
        ):
            return None
        x, y = values[c.VAR_POSITION]
        return RoadUser(
            id=uid,
            kind=RoadUserKind.VEHICLE,
            stream_id=stream,
            x_m=float(x),
            y_m=float(y),
            angle_deg=float(values[c.VAR_ANGLE]),
            speed_mps=float(values[c.VAR_SPEED]),
            length_m=length,
            dist_to_zone_m=dist,
            zone_length_m=zone_length,
            path_m=path_m,
            diverging=on.diverging,
            places=places,
        )

    def _on_lane(self, stream: str, lane: str) -> _OnLane:
        """What a position on ``lane`` maps to for a vehicle of ``stream``."""
        start = self.geometry.ego_path.offset_of(lane)
        diverging = False
        if start is None and stream != EGO_ID:
            start = self.geometry.diverging_at(lane)  # leaving the ego's lanes
            diverging = start is not None
        if stream == EGO_ID:
            return _OnLane(True, start, False, None)
        conflicts = self.places.get(stream, ())
        if not conflicts:
            # Tracked only if it drives in the ego's lanes; it never reaches a zone.
            return _OnLane(stream in self.geometry.in_lane, start, diverging, ((math.inf, 0.0),))
        rems: list[tuple[float, float]] = []
        for place in conflicts:
            rem = place.lane_rem_of(lane)
            if rem is None:
                return _OnLane(True, start, diverging, None)
            rems.append((rem, place.zone_length_m))
        return _OnLane(True, start, diverging, tuple(rems))

    def person_user(
        self, uid: str, flow: FlowSpec, values: dict[int, Any], c: Any, sensed: bool = False
    ) -> RoadUser | None:
        """A pedestrian's road user, on the scenario's crossing (``sensed``: None when
        it is out of the sensing range, :meth:`sensed`)."""
        x, y = (float(v) for v in values[c.VAR_POSITION])
        if sensed and not self._person_sensed(flow, x, y):
            return None
        return person_road_user(
            uid,
            flow,
            x,
            y,
            float(values[c.VAR_ANGLE]),
            float(values[c.VAR_SPEED]),
            self.geometry.crossings[0],
            edge_id=str(values[c.VAR_ROAD_ID]),
            edge_pos_m=float(values[c.VAR_LANEPOSITION]),
        )


def person_road_user(
    uid: str,
    flow: FlowSpec,
    x_m: float,
    y_m: float,
    angle_deg: float,
    speed_mps: float,
    crossing: Any,
    edge_id: str | None = None,
    edge_pos_m: float | None = None,
) -> RoadUser:
    """Build a pedestrian's :class:`RoadUser` on a crossing's axis (on SUMO's edge
    ``edge_id`` at ``edge_pos_m``, when known)."""
    size = max(flow.length_m, flow.width_m)
    coord = crossing.crossing_coordinate(x_m, y_m)
    direction = crossing.axial_direction(angle_deg)
    zone = crossing.pedestrian_zone
    front = coord + direction * size / 2
    dist = zone.entry_m - front if direction > 0 else front - zone.exit_m
    return RoadUser(
        id=uid,
        kind=RoadUserKind.PERSON,
        stream_id=flow.id,
        x_m=x_m,
        y_m=y_m,
        angle_deg=angle_deg,
        speed_mps=speed_mps,
        length_m=size,
        dist_to_zone_m=dist,
        zone_length_m=zone.length_m,
        crossing_coord_m=coord,
        direction=direction,
        edge_id=edge_id,
        edge_pos_m=edge_pos_m,
    )
