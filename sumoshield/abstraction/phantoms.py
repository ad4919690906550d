"""Phantoms: the cells where a road user not seen yet may be.

A road user that is not in the shield's view may still exist: it appeared
after the observation the shield has. It can appear in two ways, and the
traffic shield covers both with phantoms (at every age up to the delay):

* **at the edge of the sensing range**: it drives or walks in from beyond the
  scenario's ``sensing_range_m``. The game's tracked distance is at most the
  sensing range (:func:`sumoshield.abstraction.derive.derive` checks it), so it
  is then in the game's open cell beyond the tracked distance, at any speed;
* **where SUMO inserts it**: every insertion position of the demand inside the
  sensing range (a flow's ``depart_pos_m`` on its first edge, or SUMO's default
  insertion at the start of it), at any speed SUMO may insert it with
  (``departSpeed="max"``: anything up to the top speed; a demand stream's
  ``departSpeed``, SUMO's default 0, bounds it). A demand stream
  inserted anywhere on its first edge (``departPos="random"`` ...) has phantoms
  at every distance of that stretch inside the sensing range. A flow inserted
  inside its conflict zone cannot be covered and is refused.

**Per stream.** The composed shield keeps one zone per crossing vehicle stream
(:mod:`sumoshield.abstraction.occupancy`), and a vehicle not seen yet belongs to
a stream of the demand, so each zone gets only its own stream's phantoms
(:attr:`Phantoms.streams`): its insertion cells, and the cells beyond the
tracked distance only if its route reaches beyond the sensing range (``d`` at
the start of its first edge, plus the largest jump of ``d`` at a lane change,
more than the range). A stream whose route starts inside the range is seen
from its insertion on: ``d`` only decreases along a route, up to those jumps.
Before, every zone got the union over all streams, so a stream inserted 40 m
before its zone put a phantom 40 m before every other zone too.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sumoshield.abstraction.derive import SumoGame
from sumoshield.errors import ConfigError
from sumoshield.sim.geometry import VehicleConflict, nearest_crossing_distance, read_net
from sumoshield.sim.scenario import FlowSpec, RoadUserKind


@dataclass(frozen=True, slots=True)
class Phantoms:
    """Where a road user not seen yet may have been, ``j <= k`` steps ago.

    Attributes:
        edge: The open cells beyond the tracked distance. Every state there has a
            predecessor there (farther away), so what it reaches in ``j`` steps it
            reaches in ``k``: querying them at age ``k`` covers every ``j <= k``.
        inserted: Insertion cells inside the tracked distance: queried at every age.
        streams: Per crossing vehicle stream, the cells its own road users not
            seen yet may be in (the edge cells only if its route reaches beyond
            the sensing range; its own insertion cells). Their union is within
            ``edge + inserted``.
        walkers: Per crossing (lane id), per pedestrian stream whose walk may
            take it over that crossing, the cells of its insertion positions by
            their distance to that crossing's region (not the nearest crossing's):
            for the composed shield, which reads the demand's schedule. Each may
            occupy no more than ``edge + inserted`` do (its cells are of distances
            at least as large, and occupancy times are monotone in the distance).
    """

    edge: tuple[int, ...]
    inserted: tuple[int, ...]
    streams: Mapping[str, tuple[int, ...]] = field(default_factory=dict, hash=False)
    walkers: Mapping[str, Mapping[str, tuple[int, ...]]] = field(default_factory=dict, hash=False)


def phantom_cells(game: SumoGame, scheduled: bool = False) -> Phantoms:
    """Cells where a road user of the game's kind not seen yet may be.

    ``scheduled``: for a shield that reads the demand's schedule (the composed
    shield, assumption 15), a stream of explicit vehicles may be inserted inside
    its zone: its phantoms there appear no earlier than its next departure.
    """
    streams: dict[str, set[int]] = {}
    if game.params.vehicle is not None:
        demand = game.scenario.demand
        timed = frozenset(demand.schedule(game.scenario.begin_s) if scheduled and demand else ())
        edge, inserted = _vehicle_phantoms(game, streams, timed)
    else:
        edge, inserted = _pedestrian_phantoms(game)
    walkers = _walker_phantoms(game) if scheduled and game.params.pedestrian else {}
    return Phantoms(
        tuple(sorted(edge)),
        tuple(sorted(inserted - edge)),
        {sid: tuple(sorted(cells)) for sid, cells in streams.items()},
        walkers,
    )


def insertion_front_m(flow: FlowSpec) -> float:
    """Where a flow's road users' fronts are at insertion, on the first edge.

    SUMO's default ``departPos="base"`` puts a vehicle's back at the start of the
    lane (its front at its length); the larger of the two is the nearer to the zone.
    """
    if flow.depart_pos_m is not None:
        return max(flow.depart_pos_m, 0.0)
    return flow.length_m


def insertion_span_m(flow: FlowSpec) -> tuple[float, float]:
    """The stretch of the first edge where a flow's fronts can be at insertion."""
    lo = insertion_front_m(flow)
    hi = flow.depart_pos_max_m if flow.depart_pos_max_m is not None else lo
    return lo, max(lo, hi)


