"""Conflict zones from the network geometry (sumolib), not from getJunctionFoes.

Coordinates
-----------
*Path coordinate* (vehicles, the ego included): the distance in metres along a
road user's route, measured on the lanes it drives (the first route edge's lane
from its start, then the junction's internal lanes, then the next edge...). A
SUMO vehicle's lane position is its *front bumper*, so ``s_front =
lane_offset + lanePosition``; its body covers ``[s_front - length, s_front]``.

A :class:`Interval` ``[entry_m, exit_m]`` on a path is the set of path
coordinates of body points that may overlap the other party's footprint. A road
user of length ``L`` can therefore touch the other party exactly while
``s_front`` is in ``[entry_m, exit_m + L]``; with ``dist = entry_m - s_front``
and ``zone_length = exit_m - entry_m`` that is ``-(zone_length + L) <= dist <= 0``
(the convention of :class:`~sumoshield.sim.snapshot.RoadUser`).

*Crossing coordinate* (pedestrians): the signed distance in metres along the
crossing's axis, from the start of the crossing lane's centre line (``c = 0``)
towards its end (``c = crossing length``); ``c < 0`` is the start-side sidewalk,
``c > length`` the end side. A pedestrian of body size ``D`` (its largest
horizontal dimension, so any orientation is covered) centred at ``c`` covers
``[c - D/2, c + D/2]``. The pedestrian zone is an :class:`Interval` on this axis
(the ego's lane band); the pedestrian's front is ``c + direction * D/2``.

Over-approximation
------------------
Bodies are bounded by their centre line swept by a disk: a vehicle of width
``w`` lies within ``w/2`` of its lane's centre line, the ego (which keeps its
lane: lane changes off) and every other vehicle alike, since SUMO without its
sublane model drives every vehicle on its lane's centre line (the harness
refuses ``--lateral-resolution`` and ``--lanechange.duration``, and the demand
reader a ``departPosLat`` off the centre, the one thing that moves a vehicle
off it there: assumption 19). Two bodies can
only overlap where the centre lines come closer than the sum of these radii plus
``margin_m``. The zone is the hull of all such path coordinates (sampled every
``SAMPLE_M`` and widened by one sample), so it is generous rather than tight.
"""

from __future__ import annotations

import bisect
import dataclasses
import itertools
import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any, Final

import numpy as np
import numpy.typing as npt

from sumoshield.errors import ConfigError
from sumoshield.sim import network
from sumoshield.sim.scenario import FlowSpec, RoadUserKind, Scenario
from sumoshield.sim.snapshot import place_key

SAMPLE_M: Final[float] = 0.05
"""Sampling step along paths when computing zones."""

FAR_M: Final[float] = 25.0
"""A route whose lanes all stay farther than this from the ego's path is skipped
(no zone, never in the ego's lanes): more than any two vehicles' half widths, the
lanes' and the margins (:func:`_near_edges`)."""

FAR_SAMPLE_M: Final[float] = 2.0
"""Sampling step along lanes in :func:`_near_edges`."""

DEFAULT_MARGIN_M: Final[float] = 0.5
"""Extra clearance added to every zone on each side."""

POSITION_EPS_M: Final[float] = 0.1
"""SUMO's ``POSITION_EPS``: ``departPos="base"`` puts a vehicle's front this far
past its length on the lane."""

DEPART_CLEAR_M: Final[float] = 0.05
"""How far past a crossing's zone :meth:`ConflictGeometry.clear_departure_m` puts
the ego's back (rounding: SUMO positions are written with two decimals)."""

STOP_MARGIN_M: Final[float] = 5.0
"""Added to a stream's stopping distance (and a period's travel) for ``stoppable_m``."""

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class Interval:
    """A closed interval ``[entry_m, exit_m]`` of a path or crossing coordinate."""

    entry_m: float
    exit_m: float

    @property
    def length_m(self) -> float:
        """``exit_m - entry_m``."""
        return self.exit_m - self.entry_m

    def hull(self, other: Interval) -> Interval:
        """The smallest interval containing both."""
        return Interval(min(self.entry_m, other.entry_m), max(self.exit_m, other.exit_m))


@dataclass(frozen=True, slots=True)
class LanePath:
    """A route as a chain of lanes, with the path coordinate of each lane start.

    Attributes:
        lane_ids: Lanes in driving order (internal lanes included).
        offsets_m: Path coordinate of each lane's start.
        lengths_m: SUMO length of each lane.
        widths_m: Width of each lane.
        shapes: Each lane's centre line as ``((x, y), ...)``.
    """

    lane_ids: tuple[str, ...]
    offsets_m: tuple[float, ...]
    lengths_m: tuple[float, ...]
    widths_m: tuple[float, ...]
    shapes: tuple[tuple[tuple[float, float], ...], ...]

    @property
    def length_m(self) -> float:
        """Total length of the path."""
        return self.offsets_m[-1] + self.lengths_m[-1]

    @property
    def max_width_m(self) -> float:
        """Largest lane width along the path."""
        return max(self.widths_m)

    def coordinate(self, lane_id: str, lane_pos_m: float) -> float | None:
        """Path coordinate of a lane position, or None if the lane is not on the path."""
        offset = self.offset_of(lane_id)
        return None if offset is None else offset + lane_pos_m

    def offset_of(self, lane_id: str) -> float | None:
        """Path coordinate of a lane's start, or None if the lane is not on the path."""
        try:
            i = self.lane_ids.index(lane_id)
        except ValueError:
            return None
        return self.offsets_m[i]

    def centre_line(self, within: Interval) -> FloatArray | None:
        """The path's centre line between two of its coordinates (None: none of it
        lies between them)."""
        return _piece(self, list(range(len(self.lane_ids))), within)

    def samples(self, step_m: float = SAMPLE_M) -> tuple[FloatArray, FloatArray]:
        """Points along the centre line every ``step_m`` and their path coordinates.

        Each lane's shape is stretched onto its SUMO length, so the coordinate of a
        sample is what SUMO reports as ``offset + lanePosition`` there.
        """
        coords: list[FloatArray] = []
        points: list[FloatArray] = []
        for offset, length, shape in zip(self.offsets_m, self.lengths_m, self.shapes, strict=True):
            pts = np.asarray(shape, dtype=np.float64)
            seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
            cum = np.concatenate([[0.0], np.cumsum(seg)])
            n = max(2, int(np.ceil(length / step_m)) + 1)
            u = np.linspace(0.0, length, n)
            geo = u * (cum[-1] / length) if length > 0 else u
            points.append(
                np.column_stack([np.interp(geo, cum, pts[:, 0]), np.interp(geo, cum, pts[:, 1])])
            )
            coords.append(offset + u)
        return np.concatenate(coords), np.concatenate(points)


@dataclass(frozen=True, slots=True)
class VehicleConflict:
    """The conflict between the ego's route and one crossing vehicle stream.

    A stream's vehicles may drive any lane of its route's edges (and change
    lanes on an edge), so its route is a set of lane *chains*. A vehicle on lane
    ``l`` at lane position ``p`` is mapped to one distance ``d = lane_rem[l] - p``
    to the stream's zone: ``lane_rem[l]`` is the least distance from the start of
    ``l``'s edge to a zone entry over every chain it may still follow, so ``d``
    is never farther than the truth, and ``zone_length_m`` covers the farthest
    zone exit over those chains. Switching chains (a lane change, or entering the
    junction on one of several internal lanes) moves ``d`` by at most ``jump_m``.

    Attributes:
        stream_id: The flow id of the stream.
        path: The stream's first conflicting lane chain (for drawing).
        ego_zone: Interval on the ego's path coordinate (hull over chains).
        other_zone: The zone on ``path``.
        lane_rem: Per edge (any of its lanes) and internal lane of any chain:
            distance from its start to the zone entry (``inf``: from there the
            stream never meets the ego).
        zone_length_m: Length of the zone in ``d`` (covers every chain).
        jump_m: Largest change of ``d`` when a vehicle switches chains (``d`` only
            jumps up: ``lane_rem`` is the least over every way on).
        near_jump_m: The largest such jump where the vehicle may not be able to
            stop before the zone any more (the composed shield's: farther out, a
            vehicle farther than mapped can do no more than the mapped one, whose
            occupancy is upward closed from its first period).
        drop_m: The largest change of ``d`` *down* besides driving: lanes of an
            edge may differ in length (curved edges), and a lane change keeps the
            lane position (both jumps include it; 0 where they do not differ).
        signal_links: The traffic-light links (light id, link index) by which the
            stream's chains enter the junction of its zone; empty unless every
            chain enters it through one, with its stop line before the zone.
        stop_d_m: The largest ``d`` of those stop lines over the chains: a vehicle
            with ``d`` above it is before its stop line, ``d - stop_d_m`` at least.
        merges: The stream drives on into the ego's lanes after the zone (beyond
            the ego's first lane, :func:`merges_ahead`): once it may be in the zone
            it may stay there, or stop just past it, until it is seen past it.
        yields_to_ego: Every chain enters its zone's junction by a link without a
            traffic light that the ego's link there, also without one, has right
            of way over in the network's right-of-way table (a minor road, a
            stop sign, a left turn across the ego's lane: :func:`_yields_to_ego`).
        wait_d_m: The least ``d`` at which a vehicle of the stream yielding to the
            ego waits (at most 0): 0 at its stop line, less where every chain
            waits at an internal waiting position of SUMO's inside the zone (a left
            turn across the ego's lane), which lies before the ego's lane.
        place: Which of the places the stream meets the ego at (0: the first along
            the ego's route; :func:`stream_conflict`). Each is a conflict of its own,
            with its own zones and ``d``.
        top_speed_mps: The fastest a vehicle of the stream may be while it is
            seen for this place (``d`` from the sensing range down to past the
            zone): no faster than the fastest of those lanes' limits times its
            speed factor (:func:`_top_speed`), nor than the flow's top speed.
    """

    stream_id: str
    path: LanePath
    ego_zone: Interval
    other_zone: Interval
    lane_rem: tuple[tuple[str, float], ...] = ()
    zone_length_m: float = 0.0
    jump_m: float = 0.0
    near_jump_m: float = 0.0
    drop_m: float = 0.0
    signal_links: tuple[tuple[str, int], ...] = ()
    stop_d_m: float = 0.0
    merges: bool = False
    yields_to_ego: bool = False
    wait_d_m: float = 0.0
    place: int = 0
    top_speed_mps: float = math.inf

    @property
    def key(self) -> str:
        """The conflict's id: the stream's at its first place, ``<stream>@<place>``
        at a later one (:func:`place_key`)."""
        return place_key(self.stream_id, self.place)

    def dist_to_zone(self, lane_id: str, lane_pos_m: float) -> float | None:
        """``d`` of a vehicle's front on a lane, or None if the lane is on no chain."""
        rem = self.lane_rem_of(lane_id)
        return None if rem is None else rem - lane_pos_m

    def lane_rem_of(self, lane_id: str) -> float | None:
        """``d`` at the start of a lane (:attr:`lane_rem`), or None if it is on no chain."""
        key = lane_id if lane_id.startswith(":") else _edge_of(lane_id)
        for where, rem in self.lane_rem:
            if where == key:
                return rem
        return None


