"""Road users' occupancy over time, per conflict zone: what the composed shield reads.

A :class:`KindOccupancy` holds, for one kind of road user, the occupancy times
(:func:`sumoshield.games.occupancy.occupancy_times`) of every cell of its
game's other part, the phantoms' (road users not seen yet), and maps an
observed road user to the conflict zones of the ego's route it may occupy and
when. The ego's part of the game is not used: the ego's own state is known
exactly (ego-exact), so the ego's plans are simulated as SUMO will drive them
(:mod:`sumoshield.runtime.commitment`).

Zones are per conflict, not one hull: a crossing vehicle stream meets the ego
in its own zone at each place it meets it (its :class:`~sumoshield.sim.geometry.
VehicleConflict`'s ``ego_zone``, one per place), a crossing in its own; between
two junctions the ego is in none.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from functools import cached_property

from sumoshield.abstraction.derive import SumoGame
from sumoshield.abstraction.phantoms import Phantoms
from sumoshield.games.longitudinal import LongitudinalParams
from sumoshield.games.occupancy import (
    VehicleBounds,
    VehicleWindows,
    appearing,
    occupancy_times,
    passing_times,
    shift,
    upward,
)
from sumoshield.sim.geometry import ConflictGeometry, CrossingConflict, nearest_crossing_distance
from sumoshield.sim.scenario import RoadUserKind
from sumoshield.sim.snapshot import RoadUser


@dataclass(frozen=True, slots=True)
class EgoZone:
    """One conflict zone on the ego's path.

    Attributes:
        key: The crossing vehicle stream's at one place (its conflict's
            :attr:`~sumoshield.sim.geometry.VehicleConflict.key`), or the
            crossing's lane id.
        kind: Who the ego meets there.
        entry_m: Ego front path coordinate at which its body may first touch the zone.
        exit_m: Ego front path coordinate from which its back has left it.
    """

    key: str
    kind: RoadUserKind
    entry_m: float
    exit_m: float


def ego_zones(geometry: ConflictGeometry, ego_length_m: float) -> tuple[EgoZone, ...]:
    """Every conflict zone of the ego's route, ordered along it."""
    zones = [
        EgoZone(c.key, RoadUserKind.VEHICLE, c.ego_zone.entry_m,
                c.ego_zone.exit_m + ego_length_m)
        for c in geometry.vehicles
    ] + [
        EgoZone(c.crossing_lane_id, RoadUserKind.PERSON, zone.entry_m,
                zone.exit_m + ego_length_m)
        for c in geometry.crossings
        for zone in c.ego_zones  # one per pass: the same crossing, the same walkers
    ]  # fmt: skip
    return tuple(sorted(zones, key=lambda z: (z.entry_m, z.key)))


def tracked_to_the_range(game: SumoGame) -> SumoGame:
    """A pedestrian game tracked as far as walkers are seen, for the composed shield.

    The view holds every walker within the sensing range of the nearest crossing's
    region (250 m by default), but the spec's pedestrian game tracks the smooth
    coordinate only to ``pedestrian_max_distance_m`` (30 m: the per-kind tables
    are products with the ego's states). Its last cell stands for every walker
    farther out, as if it were at that distance, so a walker seen 40 m away, and a
    phantom walking in from beyond the range, were taken to be 30 m away. The
    composed shield's game is one-dimensional: tracked to the range (less ``J``,
    the smooth coordinate's allowance; whole cells), its last cell is where a
    walker not seen may be. Vehicles are tracked as far as they are seen already.
    """
    axis = game.params.pedestrian
    if axis is None:
        return game
    step = axis.distance_step_m
    far = math.floor((game.scenario.sensing_range_m - axis.displacement_m) / step + 1e-9) * step
    if far <= axis.max_distance_m:
        return game
    params = dataclasses.replace(
        game.params, pedestrian=dataclasses.replace(axis, max_distance_m=far)
    )
    return dataclasses.replace(game, params=params)


def near_jump(geometry: ConflictGeometry) -> float:
    """The largest jump of ``d`` the composed shield's vehicle moves must allow."""
    return _largest_cm(c.near_jump_m for c in geometry.vehicles)