def _vehicle_phantoms(
    game: SumoGame, streams: dict[str, set[int]], timed: frozenset[str] = frozenset()
) -> tuple[set[int], set[int]]:
    """The kind's edge and insertion cells; each stream's own into ``streams``
    (``timed``: the streams with a schedule, which may be inserted in their zone)."""
    axis = game.params.vehicle
    assert axis is not None
    top = (axis.n_d - 1) * axis.n_v
    edge = set(range(top, top + axis.n_v))  # entering from beyond the tracked distance
    cells: set[int] = set()
    places = game.geometry.by_stream()
    for flow in game.scenario.flows:
        if flow.kind is not RoadUserKind.VEHICLE:
            continue
        for conflict in places.get(flow.id, ()):
            own = _stream_phantoms(game, flow, conflict, edge, streams, flow.id in timed)
            cells |= own - edge
    return edge, cells


def _stream_phantoms(
    game: SumoGame,
    flow: FlowSpec,
    conflict: VehicleConflict,
    edge: set[int],
    streams: dict[str, set[int]],
    timed: bool = False,
) -> set[int]:
    """The phantom cells of one stream at one place (its conflict's key in ``streams``;
    ``timed``: it has a schedule, so it may be inserted inside its zone)."""
    axis = game.params.vehicle
    assert axis is not None
    sensing = game.scenario.sensing_range_m
    own = streams.setdefault(conflict.key, set())
    start = conflict.dist_to_zone(f"{flow.route[0]}_0", 0.0)
    if start is None or start + conflict.jump_m > sensing:
        own.update(edge)  # it may be unseen beyond the range, and come in
    lo, hi = insertion_span_m(flow)
    far = conflict.dist_to_zone(f"{flow.route[0]}_0", lo)
    d = conflict.dist_to_zone(f"{flow.route[0]}_0", hi)  # the nearest to the zone
    if far is None or d is None or d > sensing:
        own.update(edge)  # not seen where it is inserted: it enters through the edge
        return set()
    if far < -(conflict.zone_length_m + flow.length_m):
        return set()  # inserted past its zone: never a threat
    if d <= 0.0 and not timed:
        demand = game.scenario.demand
        if flow.from_demand and demand is not None:
            first = next(s.first for s in demand.streams if s.id == flow.id)
            raise ConfigError(
                f"The 'departPos' of the {first} puts it inside its conflict zone with the "
                f"ego ({d:.1f} m to its entry; scenario {game.scenario.source.name}): the "
                "shield cannot cover a road user that may appear there at any moment (a "
                "<flow>'s; the composed shield covers a <vehicle> from its depart on). "
                "Insert it before the zone."
            )
        raise ConfigError(
            f"The 'flows.depart_pos_m' parameter of scenario {game.scenario.source.name} "
            f"puts flow {flow.id!r} inside its conflict zone ({d:.1f} m to its entry); "
            "the shield cannot cover a road user that appears there. Insert it before "
            "the zone."
        )
    near_row = int(axis.cell(np.array(d), np.array(0.0))) // axis.n_v
    far_row = int(axis.cell(np.array(min(far, sensing)), np.array(0.0))) // axis.n_v
    speeds = axis.n_v  # any speed up to the top, unless the demand says less
    if flow.depart_speed_max_mps is not None:
        speeds = int(axis.speed_cell(np.array(flow.depart_speed_max_mps))) + 1
    for row in range(near_row, far_row + 1):
        own.update(range(row * axis.n_v, row * axis.n_v + speeds))
    return own