@dataclass(frozen=True, slots=True)
class CrossingConflict:
    """The conflict between the ego's route and a pedestrian crossing.

    Attributes:
        crossing_lane_id: The crossing's lane id (e.g. ``:X_c0_0``).
        origin: Start of the crossing's centre line (crossing coordinate 0).
        axis: Unit vector from the start towards the end of the crossing.
        crossing_length_m: Length of the crossing's centre line.
        ego_zone: Interval on the ego's path coordinate where the ego's body can
            overlap the crossing (crossing width plus a pedestrian's size): the
            hull of :attr:`passes`.
        pedestrian_zone: Interval on the crossing coordinate where a pedestrian's
            body can overlap the ego's lane (lane width plus margin).
        width_m: Width of the crossing lane.
        passes: The stretches of the ego's path in ``ego_zone`` that are near the
            crossing, in order: one, unless the route passes the crossing more than
            once (a U-turn or a loop), where the road between two passes is not in
            the zone (empty: ``ego_zone`` alone).
        signal_links: The traffic-light links (light id, link index) onto the
            crossing: SUMO's walkers check its entry link in both directions (empty:
            no light controls it).
    """

    crossing_lane_id: str
    origin: tuple[float, float]
    axis: tuple[float, float]
    crossing_length_m: float
    ego_zone: Interval
    pedestrian_zone: Interval
    width_m: float = 0.0
    passes: tuple[Interval, ...] = ()
    signal_links: tuple[tuple[str, int], ...] = ()

    @property
    def ego_zones(self) -> tuple[Interval, ...]:
        """The ego's zones at this crossing: one per pass."""
        return self.passes or (self.ego_zone,)

    @property
    def crossing_edge_id(self) -> str:
        """The crossing's edge id (``:X_c0``): what SUMO reports as a person's road."""
        return self.crossing_lane_id.rsplit("_", 1)[0]

    def crossing_coordinate(self, x_m: float, y_m: float) -> float:
        """Project a point onto the crossing axis (see the module docstring)."""
        return (x_m - self.origin[0]) * self.axis[0] + (y_m - self.origin[1]) * self.axis[1]

    def axial_direction(self, angle_deg: float) -> int:
        """+1 if a SUMO heading (degrees, 0 = north, clockwise) points along the axis."""
        rad = math.radians(angle_deg)
        dx, dy = math.sin(rad), math.cos(rad)
        return 1 if dx * self.axis[0] + dy * self.axis[1] >= 0.0 else -1


@dataclass(frozen=True, slots=True)
class ConflictGeometry:
    """Every conflict zone of a scenario.

    Attributes:
        ego_path: The ego's lane path.
        ego_zone: Hull of all the ego's zones: the ego is "in the conflict zone"
            for the game whenever it may touch any stream or crossing.
        vehicles: One entry per vehicle flow whose path meets the ego's, and per
            place it does (:attr:`VehicleConflict.place`; in order of places).
        crossings: One entry per crossing on the ego's route.
        walking_directions: Per pedestrian flow, the direction it crosses the first
            crossing's conflict region in (+1 along the crossing axis, -1 against
            it), from the side its route starts on; absent if it starts in the region.
        walk_clearance: Per pedestrian flow and each edge of its route after the
            first: the direction it walks the edge in (+1 along it, -1 against it,
            0 not known), sample positions along the edge's sidewalk and, from
            each, the least planar distance of the rest of the route (onwards in
            that direction; the whole edge if not known) to a conflict region
            (:meth:`clearance`).
        in_lane: Vehicle flows that drive on a lane of the ego's path somewhere
            (ahead of or behind it: the car-following rule's road users).
        diverging: The two lanes by which such a flow leaves the ego's lanes, and
            the ego path coordinate each would start at had it stayed on the ego's
            path: on them it is still a leader (:func:`diverging_lanes`).
        walk_reach: Per pedestrian flow and crossing, how near its walk comes to
            the crossing's region: 0 if the walk may go over the crossing, else
            the least planar distance from a walker's centre anywhere on the lanes
            of its walk (its route's sidewalks, and the walking areas and crossings
            of the junctions between its route's edges) to the region, less half a
            sample. A pair not listed: 0.
        ego_stops: The ego's stop lines at traffic lights: light id, link index,
            and the ego path coordinate of the stop line (its front's, there).
    """

    ego_path: LanePath
    ego_zone: Interval
    vehicles: tuple[VehicleConflict, ...]
    crossings: tuple[CrossingConflict, ...]
    walking_directions: tuple[tuple[str, int], ...] = ()
    walk_clearance: tuple[tuple[str, str, int, tuple[float, ...], tuple[float, ...]], ...] = ()
    in_lane: tuple[str, ...] = ()
    diverging: tuple[tuple[str, float], ...] = ()
    walk_reach: tuple[tuple[str, str, float], ...] = ()
    ego_stops: tuple[tuple[str, int, float], ...] = ()

    def diverging_at(self, lane_id: str) -> float | None:
        """On a lane by which a vehicle leaves the ego's lanes: the ego path coordinate
        where it leaves them (its front is taken to go on along the ego's path)."""
        for lid, at in self.diverging:
            if lid == lane_id:
                return at
        return None

    def clearance(
        self, flow_id: str, edge_id: str, pos_m: float, behind_m: float = 0.0
    ) -> float | None:
        """How close the rest of a pedestrian's route comes to a conflict region,
        from ``behind_m`` behind ``pos_m`` in the direction it walks that edge in.

        None unless it is on an edge of its route after the first, or if that
        point is off the edge. Computed on the sidewalk's centre line every
        :data:`WALK_SAMPLE_M` (less half a sample).
        """
        for fid, eid, direction, positions, rest in self.walk_clearance:
            if fid == flow_id and eid == edge_id:
                at = pos_m - direction * behind_m
                if at < 0.0 or at > positions[-1] + WALK_SAMPLE_M:
                    return None
                # (bisected on the tuple: np.searchsorted would copy it into an array)
                if direction >= 0:  # the sample at or before it: its rest covers it
                    i = bisect.bisect_right(positions, at) - 1
                else:  # walking against the edge: the sample at or after it
                    i = bisect.bisect_left(positions, at)
                return rest[min(max(i, 0), len(rest) - 1)] - WALK_SAMPLE_M / 2
        return None

    def walking_direction(self, flow_id: str) -> int | None:
        """:attr:`walking_directions` of one flow."""
        return dict(self.walking_directions).get(flow_id)

    def ego_link(self, c: VehicleConflict) -> tuple[str, int] | None:
        """The ego's link (light id, link index) at the light of a stream's zone, or
        None if the ego meets no light there (the right-of-way rule's pair)."""
        lights = {t for t, _ in c.signal_links}
        return next(((t, k) for t, k, _ in self.ego_stops if t in lights), None)

    def vehicle_conflict(self, stream_id: str) -> VehicleConflict | None:
        """The conflict of a stream at its first place, or None if it never meets
        the ego."""
        for c in self.vehicles:
            if c.stream_id == stream_id:
                return c
        return None

    def places(self, stream_id: str) -> tuple[VehicleConflict, ...]:
        """The conflicts of a stream, one per place it meets the ego at."""
        return tuple(c for c in self.vehicles if c.stream_id == stream_id)

    def clear_departure_m(self, ego_length_m: float) -> float | None:
        """Where on its first lane to insert the ego so that its body is in no
        crossing's zone: its front position, or None to keep SUMO's default.

        SUMO inserts a vehicle with its back at the lane's start (``departPos``
        ``base``: the front at the length plus :data:`POSITION_EPS_M`). A lane that
        starts at a junction with a pedestrian crossing has that crossing's zone
        reaching past its start (the zone's margins), so the ego would depart in it,
        and its first decisions would have no safe commitment (counted as empty
        sets). Then its front goes just past every such zone (each pass's end plus
        the ego's length), if that is still on the first lane; None if the default
        is clear already, or the lane is too short.
        """
        front = ego_length_m + POSITION_EPS_M
        ends = sorted((z.entry_m, z.exit_m) for c in self.crossings for z in c.ego_zones)
        moved = False
        for entry, exit_m in ends:
            # The body [front - length, front] overlaps the stretch [entry, exit]?
            if entry <= front and exit_m >= front - ego_length_m:
                front = exit_m + ego_length_m + DEPART_CLEAR_M
                moved = True
        if not moved or front > self.ego_path.lengths_m[0]:
            return None
        return round(front, 2)

    def by_stream(self) -> dict[str, tuple[VehicleConflict, ...]]:
        """:meth:`places` of every stream that meets the ego (a lookup for the loop)."""
        out: dict[str, list[VehicleConflict]] = {}
        for c in self.vehicles:
            out.setdefault(c.stream_id, []).append(c)
        return {k: tuple(v) for k, v in out.items()}


