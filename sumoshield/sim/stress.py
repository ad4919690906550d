"""Stress mode: drive the other road users at random within the game's bounds.

Instead of SUMO's polite drivers and walkers, each road user picks, at every
decision period and uniformly at random (seeded), one of the bang-bang choices of
its :class:`StressBounds` and holds it for the period:

* vehicles: full acceleration, keep speed, normal braking or emergency braking
  (weighted by :data:`VEHICLE_CHOICE_WEIGHTS`, so that they stay fast);
  each SUMO step ``v <- clamp(v + a * dt, 0, top_speed_mps)`` is applied with
  ``setSpeed`` and :data:`~sumoshield.sim.modes.STRESS_SPEED_MODE` (no SUMO
  check alters it, so they also ignore the ego and each other); a car of a
  stream that merges into the ego's lanes keeps SUMO's safe gap to the car
  ahead once it is in them (:data:`~sumoshield.sim.modes.IN_LANE_SPEED_MODE`:
  a follower of the ego is SUMO's driver, ``docs/soundness.md``); under
  ``right_of_way = "minor-green"`` they also yield to the ego as the shield
  assumes, at the edge of it: a vehicle of a stream that must yield, once it
  could stop before its zone, drives as fast as still lets it stop there until
  the yield ends (and SUMO's right-of-way check applies to its speed);
* pedestrians: stop, walk at the nominal speed, or run at the top speed
  (``person.setSpeed``; pedestrians change speed instantly in SUMO's striping
  model); on a crossing of the ego's route, under a ``keep-walking`` shield,
  the slowest choice is its least speed instead of a stop.

Turning back is NOT driven: libsumo has no way to reverse a walking stage in
place (``person.moveToXY`` with free placement moves the body but leaves SUMO's
walking state inconsistent: it walks off the network). :attr:`StressBounds.
may_turn_back` stays True, so the game must still assume it.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Final

import numpy as np

from sumoshield.sim.geometry import ConflictGeometry, VehicleConflict
from sumoshield.sim.modes import (
    IN_LANE_SPEED_MODE,
    STRESS_RUNS_RED_SPEED_MODE,
    STRESS_SPEED_MODE,
    STRESS_YIELD_SPEED_MODE,
)
from sumoshield.sim.scenario import FlowSpec, RightOfWay, RoadUserKind, Scenario
from sumoshield.sim.signals import SignalPlan, yield_until

WALK_RED_PARAM: Final = "junctionModel.jmDriveAfterRedTime"
WALK_RED_S: Final = 3600.0
"""Past the assumptions (``run_red``): walkers may step onto a crossing up to this
long into its red, i.e. at any time (SUMO's ``jmDriveAfterRedTime``)."""

YIELD_MARGIN_M: Final = 0.5
"""How far before where SUMO's drivers wait (its zone, or an internal waiting position
inside it) a yielding stress vehicle stops."""


@dataclass(frozen=True, slots=True)
class StressBounds:
    """The exact behaviour bounds of one flow's road users (shared with the game).

    Attributes:
        kind: Vehicle or person.
        top_speed_mps: Largest speed (``max_speed_mps * speed_factor_max``).
        min_speed_mps: Smallest speed (they never reverse along their path).
        accel_mps2: Largest acceleration (inf: instantaneous, pedestrians).
        decel_mps2: Normal braking.
        emergency_decel_mps2: Largest deceleration (inf for pedestrians).
        may_turn_back: Pedestrians may reverse direction (the game must assume so).
    """

    kind: RoadUserKind
    top_speed_mps: float
    min_speed_mps: float
    accel_mps2: float
    decel_mps2: float
    emergency_decel_mps2: float
    may_turn_back: bool

    @property
    def accelerations(self) -> tuple[float, ...]:
        """Vehicles' bang-bang choices, in m/s^2."""
        return (self.accel_mps2, 0.0, -self.decel_mps2, -self.emergency_decel_mps2)

    def speeds(self, nominal_mps: float, slowest_mps: float = 0.0) -> tuple[float, ...]:
        """Pedestrians' choices: stop (or the slowest allowed), walk, run."""
        return (slowest_mps, min(nominal_mps, self.top_speed_mps), self.top_speed_mps)


VEHICLE_CHOICE_WEIGHTS = (0.45, 0.35, 0.15, 0.05)
"""Probabilities of accelerate, keep, brake and emergency brake. Uniform choices
drift to standstill (braking is stronger than accelerating, and speeds clip at
0), which would make the stress test toothless; these keep vehicles near their
top speed while every bound is still exercised."""


def stress_bounds(flow: FlowSpec) -> StressBounds:
    """The bounds of a flow's road users, from the scenario's numbers."""
    is_person = flow.kind is RoadUserKind.PERSON
    return StressBounds(
        kind=flow.kind,
        top_speed_mps=flow.top_speed_mps,
        min_speed_mps=0.0,
        accel_mps2=flow.accel_mps2,
        decel_mps2=flow.decel_mps2,
        emergency_decel_mps2=flow.emergency_decel_mps2,
        may_turn_back=is_person,
    )


class StressDriver:
    """Drives the tracked road users of a :class:`SumoSession` (seeded).

    Its methods take the session's SUMO API (``ls``: the libsumo module or a TraCI
    connection, which have the same domain API), so it drives either backend.

    Args:
        scenario: The scenario (its seed seeds the choices).
        geometry: The conflict geometry (its crossings).
        walk_min_mps: The least speed of a pedestrian on a crossing (0: it may stop).
        run_red: Vehicles ignore red lights too, and walkers step onto red crossings
            (past the shield's assumptions).
    """

    def __init__(
        self,
        scenario: Scenario,
        geometry: ConflictGeometry,
        walk_min_mps: float = 0.0,
        run_red: bool = False,
    ) -> None:
        self._rng = np.random.default_rng([scenario.seed, 0x57E55])
        self._dt = scenario.step_length_s
        self._steps = scenario.steps_per_decision
        self._bounds = {f.id: stress_bounds(f) for f in scenario.flows}
        # A stream's vehicles no faster than SUMO's lane limits let them be near the
        # ego (VehicleConflict.top_speed_mps, at every place: the game's bound).
        for sid, places in geometry.by_stream().items():
            top = min(c.top_speed_mps for c in places)
            b = self._bounds[sid]
            self._bounds[sid] = dataclasses.replace(b, top_speed_mps=min(b.top_speed_mps, top))
        self._speed: dict[str, float] = {}
        self._choice: dict[str, float] = {}
        self._step = 0
        self.geometry = geometry
        self._walk_min = walk_min_mps
        self._mode = STRESS_RUNS_RED_SPEED_MODE if run_red else STRESS_SPEED_MODE
        if scenario.right_of_way is not RightOfWay.NONE and not run_red:
            # what the shield then assumes: they yield as SUMO's drivers do, to foes
            # approaching and to foes already in the junction
            self._mode = STRESS_YIELD_SPEED_MODE
        self._crossings = {c.crossing_lane_id for c in geometry.crossings}
        # Once in the ego's lanes a vehicle keeps SUMO's safe gap to the car ahead
        # (assumption 6: followers are SUMO's drivers), braking as hard as it likes
        # (a leader may brake at its emergencyDecel, assumption 5): a merging one,
        # and one of a crossing stream that joins the ego's lanes behind it
        # elsewhere (before, such a follower drove on at the stress driver's speed
        # into the waiting ego: on a random 3-lane grid, ego c289, both delays).
        # Right of way (assumption 14): the signal programs, set by the session.
        self.right_of_way = RightOfWay.NONE if run_red else scenario.right_of_way
        self.yielding = self.right_of_way is not RightOfWay.NONE
        self.plans: Mapping[str, SignalPlan] = {}
        self._yield_until: dict[tuple[str, int], float] = {}  # per vehicle and place
        # Per stream, its places at which it may have to yield (each with the ego's link).
        self._yield_links: dict[str, list[tuple[VehicleConflict, tuple[str, int] | None]]] = {}
        for c in geometry.vehicles:
            if c.signal_links or c.yields_to_ego:
                self._yield_links.setdefault(c.stream_id, []).append((c, geometry.ego_link(c)))
        self._ego_lanes = frozenset(geometry.ego_path.lane_ids)
        self._in_lane: set[str] = set()
        # Past the assumptions, walkers step onto crossings at red too (SUMO's
        # striping model reads their vType's jmDriveAfterRedTime; set once per type).
        self._walk_red = run_red
        self._red_types: set[str] = set()

    def on_depart(self, ls: Any, uid: str, flow: FlowSpec) -> None:
        """Take over a road user that just entered the network."""
        if flow.kind is RoadUserKind.VEHICLE:
            ls.vehicle.setSpeedMode(uid, int(self._mode))
            self._speed[uid] = float(ls.vehicle.getSpeed(uid))
        elif self._walk_red:
            vtype = str(ls.person.getTypeID(uid))
            if vtype not in self._red_types:
                ls.vehicletype.setParameter(vtype, WALK_RED_PARAM, str(WALK_RED_S))
                self._red_types.add(vtype)

    def _yield_cap(
        self, ls: Any, uid: str, flow: FlowSpec, bounds: StressBounds, time_s: float
    ) -> float:
        """The fastest a vehicle may go while it yields to the ego (assumption 14, at
        its edge): once it could stop before its zone while its stream had to yield,
        it drives as fast as still lets it stop there with its ``decel``, until the
        yield ends (inf: not yielding). At each place its stream may have to yield."""
        cap = math.inf
        for c, ego in self._yield_links.get(flow.id, ()):
            cap = min(cap, self._place_cap(ls, uid, c, ego, bounds, time_s))
        return cap

    def _place_cap(
        self,
        ls: Any,
        uid: str,
        c: VehicleConflict,
        ego: tuple[str, int] | None,
        bounds: StressBounds,
        time_s: float,
    ) -> float:
        """:meth:`_yield_cap` at one place."""
        key = (uid, c.place)
        until = yield_until(self.right_of_way, self.plans, c, ego, time_s)
        if until <= time_s:
            self._yield_until.pop(key, None)
            return math.inf
        d = c.dist_to_zone(ls.vehicle.getLaneID(uid), ls.vehicle.getLanePosition(uid))
        v = self._speed.get(uid, 0.0)
        b = bounds.decel_mps2
        if d is None or b <= 0:
            return math.inf
        room = d - c.wait_d_m - YIELD_MARGIN_M  # it stops where SUMO's drivers wait
        if self._yield_until.get(key, -math.inf) < until and room < v * v / (2 * b):
            return math.inf  # it cannot stop any more: it goes
        self._yield_until[key] = until
        return math.sqrt(2 * b * max(room, 0.0))

    def before_step(self, ls: Any, tracked: dict[str, FlowSpec], time_s: float) -> None:
        """Draw new choices at decision boundaries and apply this step's speeds."""
        new_period = self._step % self._steps == 0
        self._step += 1
        for uid in sorted(tracked):
            flow = tracked[uid]
            bounds = self._bounds[flow.id]
            if flow.kind is RoadUserKind.VEHICLE:
                if uid not in self._in_lane and ls.vehicle.getLaneID(uid) in self._ego_lanes:
                    self._in_lane.add(uid)
                    ls.vehicle.setSpeedMode(uid, int(IN_LANE_SPEED_MODE))
                if new_period or uid not in self._choice:
                    options = bounds.accelerations
                    pick = int(self._rng.choice(len(options), p=VEHICLE_CHOICE_WEIGHTS))
                    self._choice[uid] = options[pick]
                v = self._speed.get(uid, 0.0)
                if self.yielding:  # SUMO's right-of-way check may have slowed it
                    v = min(v, float(ls.vehicle.getSpeed(uid)))
                    self._speed[uid] = v
                v = min(max(v + self._choice[uid] * self._dt, bounds.min_speed_mps),
                        bounds.top_speed_mps)  # fmt: skip
                if self.yielding:
                    v = min(v, self._yield_cap(ls, uid, flow, bounds, time_s))
                self._speed[uid] = v
                ls.vehicle.setSpeed(uid, v)
            elif new_period or uid not in self._choice:
                slowest = 0.0
                if self._walk_min > 0 and ls.person.getLaneID(uid) in self._crossings:
                    slowest = self._walk_min
                options = bounds.speeds(flow.max_speed_mps, slowest)
                speed = options[int(self._rng.integers(len(options)))]
                self._choice[uid] = speed
                ls.person.setSpeed(uid, speed)
        for uid in [u for u in self._speed if u not in tracked]:
            del self._speed[uid]
            self._choice.pop(uid, None)
            self._in_lane.discard(uid)
            for key in [k for k in self._yield_until if k[0] == uid]:
                del self._yield_until[key]
