"""Frozen, slotted snapshots of the simulation: one batched read per decision step.

``None`` (instead of a snapshot) means "no observation" (e.g. the ego is not in
the network yet); there are no sentinel values.

Zone convention (both kinds): ``dist_to_zone_m`` is the distance from the road
user's *front* to the *entry* of its conflict zone, measured along its own
direction of travel: positive before the zone, ``0`` at the entry, negative once
inside. With ``zone_length_m`` the zone's length and ``length_m`` the body's,
the road user is *in* the zone while ``-(zone_length_m + length_m) <= dist <= 0``
and *past* it below that (see :mod:`sumoshield.sim.geometry`).

Pedestrians: the coordinate is :attr:`RoadUser.crossing_coord_m`, the signed
position of the body centre along the crossing axis (0 at the start of the
crossing, increasing towards its end). :attr:`RoadUser.direction` is +1 if the
pedestrian faces along the axis and -1 if against it (from SUMO's heading, so a
pedestrian that turns back flips direction); the front is ``crossing_coord_m +
direction * length_m / 2``, and for direction -1 the zone's entry is its upper
end. ``length_m`` of a pedestrian is its largest body dimension (covers any
orientation). Vehicles always have direction +1 along their route.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from sumoshield.sim.scenario import RoadUserKind


def place_key(stream_id: str, place: int) -> str:
    """The id of a stream's conflict at one place it meets the ego at (0: the first,
    the stream's own id; then ``<stream>@<place>``), and of its road users' there."""
    return stream_id if place == 0 else f"{stream_id}@{place}"


@dataclass(frozen=True, slots=True)
class RoadUser:
    """One road user as observed at one instant.

    Attributes:
        id: SUMO id (``ego`` or ``<flow id>.<n>``).
        kind: Vehicle or person.
        stream_id: The flow it belongs to (``ego`` for the ego).
        x_m: Network x of SUMO's reference point (vehicle front, person centre).
        y_m: Network y.
        angle_deg: SUMO heading (0 = north, clockwise).
        speed_mps: Speed (non-negative).
        length_m: Body length (pedestrians: largest body dimension).
        dist_to_zone_m: Front-to-zone-entry distance along its direction.
        zone_length_m: Length of its conflict zone.
        crossing_coord_m: Pedestrians: centre on the crossing axis; else None.
        direction: +1 along the path/axis, -1 against it (pedestrians only).
        edge_id: Pedestrians: the edge SUMO has them on (walking areas and
            crossings included); else None.
        edge_pos_m: Pedestrians: their position along that edge; else None.
        path_m: Vehicles on a lane of the ego's path: their front's coordinate on
            it (the ego's own included); else None. Such a vehicle is ahead of or
            behind the ego in its lane. A vehicle whose stream has no conflict
            zone with the ego (it only drives in the ego's lanes) has
            ``dist_to_zone_m = inf``: it never reaches one.
        diverging: ``path_m`` is for a lane by which the vehicle leaves the ego's
            lanes (:meth:`~sumoshield.sim.geometry.ConflictGeometry.diverging_at`),
            not one of the ego's own.
        places: Vehicles whose stream meets the ego at more than one place: per
            later place (1, 2, ...), ``(dist_to_zone_m, zone_length_m)`` there;
            ``dist_to_zone_m`` is for the first (:attr:`~sumoshield.sim.geometry.
            VehicleConflict.place`).
    """

    id: str
    kind: RoadUserKind
    stream_id: str
    x_m: float
    y_m: float
    angle_deg: float
    speed_mps: float
    length_m: float
    dist_to_zone_m: float
    zone_length_m: float
    crossing_coord_m: float | None = None
    direction: int = 1
    edge_id: str | None = None
    edge_pos_m: float | None = None
    path_m: float | None = None
    diverging: bool = False
    places: tuple[tuple[float, float], ...] = ()

    def at_places(self) -> list[RoadUser]:
        """This road user at each place its stream meets the ego at: itself at the
        first, then one per later place with that place's distance and zone (id and
        stream ``<id>@<place>``, :func:`place_key`; not in the ego's lanes: it is
        the leader or follower only once)."""
        out = [self]
        for i, (d, length) in enumerate(self.places, start=1):
            out.append(
                dataclasses.replace(
                    self,
                    id=place_key(self.id, i),
                    stream_id=place_key(self.stream_id, i),
                    dist_to_zone_m=d,
                    zone_length_m=length,
                    path_m=None,
                    diverging=False,
                    places=(),
                )
            )
        return out

    @property
    def before_zone(self) -> bool:
        """Not yet in the zone."""
        return self.dist_to_zone_m > 0.0

    @property
    def in_zone(self) -> bool:
        """Its body may overlap the conflict area."""
        return -(self.zone_length_m + self.length_m) <= self.dist_to_zone_m <= 0.0

    @property
    def past_zone(self) -> bool:
        """Left the zone (for a pedestrian: on the far side of it in its direction)."""
        return self.dist_to_zone_m < -(self.zone_length_m + self.length_m)


@dataclass(frozen=True, slots=True)
class Snapshot:
    """Everything observed at one decision step.

    Attributes:
        time_s: Simulation time of the observation.
        ego: The ego.
        others: Every other road user whose path meets the ego's, sorted by id.
    """

    time_s: float
    ego: RoadUser
    others: tuple[RoadUser, ...]


@dataclass(frozen=True, slots=True)
class CollisionRecord:
    """One collision as reported by SUMO's own detection in one step.

    Attributes:
        time_s: Simulation time after the step.
        collider: Id of the colliding road user.
        victim: Id of the other one.
        kind: SUMO's collision type (``collision``, ``junction``, ``crossing``...).
        lane_id: Lane where it was detected.
        pos_m: Position on that lane.
    """

    time_s: float
    collider: str
    victim: str
    kind: str
    lane_id: str
    pos_m: float

    @property
    def pair(self) -> frozenset[str]:
        """The two parties, order-free (SUMO repeats a collision every step)."""
        return frozenset((self.collider, self.victim))