def read_net(path: Path) -> Any:
    """The sumolib network with internal edges and pedestrian connections, parsed
    once per content (:func:`sumoshield.sim.network.read_net`): the conflict
    geometry, the phantoms and the recorder's map all walk it."""
    return network.read_net(path)


_read_net = read_net


def route_path(net: Any, edges: tuple[str, ...], vclass: str = "passenger") -> LanePath:
    """The chain of lanes a vehicle of ``vclass`` drives along ``edges`` when it keeps to
    the first lane that allows it and takes the first connection (the ego: lane changes off).

    Raises:
        ConfigError: As :func:`route_chains`.
    """
    return route_chains(net, edges, vclass, lane_changes=False)[0]


MAX_CHAINS: Final[int] = 256
"""Most lane chains a route may have (beyond: refused, it would be slow to map)."""


def route_chains(
    net: Any, edges: tuple[str, ...], vclass: str = "passenger", lane_changes: bool = True
) -> tuple[LanePath, ...]:
    """Every chain of lanes a vehicle of ``vclass`` may drive along ``edges``.

    With ``lane_changes`` (SUMO's drivers), a vehicle may be on any lane of a
    route edge that allows it, also one that no connection from the previous edge
    leads to: it got there by changing lanes. Without (the ego, whose lane changes
    are off), only connections are followed, and the first chain is the lanes it
    keeps to.

    Raises:
        ConfigError: If an edge is unknown or has no lane for ``vclass``, two
            consecutive edges are not connected, or there are too many chains.
    """
    try:
        edge_objs = [net.getEdge(e) for e in edges]
    except KeyError as err:
        raise ConfigError(f"Route {list(edges)} names an unknown edge {err}.") from None
    starts = [lane for lane in edge_objs[0].getLanes() if lane.allows(vclass)]
    if not starts:
        raise ConfigError(f"Edge {edges[0]} has no lane for vehicle class {vclass!r}.")
    chains: list[list[Any]] = [[lane] for lane in starts]
    for nxt in edge_objs[1:]:
        grown: list[list[Any]] = []
        seen: set[tuple[str, ...]] = set()
        for chain in chains:
            current = chain[-1]
            ways = _connections(net, current, nxt, vclass)
            if not ways and lane_changes:
                # It changes lanes on this edge to one that leads on (the coordinates
                # stay the chain's: as if it changed at the edge's start).
                for other in current.getEdge().getLanes():
                    if other.allows(vclass) and (ways := _connections(net, other, nxt, vclass)):
                        chain = [*chain[:-1], other]
                        break
            for way in ways:
                lanes = [*chain, *way]
                ids = tuple(la.getID() for la in lanes)
                if ids not in seen:
                    seen.add(ids)
                    grown.append(lanes)
        if not grown:
            how = (
                ""
                if lane_changes
                else (
                    " without a lane change; the shielded ego keeps its lane, so its route "
                    "must lead on from lane to lane: pick another ego or route (in a checkout, "
                    "tools/pick_egos.py lists a demand's vehicles whose routes qualify)"
                )
            )
            raise ConfigError(
                f"Route {list(edges)}: no lane of edge {chains[0][-1].getEdge().getID()} "
                f"leads to edge {nxt.getID()} for {vclass!r}{how}."
            )
        # Lane changes: a vehicle may be on any lane of the edge that allows it, also
        # one no connection leads to; such a lane continues a chain that reached the
        # edge (its coordinates: the chain's, as if it changed lanes at the edge's start).
        reached = {chain[-1].getID() for chain in grown}
        for lane in nxt.getLanes() if lane_changes else ():
            if lane.allows(vclass) and lane.getID() not in reached:
                grown.append([*grown[0][:-1], lane])
        if len(grown) > MAX_CHAINS:
            raise ConfigError(
                f"Route {list(edges)} has more than {MAX_CHAINS} lane chains; use a shorter route."
            )
        chains = grown
    return tuple(_lane_path(lanes) for lanes in chains)


def _vias(net: Any, edge: Any, nxt: Any) -> list[str]:
    """The internal lanes of every connection from ``edge`` to ``nxt`` (one split at
    an internal junction goes on into the next)."""
    out = []
    for conn in edge.getConnections(nxt):
        via = conn.getViaLaneID()
        while via:
            out.append(via)
            lane = net.getLane(via)
            via = next((c.getViaLaneID() for c in lane.getOutgoing() if c.getViaLaneID()), "")
    return out


def _near_edges(
    net: Any,
    edges: tuple[str, ...],
    line: FloatArray,
    far_m: float = FAR_M,
    known: dict[tuple[str, str | None], bool] | None = None,
) -> list[bool]:
    """Per route edge, whether a lane it may use there (any lane of the edge, or an
    internal lane of a connection on to the next route edge) comes within ``far_m``
    of the polyline ``line`` (the ego's path). Sampled every :data:`FAR_SAMPLE_M`,
    half of it taken off the distance. Every edge near if one is unknown
    (:func:`route_chains` says so). ``known``: the answers so far, per edge and next
    edge, for this ``line`` and ``far_m`` (a demand's routes share their edges)."""
    try:
        objs = [net.getEdge(e) for e in edges]
    except KeyError:
        return [True] * len(edges)
    lo, hi = line.min(axis=0) - far_m, line.max(axis=0) + far_m
    known = {} if known is None else known
    out = []
    for i, edge in enumerate(objs):
        key = (edges[i], edges[i + 1] if i + 1 < len(edges) else None)
        if key in known:
            out.append(known[key])
            continue
        shapes = [lane.getShape() for lane in edge.getLanes()]
        if i + 1 < len(objs):
            shapes += [net.getLane(v).getShape() for v in _vias(net, edge, objs[i + 1])]
        points = []
        for shape in shapes:
            pts = np.asarray(shape, dtype=np.float64)
            for a, b in itertools.pairwise(pts):
                n = max(2, int(np.ceil(np.linalg.norm(b - a) / FAR_SAMPLE_M)) + 1)
                points.append(a + np.linspace(0.0, 1.0, n)[:, None] * (b - a))
        cloud = np.concatenate(points) if points else np.zeros((0, 2))
        cloud = cloud[np.all((cloud >= lo) & (cloud <= hi), axis=1)]
        near = len(cloud) > 0 and bool(
            _distances(cloud, line[:-1], line[1:]).min() - FAR_SAMPLE_M / 2 <= far_m
        )
        known[key] = near
        out.append(near)
    return out


def _near_part(
    net: Any,
    edges: tuple[str, ...],
    line: FloatArray,
    known: dict[tuple[str, str | None], bool] | None = None,
) -> tuple[int, int] | None:
    """The stretch ``edges[i:j]`` of a route that may matter to the ego: from one edge
    before its first edge near the ego's path to one after its last; None if no
    edge is near (:func:`_near_edges`, with ``known``)."""
    near = _near_edges(net, edges, line, known=known)
    if not any(near):
        return None
    first = near.index(True)
    last = len(near) - 1 - near[::-1].index(True)
    return max(first - 1, 0), min(last + 2, len(edges))


def _with_far_ends(
    net: Any, conflict: VehicleConflict, edges: tuple[str, ...], i: int, j: int
) -> VehicleConflict:
    """A conflict computed on ``edges[i:j]``, given ``d`` on the rest of the route.

    Before the stretch: a lower bound (every edge at its shortest lane, junctions
    at no length), so nearer than it is and never dropping from lane to lane
    (at each lane's end it is at most the next lane's start). After it: ``inf``,
    like any lane from which the stream never meets the ego (it has passed).
    """
    rem = dict(conflict.lane_rem)
    objs = [net.getEdge(e) for e in edges]
    ahead = rem[edges[i]]  # d at the start of the stretch's first edge
    for k in range(i - 1, -1, -1):
        for via in _vias(net, objs[k], objs[k + 1]):
            rem.setdefault(via, ahead)
        ahead += min(lane.getLength() for lane in objs[k].getLanes())
        rem.setdefault(edges[k], ahead)
    for k in range(j, len(edges)):
        rem.setdefault(edges[k], math.inf)
        for via in _vias(net, objs[k - 1], objs[k]) if k > 0 else ():
            rem.setdefault(via, math.inf)
    return dataclasses.replace(conflict, lane_rem=tuple(sorted(rem.items())))


def _connections(net: Any, lane: Any, nxt: Any, vclass: str) -> list[list[Any]]:
    """Per connection from ``lane`` to edge ``nxt`` for ``vclass``: its internal lanes
    and the lane it leads to."""
    out = []
    for conn in lane.getEdge().getConnections(nxt):
        if conn.getFromLane() is not lane or not conn.getToLane().allows(vclass):
            continue
        lanes = []
        via_id = conn.getViaLaneID()
        while via_id:
            via = net.getLane(via_id)
            lanes.append(via)
            outs = via.getOutgoing()
            via_id = outs[0].getViaLaneID() if outs else ""
        lanes.append(conn.getToLane())
        out.append(lanes)
    return out