def drop(geometry: ConflictGeometry) -> float:
    """The largest drop of ``d`` besides driving the composed shield's vehicle moves
    must allow (:attr:`~sumoshield.sim.geometry.VehicleConflict.drop_m`)."""
    return _largest_cm(c.drop_m for c in geometry.vehicles)


def _largest_cm(values: Iterable[float]) -> float:
    """The largest of ``values`` (0 if none), rounded up to a centimetre."""
    return math.ceil(max(values, default=0.0) * 100) / 100


@dataclass(frozen=True, eq=False)
class KindOccupancy:
    """Occupancy times of one kind's game, bound to a scenario.

    Attributes:
        kind: Vehicles or pedestrians.
        game: The game (its other part's cells and moves; the scenario's geometry).
        phantoms: Cells of road users not seen yet.
        times: Per other cell (and the passed state, last), its occupancy times.
    """

    kind: RoadUserKind
    game: SumoGame
    phantoms: Phantoms
    times: tuple[int, ...]
    _phantom: dict[tuple[int, str | None] | tuple[int, str | None, str], int] = field(
        default_factory=dict
    )
    _walkers: dict[tuple[int, str, str], tuple[tuple[str, int], ...]] = field(default_factory=dict)
    _walks: dict[str, tuple[CrossingConflict, ...]] = field(default_factory=dict)

    @staticmethod
    def build(game: SumoGame, phantoms: Phantoms) -> KindOccupancy:
        """Occupancy times of every cell of the game's other part.

        Vehicles move with the jumps of ``d`` only where they may no longer stop
        before their zone (:attr:`~sumoshield.sim.geometry.VehicleConflict.
        near_jump_m`): farther out a vehicle that is farther than mapped occupies
        a subset of what the mapped one may (``docs/soundness.md``). A jump is up
        (the vehicle commits to a way with a later zone); ``d`` drops besides
        driving only by the lanes' differences in length (:func:`drop`), so a
        vehicle, or a phantom, comes no nearer than it drives.
        """
        p = game.params
        if p.vehicle is not None:
            axis = dataclasses.replace(p.vehicle, jump_m=near_jump(game.geometry))
            down = drop(game.geometry)
            moves = axis.moves(-axis.decel_mps2, axis.accel_mps2, p.timing, drop_m=down)
            occupying = axis.occupying(p.timing, drop_m=down)
        else:
            assert p.pedestrian is not None
            moves, occupying = p.pedestrian.moves(p.timing), p.pedestrian.occupying(p.timing)
        times = occupancy_times(moves, occupying)
        return KindOccupancy(game.kind, game, phantoms, tuple(times))

    @property
    def params(self) -> LongitudinalParams:
        """The game's parameters (what the recorder reads)."""
        return self.game.params

    @cached_property
    def _reach(self) -> dict[tuple[str, str], float]:
        """:attr:`~sumoshield.sim.geometry.ConflictGeometry.walk_reach` as a lookup."""
        return {(f, k): near for f, k, near in self.game.geometry.walk_reach}

    def _walked_by(self, stream: str) -> tuple[CrossingConflict, ...]:
        """The crossings a pedestrian of ``stream`` may occupy: every one, but under
        ``route-following`` not those its walk keeps more than ``2 J`` clear of
        (:attr:`_reach`; it never walks over them). Worked out once per stream."""
        crossings = self._walks.get(stream)
        if crossings is None:
            axis = self.game.params.pedestrian
            assert axis is not None
            crossings = self._walks[stream] = tuple(
                c
                for c in self.game.geometry.crossings
                if not axis.route_following
                or self._reach.get((stream, c.crossing_lane_id), 0.0) <= 2 * axis.displacement_m
            )
        return crossings

    @cached_property
    def _windows(self) -> VehicleWindows:
        """What an observed vehicle itself may do, under the bounds of the moves
        :meth:`build` makes."""
        p = self.game.params
        axis = p.vehicle
        assert axis is not None
        bounds = VehicleBounds(
            accel_mps2=axis.accel_mps2,
            decel_mps2=axis.decel_mps2,
            top_mps=axis.max_speed_mps,
            extent_m=axis.extent_m,
            drop_m=drop(self.game.geometry),
            jump_m=near_jump(self.game.geometry),
            step_s=p.timing.step_s,
            steps=p.timing.steps,
        )
        return VehicleWindows.build(bounds)

    @cached_property
    def _merging(self) -> frozenset[str]:
        """Streams that merge into the ego's lanes ahead of it (their occupancy is
        upward closed: :attr:`~sumoshield.sim.geometry.VehicleConflict.merges`)."""
        return frozenset(c.key for c in self.game.geometry.vehicles if c.merges)

    @cached_property
    def everything(self) -> int:
        """Occupancy times of a road user that may be in any cell (nothing known)."""
        out = 0
        for t in self.times:
            out |= t
        return out

    def phantom(self, age: int, stream: str | None = None) -> int:
        """A road user not seen yet, in a frame ``age`` periods old: in any phantom
        cell, appearing then or at any later time (:func:`appearing`).

        ``stream``: one of that crossing vehicle stream's (its zone's own phantoms,
        :attr:`~sumoshield.abstraction.phantoms.Phantoms.streams`); None, or a
        stream without its own: any of the kind's.
        """
        own = None if stream is None else self.phantoms.streams.get(stream)
        key = (age, None if own is None else stream)
        if key not in self._phantom:
            cells = (*self.phantoms.edge, *self.phantoms.inserted) if own is None else own
            o = 0
            for c in cells:
                o |= self.times[c]
            self._phantom[key] = appearing(o, age)
        return self._phantom[key]

    def phantom_entering(self, age: int, stream: str) -> int | None:
        """Of a stream's own phantoms, those entering through the sensing range's
        edge (not inserted by SUMO in view); None if the stream has no own."""
        own = self.phantoms.streams.get(stream)
        if own is None:
            return None
        key = (age, stream, "edge")
        if key not in self._phantom:
            edge = set(self.phantoms.edge)
            o = 0
            for c in own:
                if c in edge:
                    o |= self.times[c]
            self._phantom[key] = appearing(o, age)
        return self._phantom[key]

    def phantom_edge(self, age: int) -> int:
        """Of the kind's phantoms, those walking or driving in from beyond the
        tracked distance only (appearing then or later)."""
        key = (age, None, "edge")
        if key not in self._phantom:
            o = 0
            for c in self.phantoms.edge:
                o |= self.times[c]
            self._phantom[key] = appearing(o, age)
        return self._phantom[key]

    def walker_phantoms(self, age: int, crossing: str) -> tuple[tuple[str, int], ...]:
        """Per pedestrian stream that may walk over ``crossing``, its walkers not
        seen yet, inserted by then (:attr:`~sumoshield.abstraction.phantoms.Phantoms.walkers`;
        appearing then or later)."""
        key = (age, crossing, "walkers")
        if key not in self._walkers:
            out = []
            for sid, cells in self.phantoms.walkers.get(crossing, {}).items():
                o = 0
                for c in cells:
                    o |= self.times[c]
                out.append((sid, appearing(o, age)))
            self._walkers[key] = tuple(out)
        return self._walkers[key]

    def crossings_walked(self, user: RoadUser, directions: dict[str, int]) -> list[str]:
        """Crossings a pedestrian has walked over, given the direction it was seen
        walking on each (``directions``, updated here while it is on one).

        Walked over: its body more than ``2 J`` past the conflict region in that
        direction (SUMO may report it ``J`` off), on the crossing or beyond it.
        Under either pedestrian assumption its progress along its route never
        decreases beyond that, and the rest of its route does not cross that
        crossing again (one crossing of each crossing per route, as the bundled
        and generated routes have), so it never comes back into the region.
        """
        axis = self.game.params.pedestrian
        if axis is None:
            return []
        out = []
        margin = 2 * axis.displacement_m
        for c in self.game.geometry.crossings:
            key = c.crossing_lane_id
            if user.edge_id == c.crossing_edge_id:
                directions[key] = c.axial_direction(user.angle_deg)
            if key not in directions:
                continue
            coord = c.crossing_coordinate(user.x_m, user.y_m)
            half = user.length_m / 2
            if directions[key] > 0:
                past = coord - half > c.pedestrian_zone.exit_m + margin
            else:
                past = coord + half < c.pedestrian_zone.entry_m - margin
            if past:
                out.append(key)
        return out

    @property
    def keep_walking_mps(self) -> float:
        """The ``keep-walking`` pedestrians' least speed on a crossing (0: not assumed)."""
        axis = self.game.params.pedestrian
        return 0.0 if axis is None else axis.keep_walking_mps

    @staticmethod
    def walked(c: CrossingConflict, user: RoadUser) -> float:
        """A pedestrian's coordinate along a crossing in the direction it walks."""
        return c.axial_direction(user.angle_deg) * c.crossing_coordinate(user.x_m, user.y_m)

    def keeping_on(self, c: CrossingConflict, user: RoadUser) -> int:
        """``keep-walking``: when a pedestrian seen on crossing ``c`` may occupy its
        region (from the observation; :func:`passing_times`).

        Its coordinate in its walking direction ``u`` is within ``J`` of a smooth one
        that grows at ``[v_min, v_max]``, so it is within ``2 J`` of ``u`` moved on
        at those speeds; its body (half a largest dimension each side) overlaps the
        region ``[entry, exit]`` (along the axis; across it, the crossing is no
        wider than the region) iff it reaches it.
        """
        axis = self.game.params.pedestrian
        assert axis is not None
        d = c.axial_direction(user.angle_deg)
        u = d * c.crossing_coordinate(user.x_m, user.y_m)
        lo, hi = c.pedestrian_zone.entry_m, c.pedestrian_zone.exit_m
        start, end = (lo, hi) if d > 0 else (-hi, -lo)
        slack = user.length_m / 2 + 2 * axis.displacement_m
        return passing_times(
            start - slack - u, end + slack - u, axis.keep_walking_mps, axis.max_speed_mps,
            self.game.params.timing.period_s,
        )  # fmt: skip

    def user_times(
        self,
        user: RoadUser,
        age: int,
        skip: frozenset[str] = frozenset(),
        stopped: frozenset[str] = frozenset(),
    ) -> list[tuple[str, int]]:
        """Per zone key, when a road user observed ``age`` periods ago may occupy it
        (``skip``: crossings it has walked over; ``stopped``: crossings on which it
        was seen breaking ``keep-walking``, so that only ``route-following`` holds).

        A route-following pedestrian whose walk keeps more than ``2 J`` from a
        crossing's region (it never walks over that crossing:
        :attr:`~sumoshield.sim.geometry.ConflictGeometry.walk_reach`) never occupies it.
        """
        game = self.game
        if self.kind is RoadUserKind.VEHICLE:
            axis = game.params.vehicle
            assert axis is not None
            if user.dist_to_zone_m == math.inf:  # its lanes never meet the ego from here
                return []
            cell = axis.cell_of(user.dist_to_zone_m, user.speed_mps)
            # The cell's times less what the point itself cannot do (both sound).
            times = self.times[cell] & self._windows.window(user.dist_to_zone_m, user.speed_mps)
            if user.stream_id in self._merging:
                # Once it may be in the zone it may stay there, or stop just past it
                # (out of the zone but not yet seen in the ego's lane), until it is
                # seen past it: closed upward before the delay, which may have
                # taken it out of the zone.
                times = upward(times)
            return [(user.stream_id, shift(times, age))]
        axis_p = game.params.pedestrian
        assert axis_p is not None
        if axis_p.route_following and game.walked_past(user):
            return []
        out = []
        for c in self._walked_by(user.stream_id):
            if c.crossing_lane_id in skip:
                continue
            if (axis_p.keep_walking_mps > 0 and user.edge_id == c.crossing_edge_id
                    and c.crossing_lane_id not in stopped):  # fmt: skip
                out.append((c.crossing_lane_id, shift(self.keeping_on(c, user), age)))
                continue
            q = nearest_crossing_distance((c,), user.length_m, user.x_m, user.y_m)
            # The nearest cell its smooth coordinate may be in: occupancy times are
            # monotone in the distance (a nearer pedestrian may do all a farther one may).
            cell = axis_p.nearest_cell_of(q)
            out.append((c.crossing_lane_id, shift(self.times[cell], age)))
        return out