def _insertion_points(net: Any, flow: FlowSpec) -> tuple[list[tuple[float, float]], float, float]:
    """Where on its first edge's sidewalk a pedestrian flow's walkers are inserted
    (samples), the sidewalk's half width and half the gap between two samples."""
    from sumolib.geomhelper import positionAtShapeOffset

    first = net.getEdge(flow.route[0])
    lane = next(la for la in first.getLanes() if la.allows("pedestrian"))
    lo = flow.depart_pos_m if flow.depart_pos_m is not None else 0.0
    hi = flow.depart_pos_max_m if flow.depart_pos_max_m is not None else lo
    n = max(2, int((hi - lo) / 0.25) + 2)
    half_gap = (max(lo, hi) - lo) / (n - 1) / 2  # between two samples
    points = [
        positionAtShapeOffset(lane.getShape(), min(float(pos), lane.getLength()))
        for pos in np.linspace(lo, max(lo, hi), n)
    ]
    return points, lane.getWidth() / 2, half_gap


def _walker_phantoms(game: SumoGame) -> dict[str, dict[str, tuple[int, ...]]]:
    """:attr:`Phantoms.walkers`: per crossing, per pedestrian stream that may walk
    over it (its walk comes within ``2 J`` of the region:
    :attr:`~sumoshield.sim.geometry.ConflictGeometry.walk_reach`, as
    :meth:`KindOccupancy.user_times` skips the others), its insertion cells."""
    axis = game.params.pedestrian
    assert axis is not None
    net = read_net(game.scenario.network)
    reach = {(f, k): near for f, k, near in game.geometry.walk_reach}
    out: dict[str, dict[str, tuple[int, ...]]] = {}
    for flow in game.scenario.flows:
        if flow.kind is not RoadUserKind.PERSON:
            continue
        points, half_width, half_gap = _insertion_points(net, flow)
        size = max(flow.length_m, flow.width_m)
        for c in game.geometry.crossings:
            key = c.crossing_lane_id
            if axis.route_following and reach.get((flow.id, key), 0.0) > 2 * axis.displacement_m:
                continue  # its walk keeps clear of this crossing
            cells = set()
            for x, y in points:
                centre = nearest_crossing_distance((c,), size, x, y)
                if centre > game.scenario.sensing_range_m:
                    continue
                nearest = max(0.0, centre - half_width - half_gap)
                cells.add(axis.cells_of(nearest)[0])
            if cells:
                out.setdefault(key, {})[flow.id] = tuple(sorted(cells))
    return out


def _pedestrian_phantoms(game: SumoGame) -> tuple[set[int], set[int]]:
    axis = game.params.pedestrian
    assert axis is not None
    net = read_net(game.scenario.network)  # the geometry's (its normal edges' lanes are alike)
    edge = {axis.n_states - 1}  # walking in from beyond the tracked distance
    cells: set[int] = set()
    for flow in game.scenario.flows:
        if flow.kind is not RoadUserKind.PERSON:
            continue
        points, half_width, half_gap = _insertion_points(net, flow)
        size = max(flow.length_m, flow.width_m)
        for x, y in points:
            centre = nearest_crossing_distance(game.geometry.crossings, size, x, y)
            if centre > game.scenario.sensing_range_m:
                continue
            # Anywhere across the sidewalk's width: take the nearest point to the region.
            nearest = max(0.0, centre - half_width - half_gap)
            cells.add(axis.cells_of(nearest)[0])  # the nearest cell its smooth coordinate may be in
    return edge, cells