def _lane_path(lanes: list[Any]) -> LanePath:
    offsets = np.concatenate([[0.0], np.cumsum([lane.getLength() for lane in lanes])])
    return LanePath(
        lane_ids=tuple(lane.getID() for lane in lanes),
        offsets_m=tuple(float(o) for o in offsets[:-1]),
        lengths_m=tuple(float(lane.getLength()) for lane in lanes),
        widths_m=tuple(float(lane.getWidth()) for lane in lanes),
        shapes=tuple(tuple((float(x), float(y)) for x, y in lane.getShape()) for lane in lanes),
    )


def _distances(points: FloatArray, a: FloatArray, b: FloatArray) -> FloatArray:
    """Distance from each point to the nearest of the segments ``a[i]``-``b[i]``
    (vectorised over points and segments)."""
    a = a[None, :, :]
    ab = b[None, :, :] - a
    p = points[:, None, :]
    denom = np.maximum(np.sum(ab * ab, axis=2), 1e-12)
    t = np.clip(np.sum((p - a) * ab, axis=2) / denom, 0.0, 1.0)
    closest = a + t[..., None] * ab
    return np.asarray(np.min(np.linalg.norm(p - closest, axis=2), axis=1), dtype=np.float64)


def _near_interval(
    path: LanePath,
    polyline: FloatArray,
    radius_m: float,
    skip: frozenset[str] = frozenset(),
    after_m: float = -math.inf,
) -> Interval | None:
    """The stretch of ``path`` whose samples come within ``radius_m`` of ``polyline``
    (only samples beyond ``after_m`` along ``path``), or None: the hull of
    :func:`_near_stretches`."""
    parts = _near_stretches(path, polyline, radius_m, skip, after_m)
    return Interval(parts[0].entry_m, parts[-1].exit_m) if parts else None


def _near_stretches(
    path: LanePath,
    polyline: FloatArray,
    radius_m: float,
    skip: frozenset[str] = frozenset(),
    after_m: float = -math.inf,
) -> list[Interval]:
    """The stretches of ``path`` whose samples come within ``radius_m`` of
    ``polyline`` (only samples beyond ``after_m`` along ``path``), in order, each
    grown by a sample on both sides (so two of them are apart only where some
    sample between them is farther than the radius).

    Exact, with box tests first (a long route is mostly far away): a sample
    outside the polyline's bounding box grown by the radius is farther than the
    radius from every segment (each lies in that box), and so is a segment whose
    box, grown by the radius, misses the box of the remaining samples; then a
    coarse pass (:data:`GROUP`: the distance to the polyline changes by no more
    than the arc length between two samples).
    """
    coords, points, arcs = _samples(path)
    beyond = coords > after_m
    coords, points = coords[beyond], points[beyond]
    kept = np.ones(len(coords), dtype=bool)
    last = len(path.lane_ids) - 1
    for i, (lid, off, length) in enumerate(
        zip(path.lane_ids, path.offsets_m, path.lengths_m, strict=True)
    ):
        if lid in skip:  # samples on a skipped lane (its end belongs to the next lane,
            # if there is one: the end of the path's last lane is that lane's)
            keep_s = (coords < off) | ((coords >= off + length) & (i < last))
            coords, points = coords[keep_s], points[keep_s]
            kept[kept] = keep_s
    if len(coords) == 0:
        return []
    lo = polyline.min(axis=0) - radius_m
    hi = polyline.max(axis=0) + radius_m
    inside = np.all((points >= lo) & (points <= hi), axis=1)
    if not inside.any():
        return []
    coords, points = coords[inside], points[inside]
    a, b = polyline[:-1], polyline[1:]
    reach_lo = points.min(axis=0) - radius_m
    reach_hi = points.max(axis=0) + radius_m
    keep = np.all((np.maximum(a, b) >= reach_lo) & (np.minimum(a, b) <= reach_hi), axis=1)
    if not keep.any():
        return []
    a, b = a[keep], b[keep]
    # Coarse first: one sample per group of GROUP; the others of its group are within
    # the group's arc length of it, so no closer to the polyline by more than that.
    arc = arcs[beyond][kept][inside]
    first = np.arange(0, len(points), GROUP)
    spread = arc[np.minimum(first + GROUP, len(points)) - 1] - arc[first]
    hot = _distances(points[first], a, b) - spread <= radius_m
    if not hot.any():
        return []
    take = np.repeat(hot, np.diff(np.append(first, len(points))))
    coords, points = coords[take], points[take]
    near = _distances(points, a, b) <= radius_m
    if not near.any():
        return []
    hit = np.sort(coords[near])
    # Split where consecutive hits are farther apart than their grown ends touch.
    cuts = np.nonzero(np.diff(hit) > 2 * SAMPLE_M + 1e-9)[0]
    starts = np.concatenate([[0], cuts + 1])
    ends = np.concatenate([cuts, [len(hit) - 1]])
    return [
        Interval(float(hit[i]) - SAMPLE_M, float(hit[j]) + SAMPLE_M)
        for i, j in zip(starts, ends, strict=True)
    ]


GROUP: Final[int] = 32
"""Samples per group of the coarse test in :func:`_near_interval`."""


@lru_cache(maxsize=16)
def _samples(path: LanePath) -> tuple[FloatArray, FloatArray, FloatArray]:
    """:meth:`LanePath.samples` and the planar arc length along them, once per path
    (the ego's is tested against every chain)."""
    coords, points = path.samples()
    steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
    return coords, points, np.concatenate([[0.0], np.cumsum(steps)])


def _polyline(path: LanePath) -> FloatArray:
    """The path's centre line: its lanes' shape vertices in order (exact segments)."""
    return np.array([pt for shape in path.shapes for pt in shape], dtype=np.float64)


def vehicle_conflict(
    stream_id: str,
    ego_path: LanePath,
    ego_width_m: float,
    other_path: LanePath,
    other_width_m: float,
    margin_m: float = DEFAULT_MARGIN_M,
    behind_m: float = -math.inf,
) -> list[VehicleConflict]:
    """Zones where the ego's body and a stream's bodies can overlap, one per place.

    A *place* is a stretch of the stream's path that comes near the ego's path
    (:func:`_near_stretches`), with the stretch of the ego's path near that piece
    of the stream's: a stream that crosses the ego's route at two junctions meets
    it at two places, and between them neither is in a zone. Every pair of
    positions at which the two bodies may overlap lies in one place's pair of
    zones (the stream's zone covers every position of its near the ego's path,
    and each place's ego zone every position of the ego's near that piece).
    Empty if they never come near.

    ``behind_m``: the ego's front at its insertion; a stretch where the stream
    comes near the ego's path only behind it (a car joining the ego's first lane
    behind where SUMO inserts the ego: it is a follower from then on,
    assumption 6) is no zone.

    Lanes the stream shares with the ego's path (it follows the ego, or drives
    ahead of it, there) are left out on the stream's side: there the two are in one
    lane, one behind the other, which is the car-following rule's business
    (:mod:`sumoshield.runtime.commitment`). What remains is where the stream
    merges into, or diverges from, the ego's lane, or crosses it.
    """
    shared = frozenset(ego_path.lane_ids) & frozenset(other_path.lane_ids)
    # The two lanes on which it leaves the ego's lane are the car-following rule's too:
    # there it is still ahead of the ego, beside its lane (ConflictGeometry.diverging).
    shared |= frozenset(lane for lane, _ in diverging_lanes(ego_path, other_path))
    radius = ego_width_m / 2 + other_width_m / 2 + margin_m
    # Each run of consecutive lanes it does not share is a polyline of its own (joining
    # a run before the shared lanes to one after them would draw a segment along them).
    runs: list[list[int]] = []
    for i, lid in enumerate(other_path.lane_ids):
        if lid in shared:
            continue
        if runs and runs[-1][-1] == i - 1:
            runs[-1].append(i)
        else:
            runs.append([i])
    out = []
    for other_zone in _near_stretches(other_path, _polyline(ego_path), radius, skip=shared):
        ego_zone = None
        for run in runs:
            piece = _piece(other_path, run, other_zone)
            if piece is None:
                continue
            near = _near_interval(ego_path, piece, radius, after_m=behind_m)
            if near is not None:
                ego_zone = near if ego_zone is None else ego_zone.hull(near)
        if ego_zone is not None:
            out.append(VehicleConflict(stream_id, other_path, ego_zone, other_zone))
    return out


def _piece(path: LanePath, lanes: list[int], within: Interval) -> FloatArray | None:
    """The centre line of ``path``'s lanes ``lanes`` (consecutive) between two of
    its coordinates, exact (each lane's shape cut where it crosses them), or None
    if none of it lies between them."""
    out: list[FloatArray] = []
    for i in lanes:
        off, length = path.offsets_m[i], path.lengths_m[i]
        lo, hi = max(within.entry_m - off, 0.0), min(within.exit_m - off, length)
        if lo > hi or length <= 0:
            continue
        pts = np.asarray(path.shapes[i], dtype=np.float64)
        cum = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
        scale = cum[-1] / length  # the shape is stretched onto the lane's SUMO length
        a, b = lo * scale, hi * scale
        inner = pts[(cum > a) & (cum < b)]
        ends = [
            np.array([np.interp(g, cum, pts[:, 0]), np.interp(g, cum, pts[:, 1])]) for g in (a, b)
        ]
        out.append(np.vstack([ends[0], inner, ends[1]]))
    if not out:
        return None
    return np.vstack(out)


def merges_ahead(chains: tuple[LanePath, ...], ego_path: LanePath, net: Any) -> str | None:
    """The first ego lane a stream drives into after the ego's first lane, or None.

    Such a car may merge in just ahead of the ego, and stop there. Its merge zone
    keeps the two from meeting in it; the composed shield also keeps the zone
    occupied from the car's first possible arrival on, until the car is seen past
    it (then it is a leader the car-following rule knows): so the ego passes a
    merge only before the car can reach it, and the car is then behind it
    (:attr:`VehicleConflict.merges`). Streams that start on the ego's lanes, or
    join them on its first lane, are leaders or followers from the start; a chain
    that joins the ego's lane by a lane change (no connection leads into it from
    the lane before) is a lane changer, which keeps a safe gap to the ego behind
    it (assumption 5, ``docs/soundness.md``).
    """
    ego_lanes = set(ego_path.lane_ids)
    for ch in chains:
        for i, lane in enumerate(ch.lane_ids):
            if lane in ego_lanes:
                first = lane == ego_path.lane_ids[0]
                if i > 0 and not first and _connected(net, ch.lane_ids[i - 1], lane):
                    return lane
                break
    return None


def _connected(net: Any, lane: str, to: str) -> bool:
    """Whether ``lane`` leads into ``to`` by a connection (not by a lane change)."""
    return any(c.getToLane().getID() == to for c in net.getLane(lane).getOutgoing())


def merge_refusal(scenario: Scenario, flow_id: str, lane: str, why: str) -> ConfigError:
    """The one line for a stream merging in ahead of the ego where that is not modelled."""
    who = f"flow {flow_id!r}"
    demand = scenario.demand
    if demand is not None:
        who = next((f"the {s.first}" for s in demand.streams if s.id == flow_id), who)
    return ConfigError(
        f"In scenario {scenario.source.name}, {who} drives into the ego's lane on {lane} "
        f"after the ego's first edge: a car merging in ahead of the ego is modelled only "
        f'by the composed shield ({why}). Set own_edge_traffic = "drop" to drop the '
        "demand's vehicles on the ego's edges, or choose a route for the ego that such "
        "traffic joins only on its first edge."
    )


def diverging_lanes(ego_path: LanePath, other_path: LanePath) -> list[tuple[str, float]]:
    """The two lanes by which a chain leaves the ego's lanes, each with the ego path
    coordinate of its start if the chain went on along the ego's path there."""
    ego_lanes = set(ego_path.lane_ids)
    lanes = other_path.lane_ids
    out = []
    for i in range(1, len(lanes)):
        if lanes[i - 1] in ego_lanes and lanes[i] not in ego_lanes:
            j = ego_path.lane_ids.index(lanes[i - 1])
            split = ego_path.offsets_m[j] + ego_path.lengths_m[j]
            out.append((lanes[i], split))
            if i + 1 < len(lanes) and lanes[i + 1] not in ego_lanes:
                out.append((lanes[i + 1], split + other_path.lengths_m[i]))
    return out


def _clear_of(
    net: Any, lane_id: str, ego_line: FloatArray, reach_m: float, width_m: float, length_m: float
) -> bool:
    """Whether a vehicle whose front is on lane ``lane_id`` keeps its whole body clear
    of the ego's lane (assumption 8): that lane, and every lane leading into it as far
    back as the body is long, stay farther from the ego's centre line than the ego's
    half width plus the margin (``reach_m``) plus half the body's width (it drives on
    its lane's centre line, assumption 19).

    SUMO (no sublane model) keeps a body within its lane, and puts the part of it
    that sticks out behind the lane's start on the lanes before it, also right
    after a lane change (it rebuilds them from the new lane backwards); a lane
    leading in from the ego's own lanes is at distance 0, so a lane by which a
    vehicle drives out of the ego's lanes along a connection is never clear. A lane
    a chain reaches from the ego's lanes only by a lane change may be: a vehicle
    there changed lanes completely, in one step, or came from elsewhere.
    """
    # (lane, how far back the body may still reach from its end; None: the front's
    # lane, from whose start it reaches back the body's length, the front at 0)
    stack: list[tuple[Any, float | None]] = [(net.getLane(lane_id), None)]
    farthest: dict[str, float] = {}  # per lane, the most the body reached back from it
    while stack:
        lane, reaching = stack.pop()
        key = math.inf if reaching is None else reaching
        if farthest.get(lane.getID(), -math.inf) >= key:
            continue  # reached before with as much of the body left, or more
        farthest[lane.getID()] = key
        radius = reach_m + width_m / 2
        # Its samples within the radius plus half a sample: a point between two
        # samples is within half a sample of one.
        if _near_interval(_lane_path([lane]), ego_line, radius + SAMPLE_M / 2) is not None:
            return False
        left = length_m if reaching is None else reaching - float(lane.getLength())
        if left > 0:
            stack.extend((before, left) for before in lane.getIncoming(onlyDirect=True))
    return True


def _edge_of(lane_id: str) -> str:
    return lane_id.rsplit("_", 1)[0]


def stream_conflict(
    stream_id: str,
    ego_path: LanePath,
    ego_width_m: float,
    chains: tuple[LanePath, ...],
    other_width_m: float,
    margin_m: float = DEFAULT_MARGIN_M,
    stoppable_m: float = math.inf,
    net: Any = None,
    behind_m: float = -math.inf,
) -> list[VehicleConflict]:
    """The conflicts of a stream over every lane chain of its route, one per place
    it meets the ego at, in order along the ego's route (empty: it never does).

    The chains' places (:func:`vehicle_conflict`) whose ego zones overlap are one
    place of the stream (its chains' zones at one junction), a place per pass
    where a chain passes there more than once; any grouping is sound, as each
    pair of positions at which the bodies may overlap is in one.

    ``behind_m``: the ego's front at insertion (:func:`vehicle_conflict`).

    ``stoppable_m``: from this distance to the zone on, the stream's vehicles can
    surely stop before it (their stopping distance from the top speed, plus a
    period's travel); a jump of ``d`` farther out is not in :attr:`VehicleConflict.
    near_jump_m`. ``net``: the network, for the traffic lights its chains meet
    (:func:`_signal`); None: no signals.

    A stream that drives in the ego's lane somewhere meets it there as a leader or
    a follower, not in a zone (:func:`vehicle_conflict`); a stream that only does
    that has no conflict and is tracked for the car-following rule.
    """
    found = [
        c
        for chain in chains
        for c in vehicle_conflict(
            stream_id, ego_path, ego_width_m, chain, other_width_m, margin_m, behind_m
        )
    ]
    clusters: list[list[VehicleConflict]] = []
    for c in sorted(found, key=lambda c: c.ego_zone.entry_m):
        if clusters and c.ego_zone.entry_m <= max(p.ego_zone.exit_m for p in clusters[-1]):
            clusters[-1].append(c)
        else:
            clusters.append([c])
    # A route that passes one stretch of the ego's route twice (looping round a block)
    # meets it there at two places, its first pass and its second: in one, its zone
    # would span the loop. The chains' conflicts are told apart by where along the
    # route they lie (which of its edges), not by their order on each chain: a chain
    # that is near only on its second pass (on the first it keeps to the ego's lanes)
    # would otherwise pair its second pass with the others' first.
    places = [group for cluster in clusters for group in _passes(cluster)]
    return [
        _place(stream_id, i, group, chains, stoppable_m, net, ego_path)
        for i, group in enumerate(places)
    ]


def _passes(cluster: list[VehicleConflict]) -> list[list[VehicleConflict]]:
    """The chains' conflicts of one stretch of the ego's route, one group per pass of
    the stream's route through it: conflicts on overlapping stretches of the route's
    edges (:func:`_route_span`) are one pass, in the route's order."""
    groups: list[list[VehicleConflict]] = []
    end = -1
    for (first, last), c in sorted(((_route_span(c), c) for c in cluster), key=lambda x: x[0]):
        if first > end:
            groups.append([])
        groups[-1].append(c)
        end = max(end, last)
    return groups


def _route_span(c: VehicleConflict) -> tuple[int, int]:
    """Which of the route's edges (counted along it; an internal lane counts with the
    edge before it) a chain's conflict's zone starts and ends on. Every chain of a
    stream drives the same edges, so the counts agree between chains."""
    ordinals: list[int] = []
    n = -1
    for lid in c.path.lane_ids:
        n += not lid.startswith(":")
        ordinals.append(max(n, 0))

    def at(s: float) -> int:
        i = bisect.bisect_right(c.path.offsets_m, s) - 1
        return ordinals[min(max(i, 0), len(ordinals) - 1)]

    return at(c.other_zone.entry_m), at(c.other_zone.exit_m)


def _place(
    stream_id: str,
    place: int,
    per_chain: list[VehicleConflict],
    chains: tuple[LanePath, ...],
    stoppable_m: float,
    net: Any,
    ego_path: LanePath,
) -> VehicleConflict:
    """One place of a stream: its chains' conflicts there (:func:`stream_conflict`)."""
    # Chains a vehicle on a lane may still follow: on an edge, every chain through
    # any lane of that edge (lane changes); on an internal lane, those through it;
    # and from there every chain it may switch to later (:func:`_nearest_ahead`).
    # A lane may come more than once on a chain (a route that loops round a block),
    # or lie before one chain's zone and past another's: its distance is the least
    # over the zones not yet passed from it (nearer than the truth wherever the
    # vehicle is), and it is past only if it is past every one; then it is taken
    # to be as little past as any (its body may still be in the zone).
    pairs: dict[str, list[tuple[float, float]]] = {}
    for c in per_chain:
        for lid, off in zip(c.path.lane_ids, c.path.offsets_m, strict=True):
            key = lid if lid.startswith(":") else _edge_of(lid)
            pairs.setdefault(key, []).append(
                (c.other_zone.entry_m - off, c.other_zone.exit_m - off)
            )
    rem: dict[str, float] = {}
    top: dict[str, float] = {}
    for key, rt in pairs.items():
        ahead = [r for r, t in rt if t >= 0]
        rem[key] = min(ahead) if ahead else max(r for r, _ in rt)
        top[key] = max(t for _, t in rt)
    _lanes_that_never_meet(chains, rem)
    _nearest_ahead(chains, rem, {k for k, t in top.items() if t < 0})
    # How much farther than mapped a vehicle on a lane may truly be (it follows a
    # chain with a later zone): where it commits, ``d`` jumps up by that much.
    spread_at: dict[str, float] = {}
    key_length: dict[str, float] = {}
    for c in per_chain:
        for lid, off, ln in zip(c.path.lane_ids, c.path.offsets_m, c.path.lengths_m, strict=True):
            key = lid if lid.startswith(":") else _edge_of(lid)
            key_length[key] = max(key_length.get(key, ln), ln)
            if c.other_zone.exit_m - off < 0:
                continue  # past this chain's zone: a vehicle here has passed it
            spread_at[key] = max(spread_at.get(key, 0.0), c.other_zone.entry_m - off - rem[key])
    length = max(top[k] - rem[k] for k in top)
    # Lanes of an edge may differ in length (curved edges): a lane change keeps the
    # position, so add the difference to the jump.
    lengths: dict[str, list[float]] = {}
    for c in per_chain:
        for lid, ln in zip(c.path.lane_ids, c.path.lengths_m, strict=True):
            if not lid.startswith(":"):
                lengths.setdefault(_edge_of(lid), []).append(ln)
    lane_slack = max((max(v) - min(v) for v in lengths.values()), default=0.0)
    # Near the zone (where it may no longer be able to stop before it) a jump counts
    # for the composed shield too; farther out it only makes the vehicle later.
    near = max(
        (s for k, s in spread_at.items() if s > 0 and rem[k] - key_length[k] < stoppable_m),
        default=0.0,
    )
    first = per_chain[0]
    hull = first.ego_zone
    for c in per_chain[1:]:
        hull = hull.hull(c.ego_zone)
    links, stop_d = (_signal(net, per_chain) if net is not None else None) or ((), 0.0)
    yields = net is not None and _yields_to_ego(net, per_chain, ego_path)
    wait = max(_wait_d(c) for c in per_chain)
    return VehicleConflict(
        stream_id,
        first.path,
        hull,
        first.other_zone,
        lane_rem=tuple(sorted(rem.items())),
        zone_length_m=length,
        jump_m=max(spread_at.values(), default=0.0) + lane_slack,
        near_jump_m=near + lane_slack,
        drop_m=lane_slack,
        signal_links=links,
        stop_d_m=stop_d,
        yields_to_ego=yields,
        wait_d_m=wait,
        place=place,
    )


def _top_speed(net: Any, c: VehicleConflict, flow: FlowSpec, sensing_m: float) -> float:
    """:attr:`VehicleConflict.top_speed_mps`: SUMO drives a vehicle on a lane no
    faster than the lane's limit times its speed factor, and slows down before a
    slower lane; while ``d`` is between the sensing range and past the zone it is
    on one of the lanes whose ``d`` spans that window (each edge at its longest
    lane; ``d`` is never farther than the truth, so no such lane is missed)."""
    if not math.isfinite(flow.lane_factor):
        return flow.top_speed_mps
    fastest = 0.0
    past = -(c.zone_length_m + flow.length_m)
    for key, rem in c.lane_rem:
        internal = key.startswith(":")
        lanes = [net.getLane(key)] if internal else list(net.getEdge(key).getLanes())
        length = max(lane.getLength() for lane in lanes)
        if rem == math.inf or rem < past or rem - length > sensing_m:
            continue
        fastest = max([fastest, *(float(lane.getSpeed()) for lane in lanes)])
    top = min(flow.top_speed_mps, flow.lane_factor * fastest)
    return max(top, flow.depart_speed_max_mps or 0.0)


def _wait_d(c: VehicleConflict) -> float:
    """``d`` of SUMO's internal waiting position in a chain's zone, or 0.

    An internal lane followed by another is split at an internal junction, where a
    driver that must yield waits (a left turn across oncoming lanes): if its end
    is inside the zone, that is where a yielding vehicle's front stops.
    """
    ids = c.path.lane_ids
    ends = [o + n for o, n in zip(c.path.offsets_m, c.path.lengths_m, strict=True)]
    zone = c.other_zone
    for i in range(len(ids) - 1):
        split = ids[i].startswith(":") and ids[i + 1].startswith(":")
        if split and zone.entry_m < ends[i] < zone.exit_m:
            return zone.entry_m - ends[i]
    return 0.0


def _nearest_ahead(chains: tuple[LanePath, ...], rem: dict[str, float], passed: set[str]) -> None:
    """Make ``rem`` the least distance to a zone over every way on from each lane.

    A vehicle on one chain may switch to another further on (a lane change on a
    later edge), so a lane's distance is at most the next lane's plus its length,
    over every chain (to a fixed point). Then ``d`` never drops when a vehicle
    goes from one lane to the next: it can only jump up, where it commits to a
    chain whose zone is farther than the nearest one. Lanes past the zone on
    every chain (``passed``) lead to no zone: nothing is carried back from them.
    """
    changed = True
    while changed:
        changed = False
        for chain in chains:
            ids, lengths = chain.lane_ids, chain.lengths_m
            keys = [lid if lid.startswith(":") else _edge_of(lid) for lid in ids]
            for i in range(len(ids) - 2, -1, -1):
                if keys[i + 1] in passed:
                    continue
                cand = rem[keys[i + 1]] + lengths[i]
                if cand < rem[keys[i]] - 1e-9:
                    rem[keys[i]] = cand
                    changed = True


def _taken(net: Any, chain: LanePath) -> list[tuple[int, Any]]:
    """Per junction a chain enters: the index of its lane before the stop line, and
    the connection (sumolib's) it takes there."""
    out = []
    ids = chain.lane_ids
    for i in range(len(ids) - 1):
        if ids[i].startswith(":"):
            continue
        nxt = ids[i + 1]
        for conn in net.getLane(ids[i]).getOutgoing():
            via = conn.getViaLaneID()
            if via == nxt if via else conn.getToLane().getID() == nxt:
                out.append((i, conn))
                break
    return out


def _controlled(net: Any, chain: LanePath) -> list[tuple[int, tuple[str, int]]]:
    """Per traffic-light connection a chain takes: the index of its lane before the
    stop line, and the light's id and link index."""
    return [
        (i, (str(conn.getTLSID()), int(conn.getTLLinkIndex())))
        for i, conn in _taken(net, chain)
        if conn.getTLSID()
    ]


def _yields_to_ego(net: Any, per_chain: list[VehicleConflict], ego_path: LanePath) -> bool:
    """Whether every chain's last junction entry at or before its zone is a link
    without a light that must yield to the ego's link into that junction, which
    has none either and need not yield to it (:attr:`VehicleConflict.yields_to_ego`).

    Read from the network's right-of-way table (``<request response=...>``, what
    SUMO's drivers obey): the ego's link *forbids* the stream's, not the reverse.
    """
    ego: dict[str, list[Any]] = {}
    for _, conn in _taken(net, ego_path):
        ego.setdefault(conn.getFrom().getToNode().getID(), []).append(conn)
    if not per_chain:
        return False
    for c in per_chain:
        chain = c.path
        before = [
            (chain.offsets_m[i] + chain.lengths_m[i], i, conn)
            for i, conn in _taken(net, chain)
            if chain.offsets_m[i] + chain.lengths_m[i] <= c.other_zone.entry_m + 1e-9
        ]
        if not before:
            return False
        _, _, conn = max(before, key=lambda b: (b[0], b[1]))
        node = conn.getFrom().getToNode()
        mine = ego.get(node.getID(), [])
        if conn.getTLSID() or not mine:
            return False
        for e in mine:
            if e.getTLSID() or not _forbids(node, e, conn) or _forbids(node, conn, e) is not False:
                return False
    return True


def _forbids(node: Any, prohibitor: Any, prohibited: Any) -> bool | None:
    """Whether ``prohibitor`` has right of way over ``prohibited`` at ``node`` in its
    right-of-way table; None where the table does not say (sumolib reads requests
    per link index, and some indices have none, e.g. with pedestrian crossings)."""
    try:
        return bool(node.forbids(prohibitor, prohibited))
    except (KeyError, IndexError):
        return None


def _signal(
    net: Any, per_chain: list[VehicleConflict]
) -> tuple[tuple[tuple[str, int], ...], float] | None:
    """The traffic-light links by which a stream's chains enter its zone's junction,
    and the largest ``d`` of their stop lines (:attr:`VehicleConflict.signal_links`,
    :attr:`VehicleConflict.stop_d_m`).

    Per chain that meets the ego (``per_chain``, each on its own chain): the last
    light-controlled connection whose stop line is at or before the zone's entry.
    None unless every such chain has one (the stream is not held by a signal).
    """
    links: set[tuple[str, int]] = set()
    stop_d = 0.0
    for c in per_chain:
        chain = c.path
        before = [
            (chain.offsets_m[i] + chain.lengths_m[i], link)
            for i, link in _controlled(net, chain)
            if chain.offsets_m[i] + chain.lengths_m[i] <= c.other_zone.entry_m + 1e-9
        ]
        if not before:
            return None
        at, link = max(before)
        links.add(link)
        stop_d = max(stop_d, c.other_zone.entry_m - at)
    return tuple(sorted(links)), stop_d


def _lanes_that_never_meet(chains: tuple[LanePath, ...], rem: dict[str, float]) -> None:
    """Give ``rem`` every lane of the stream's chains that no conflicting chain uses.

    An edge no conflicting chain goes through: its vehicles never meet the ego
    (every chain is a whole route, so one that meets the ego later went through
    every edge before; ``inf``). An internal lane of a chain that does not meet
    the ego (SUMO took a connection after a lane change): what is left of the
    junction plus the next edge's distance (no lane changes inside a junction).
    """
    for chain in chains:
        ids, lengths = chain.lane_ids, chain.lengths_m
        for i, lid in enumerate(ids):
            key = lid if lid.startswith(":") else _edge_of(lid)
            if key in rem:
                continue
            if not lid.startswith(":"):
                rem[key] = math.inf
                continue
            j = next((j for j in range(i, len(ids)) if not ids[j].startswith(":")), None)
            after = rem.get(_edge_of(ids[j]), math.inf) if j is not None else math.inf
            rem[key] = sum(lengths[i:j]) + after


def crossing_conflicts(
    net: Any,
    ego_path: LanePath,
    ego_width_m: float,
    pedestrian_size_m: float,
    margin_m: float = DEFAULT_MARGIN_M,
) -> tuple[CrossingConflict, ...]:
    """The crossings over the ego's route and their zones.

    Args:
        net: A sumolib network read with internal lanes.
        ego_path: The ego's lane path.
        ego_width_m: The ego's width.
        pedestrian_size_m: The largest pedestrian body dimension of the scenario.
        margin_m: Extra clearance.
    """
    route_edges = {net.getLane(lid).getEdge().getID() for lid in ego_path.lane_ids}
    result = []
    for edge in net.getEdges(withInternal=True):
        if edge.getFunction() != "crossing":
            continue
        if not {e.getID() for e in edge.getCrossingEdges()} & route_edges:
            continue
        lane = edge.getLanes()[0]
        shape = np.asarray(lane.getShape(), dtype=np.float64)
        origin, end = shape[0], shape[-1]
        length = float(np.linalg.norm(end - origin))
        axis = (end - origin) / length
        radius = ego_width_m / 2 + float(lane.getWidth()) / 2 + pedestrian_size_m / 2 + margin_m
        # A route may pass a crossing twice (a U-turn, a loop): a zone per pass, so
        # that the road between them is in neither.
        passes = _near_stretches(ego_path, shape, radius)
        if not passes:
            continue
        ego_zone = Interval(passes[0].entry_m, passes[-1].exit_m)
        # The ego's lane band on the crossing axis: the crossing coordinates of the
        # ego's centre-line points inside its crossing zones, widened by half the lane
        # (>= half the vehicle) and the margin. The pedestrian's own size enters via
        # the RoadUser length convention.
        coords, points = ego_path.samples()
        inside = np.zeros(len(coords), dtype=bool)
        for part in passes:
            inside |= (coords >= part.entry_m) & (coords <= part.exit_m)
        proj = (points[inside] - origin) @ axis
        half = ego_width_m / 2 + margin_m
        ped_zone = Interval(float(proj.min()) - half, float(proj.max()) + half)
        result.append(
            CrossingConflict(
                crossing_lane_id=lane.getID(),
                origin=(float(origin[0]), float(origin[1])),
                axis=(float(axis[0]), float(axis[1])),
                crossing_length_m=length,
                ego_zone=ego_zone,
                pedestrian_zone=ped_zone,
                width_m=float(lane.getWidth()),
                passes=tuple(passes),
                signal_links=tuple(
                    sorted(
                        (str(conn.getTLSID()), int(conn.getTLLinkIndex()))
                        for conns in edge.getIncoming().values()
                        for conn in conns
                        if conn.getTLSID()
                    )
                ),
            )
        )
    return tuple(result)


def conflict_geometry(scenario: Scenario, margin_m: float = DEFAULT_MARGIN_M) -> ConflictGeometry:
    """Every conflict zone of a scenario, from its network (:func:`compute_conflict_geometry`;
    tens of milliseconds, nothing remembered here). A run computes it once, in its
    world (:meth:`sumoshield.abstraction.binding.ShieldCache.world`), which hands
    it to the binding, the session and the recorder.

    Raises:
        ConfigError: As :func:`compute_conflict_geometry`.
    """
    return compute_conflict_geometry(scenario, margin_m)


def compute_conflict_geometry(
    scenario: Scenario, margin_m: float = DEFAULT_MARGIN_M
) -> ConflictGeometry:
    """Compute every conflict zone of a scenario from its network.

    Raises:
        ConfigError: If the ego's route meets no stream and no crossing, or a route
            is not drivable.
    """
    net = _read_net(scenario.network)
    ego_path = route_path(net, scenario.ego.route)
    ego_lanes = set(ego_path.lane_ids)
    in_lane: list[str] = []
    diverging: dict[str, float] = {}
    near_edges: dict[tuple[str, str | None], bool] = {}  # _near_edges' answers
    vehicles: list[VehicleConflict] = []
    persons = [f for f in scenario.flows if f.kind is RoadUserKind.PERSON]
    ego_line = _polyline(ego_path)
    for flow in scenario.flows:
        if flow.kind is not RoadUserKind.VEHICLE:
            continue
        part = _near_part(net, flow.route, ego_line, near_edges)
        if part is None:
            continue  # nowhere near the ego's route: no zone, never in its lanes
        cut = part != (0, len(flow.route))
        chains = route_chains(net, flow.route[part[0] : part[1]], flow.vclass)
        merge = None
        if any(set(ch.lane_ids) & ego_lanes for ch in chains):
            merge = merges_ahead(chains, ego_path, net)
            in_lane.append(flow.id)
            ego_reach = scenario.ego.width_m / 2 + margin_m
            for ch in chains:
                for lane, at in diverging_lanes(ego_path, ch):
                    if not _clear_of(net, lane, ego_line, ego_reach, flow.width_m, flow.length_m):
                        diverging[lane] = min(at, diverging.get(lane, at))
        top = flow.top_speed_mps
        stoppable = (
            top**2 / (2 * max(flow.decel_mps2, flow.emergency_decel_mps2))
            + top * scenario.decision_period_s
            + STOP_MARGIN_M
        )
        places = stream_conflict(
            flow.id, ego_path, scenario.ego.width_m, chains, flow.width_m, margin_m, stoppable,
            net, scenario.ego.length_m,
        )  # fmt: skip
        if merge is not None:
            if not places:
                raise merge_refusal(scenario, flow.id, merge, "it has no merge zone here")
            # Which place it merges at is not told apart: each may be held (sound).
            places = [dataclasses.replace(c, merges=True) for c in places]
        if cut:
            places = [_with_far_ends(net, c, flow.route, *part) for c in places]
        sensing = scenario.sensing_range_m
        vehicles.extend(
            dataclasses.replace(c, top_speed_mps=_top_speed(net, c, flow, sensing)) for c in places
        )
    crossings: tuple[CrossingConflict, ...] = ()
    if persons:
        size = max(max(f.length_m, f.width_m) for f in persons)
        crossings = crossing_conflicts(net, ego_path, scenario.ego.width_m, size, margin_m)
    zones = [c.ego_zone for c in vehicles] + [c.ego_zone for c in crossings]
    if not zones and in_lane:
        zones = [Interval(ego_path.length_m, ego_path.length_m)]  # only car following
    if not zones:
        raise ConfigError(
            f"The ego route {list(scenario.ego.route)} of scenario {scenario.source.name} "
            "meets no other road user's path."
        )
    hull = zones[0]
    for z in zones[1:]:
        hull = hull.hull(z)
    directions = _walking_directions(net, persons, crossings[0]) if crossings else ()
    near = _Near(crossings)
    clearance = _walk_clearance(net, persons, near) if crossings else ()
    reach = _walk_reach(net, persons, near) if crossings else ()
    stops = tuple(
        (tls, link, at)
        for lane_index, (tls, link) in _controlled(net, ego_path)
        for at in (ego_path.offsets_m[lane_index] + ego_path.lengths_m[lane_index],)
    )
    return ConflictGeometry(
        ego_path,
        hull,
        tuple(vehicles),
        crossings,
        directions,
        clearance,
        tuple(in_lane),
        tuple(sorted(diverging.items())),
        reach,
        stops,
    )


WALK_SAMPLE_M: Final[float] = 0.5
"""Sampling step along sidewalks for :meth:`ConflictGeometry.clearance`."""


def _points(shape: Any, step_m: float = WALK_SAMPLE_M, closed: bool = False) -> FloatArray:
    """Points every ``step_m`` along a polyline (a polygon's boundary if ``closed``)."""
    pts = np.asarray(shape, dtype=np.float64)
    if closed and len(pts) > 1:
        pts = np.vstack([pts, pts[:1]])
    out = [pts[:1]]
    for a, b in itertools.pairwise(pts):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / step_m)))
        t = np.linspace(0.0, 1.0, n + 1)[1:, None]
        out.append(a + t * (b - a))
    return np.vstack(out)


def _walk_parts(net: Any, route: tuple[str, ...]) -> list[tuple[Any, bool]] | None:
    """Every pedestrian lane a walk along ``route`` may set foot on, with whether it
    is an area (a walking area's polygon) rather than a centre line.

    Its route's sidewalks, and at each junction between two of its edges every
    walking area and crossing connected to theirs there (the junction's part of the
    pedestrian network: SUMO routes the walk through it, and no walk leaves it
    without taking the next route edge). None: not known (an edge without a
    pedestrian lane, two route edges without a junction in common).
    """
    lanes = []
    for eid in route:
        ped = [la for la in net.getEdge(eid).getLanes() if la.allows("pedestrian")]
        if not ped:
            return None
        lanes.append(ped)
    parts: list[tuple[Any, bool]] = [(la, False) for ped in lanes for la in ped]

    def neighbours(lane: Any) -> list[Any]:
        return [c.getToLane() for c in lane.getOutgoing()] + list(lane.getIncoming())

    def internal(lane: Any, node: str) -> bool:
        edge = lane.getEdge()
        return edge.getFunction() in ("walkingarea", "crossing") and (
            edge.getFromNode() is not None and edge.getFromNode().getID() == node
        )

    for i in range(len(route) - 1):
        a, b = net.getEdge(route[i]), net.getEdge(route[i + 1])
        common = {a.getFromNode().getID(), a.getToNode().getID()} & {
            b.getFromNode().getID(),
            b.getToNode().getID(),
        }
        if not common:
            return None
        for node in common:
            todo = [
                n for la in lanes[i] + lanes[i + 1] for n in neighbours(la) if internal(n, node)
            ]
            seen = {la.getID(): la for la in todo}
            while todo:
                for n in neighbours(todo.pop()):
                    if internal(n, node) and n.getID() not in seen:
                        seen[n.getID()] = n
                        todo.append(n)
            parts += [(la, la.getEdge().getFunction() == "walkingarea") for la in seen.values()]
    return parts


class _Near:
    """How near walkers on each pedestrian lane come to the crossings' regions,
    each worked out once per geometry: the walks of a demand share their lanes (a
    city's walker streams, hundreds of them, walk the same few sidewalks)."""

    def __init__(self, crossings: tuple[CrossingConflict, ...]) -> None:
        self.crossings = crossings
        self._parts: dict[tuple[str, bool, str, float], float] = {}
        self._sidewalks: dict[tuple[str, float], tuple[FloatArray, FloatArray]] = {}

    def part(self, lane: Any, area: bool, c: CrossingConflict, size_m: float) -> float:
        """How near a walker's centre on a pedestrian lane (a walking area's polygon
        if ``area``, else a centre line, the centre anywhere across the lane) comes
        to a crossing's region, less half a sample."""
        key = (str(lane.getID()), area, c.crossing_lane_id, size_m)
        if key not in self._parts:
            pts = _points(lane.getShape(), closed=area)
            d = pedestrian_distance(c, c.width_m, size_m, pts[:, 0], pts[:, 1])
            d = d if area else d - lane.getWidth() / 2
            self._parts[key] = float(np.min(d)) - WALK_SAMPLE_M / 2
        return self._parts[key]

    def sidewalk(self, lane: Any, size_m: float) -> tuple[FloatArray, FloatArray]:
        """Sample positions along a sidewalk, and from each how near a walker's centre
        anywhere across it comes to the nearest crossing's region (at least 0)."""
        key = (str(lane.getID()), size_m)
        if key not in self._sidewalks:
            path = LanePath((lane.getID(),), (0.0,), (lane.getLength(),), (lane.getWidth(),),
                            (tuple(tuple(p) for p in lane.getShape()),))  # fmt: skip
            coords, points = path.samples(WALK_SAMPLE_M)
            dist = np.min(
                [pedestrian_distance(c, c.width_m, size_m, points[:, 0], points[:, 1])
                 for c in self.crossings],
                axis=0,
            )  # fmt: skip
            self._sidewalks[key] = (coords, np.maximum(dist - lane.getWidth() / 2, 0.0))
        return self._sidewalks[key]


def _walk_reach(
    net: Any, persons: list[FlowSpec], near: _Near
) -> tuple[tuple[str, str, float], ...]:
    """Per pedestrian flow and conflict crossing, how near its walk comes to the
    crossing's region (0 if it may walk over it): :attr:`ConflictGeometry.walk_reach`."""
    out = []
    for flow in persons:
        parts = _walk_parts(net, flow.route)
        size = max(flow.length_m, flow.width_m)
        for c in near.crossings:
            if parts is None or any(la.getID() == c.crossing_lane_id for la, _ in parts):
                out.append((flow.id, c.crossing_lane_id, 0.0))
                continue
            least = min((near.part(lane, area, c, size) for lane, area in parts),
                        default=np.inf)  # fmt: skip
            out.append((flow.id, c.crossing_lane_id, max(least, 0.0)))
    return tuple(out)


def _walk_direction(net: Any, before: str, edge: str) -> int:
    """The direction a walk takes ``edge`` in after ``before``: +1 along it if it
    enters at its start (the node the two share), -1 if at its end, 0 if that is
    not known (they share both nodes, or none)."""
    e, b = net.getEdge(edge), net.getEdge(before)
    shared = {e.getFromNode().getID(), e.getToNode().getID()} & {
        b.getFromNode().getID(),
        b.getToNode().getID(),
    }
    if shared == {e.getFromNode().getID()}:
        return 1
    if shared == {e.getToNode().getID()}:
        return -1
    return 0


def _walk_clearance(
    net: Any, persons: list[FlowSpec], near: _Near
) -> tuple[tuple[str, str, int, tuple[float, ...], tuple[float, ...]], ...]:
    """:attr:`ConflictGeometry.walk_clearance`.

    The rest of a walk from a point of an edge is what lies ahead of it on that
    edge in the direction the walk takes it in (SUMO's walks go along or against
    an edge, whichever leads on), then every walking area and crossing of the
    junction it walks on through (:func:`_walk_parts`: the walk may take any of
    them), then the next edges likewise. A junction or edge not known (no
    pedestrian lane, no junction in common) counts as touching a region.
    """
    out: list[tuple[str, str, int, tuple[float, ...], tuple[float, ...]]] = []
    for flow in persons:
        size = max(flow.length_m, flow.width_m)
        route = flow.route
        rows = []
        tail = np.inf  # the rest of the walk from where it enters the edge after
        for k in range(len(route) - 1, 0, -1):
            if k < len(route) - 1:
                tail = min(tail, _junction_clearance(net, route[k], route[k + 1], near, size))
            lane = next((la for la in net.getEdge(route[k]).getLanes() if la.allows("pedestrian")),
                        None)  # fmt: skip
            if lane is None:
                tail = 0.0
                continue
            coords, dist = near.sidewalk(lane, size)  # anywhere across the sidewalk
            direction = _walk_direction(net, route[k - 1], route[k])
            if direction > 0:  # ahead: from each sample to the edge's end
                ahead = np.minimum.accumulate(dist[::-1])[::-1]
            elif direction < 0:  # ahead: from each sample back to the edge's start
                ahead = np.minimum.accumulate(dist)
            else:
                ahead = np.full_like(dist, dist.min())
            rest = np.minimum(ahead, tail)
            tail = float(rest[0] if direction > 0 else rest[-1] if direction < 0 else rest.min())
            rows.append(
                (flow.id, route[k], direction, tuple(float(c) for c in coords),
                 tuple(float(r) for r in rest))
            )  # fmt: skip
        out.extend(reversed(rows))
    return tuple(out)


def _junction_clearance(net: Any, edge: str, after: str, near: _Near, size_m: float) -> float:
    """How near a walker's centre may come to a conflict region on the junction
    between two consecutive edges of its walk (its walking areas and crossings,
    less half a sample); 0 if that junction is not known."""
    parts = _walk_parts(net, (edge, after))
    if parts is None:
        return 0.0
    least = np.inf
    for lane, area in parts:
        if lane.getEdge().getFunction() not in ("walkingarea", "crossing"):
            continue
        if any(lane.getID() == c.crossing_lane_id for c in near.crossings):
            return 0.0
        least = min([least, *(near.part(lane, area, c, size_m) for c in near.crossings)])
    return max(least, 0.0)


def _walking_directions(
    net: Any, persons: list[FlowSpec], crossing: CrossingConflict
) -> tuple[tuple[str, int], ...]:
    from sumolib.geomhelper import positionAtShapeOffset

    out = []
    for flow in persons:
        lane = next(
            (la for la in net.getEdge(flow.route[0]).getLanes() if la.allows("pedestrian")), None
        )
        if lane is None:
            continue
        pos = flow.depart_pos_m if flow.depart_pos_m is not None else 0.0
        x, y = positionAtShapeOffset(lane.getShape(), min(pos, lane.getLength()))
        along = crossing.crossing_coordinate(x, y)
        if along < crossing.pedestrian_zone.entry_m:
            out.append((flow.id, 1))
        elif along > crossing.pedestrian_zone.exit_m:
            out.append((flow.id, -1))
    return tuple(out)


def pedestrian_distance(
    crossing: CrossingConflict,
    width_m: float,
    size_m: float | np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
) -> np.ndarray:
    """Planar distance from pedestrians' centres to the conflict region.

    The region is the part of the crossing where a pedestrian's body can overlap
    the ego's lane: along the crossing axis the pedestrian zone widened by half a
    body, across it the crossing's width widened by half a body.
    """
    ox, oy = crossing.origin
    ax, ay = crossing.axis
    dx, dy = np.asarray(x) - ox, np.asarray(y) - oy
    along = dx * ax + dy * ay
    across = -dx * ay + dy * ax
    lo = crossing.pedestrian_zone.entry_m - size_m / 2
    hi = crossing.pedestrian_zone.exit_m + size_m / 2
    half = width_m / 2 + size_m / 2
    da = np.maximum(np.maximum(lo - along, along - hi), 0.0)
    dc = np.maximum(np.abs(across) - half, 0.0)
    return np.hypot(da, dc)


def nearest_crossing_distance(
    crossings: tuple[CrossingConflict, ...], size_m: float, x_m: float, y_m: float
) -> float:
    """A pedestrian's planar distance to the nearest conflict region of several crossings.

    Scalar maths (a few dozen pedestrians per step, where numpy's per-call cost
    dominates); :func:`pedestrian_distance` is the same for arrays.
    """
    q = math.inf
    for c in crossings:
        dx, dy = x_m - c.origin[0], y_m - c.origin[1]
        ax, ay = c.axis
        along, across = dx * ax + dy * ay, -dx * ay + dy * ax
        lo = c.pedestrian_zone.entry_m - size_m / 2
        hi = c.pedestrian_zone.exit_m + size_m / 2
        half = c.width_m / 2 + size_m / 2
        q = min(q, math.hypot(max(lo - along, along - hi, 0.0), max(abs(across) - half, 0.0)))
    return q
