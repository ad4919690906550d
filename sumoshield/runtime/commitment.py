"""The composed traffic shield: allow an action only if a safe commitment starts with it.

Every road user around the ego is in a game of its own kind (crossing vehicles,
pedestrians on crossings, the car ahead). Intersecting what each game's own
strategy allows is not a sound composition (it can run empty; measured). This
shield composes them through *commitments* (``docs/soundness.md``,
:mod:`sumoshield.games.occupancy`):

* a commitment is a plan of the ego fixed from now on: the candidate action for
  the next period, then ``X`` (keep speed, or accelerate) until the ego's back
  has left a *release point* (the end of a cluster of conflict zones ahead),
  then braking (``D``) to a standstill; or the candidate action and braking at
  once. Its trajectory is what SUMO will do (the harness sets the ego's speed
  exactly, step by step), so its occupancy of every conflict zone is known;
* against the crossing road users of a zone, a plan is safe iff its occupancy
  periods miss every period in which one of them (seen, ``age`` periods old,
  or a phantom not seen yet) may occupy the zone;
* against the car ahead, a plan is safe iff the ego's front stays behind the
  leader's back at every SUMO step even if the leader, from its observed
  state ``age`` periods ago, brakes as hard as it can (its ``emergencyDecel``):
  no leader trajectory is behind that one, and it is the worst case at every
  instant at once (the RSS argument, with the delay as the response time);
* an action is allowed iff some plan that starts with it is safe against all.

If a plan was safe at one step, its remainder is safe at the next (what the road
users may do only shrinks as they are seen again; phantoms are upward closed;
the leader's worst case is the same trajectory), so its next action is allowed:
the allowed set does not run empty while the assumptions hold. New road users
that the phantoms do not cover (a vehicle cutting into the ego's lane ahead)
can still empty it; such a step is counted, and the ego's fail-safe brakes.
"""

from __future__ import annotations

import bisect
import math
import time
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from sumoshield.abstraction.binding import BoundShield
from sumoshield.abstraction.occupancy import EgoZone, KindOccupancy, ego_zones
from sumoshield.games.occupancy import FULL, HORIZON, shift
from sumoshield.runtime.delay import DelayedView
from sumoshield.runtime.traffic import Assessment, Verdict
from sumoshield.sim.scenario import PedestrianSignals, RightOfWay, RoadUserKind
from sumoshield.sim.signals import SignalPlan, held_until, yield_until
from sumoshield.sim.snapshot import RoadUser

EPS_M = 1e-6
"""Slack on every position comparison: a boundary counts as touching."""

YIELD_REACTION_S = 0.2
"""How much later than the ego's plan a yielding SUMO driver may react to it: it
decides on the ego's approach of the step before (two 0.1 s steps)."""

WAIT_SLACK_M = 0.25
"""How far past where it waits a yielding vehicle may be seen (SUMO stops it at
the waiting position to within a step's travel at a crawl); half the zone's margin
(``DEFAULT_MARGIN_M``)."""

KEEP_AT_MOST = 64
"""How many entries each computation the shield keeps between decisions holds
(:meth:`CommitmentShield._cruise`, :meth:`~CommitmentShield._braked_plans`,
:meth:`~CommitmentShield._braked`: ~10 MB in all at most); full, it starts again."""

LEADER_GAP_M = 0.25
"""The least gap kept to the leader's worst-case back (SUMO reports a collision
at a negative gap; ``--collision.mingap-factor 0``)."""


@dataclass(frozen=True, slots=True)
class Leader:
    """A vehicle ahead of the ego on its lanes, as observed ``age`` periods ago."""

    back_m: float
    speed_mps: float
    age: int


@dataclass(frozen=True, slots=True)
class Plans:
    """Candidate commitments and their simulated trajectories.

    Attributes:
        first: Per plan, the index of its first action.
        fronts: ``(plans, steps + 1)``: the ego's front path coordinate at every
            SUMO step from now (index 0: now).
        settled: Per plan, the ego is at a standstill for good by the last step.
        zone_bits: Per zone span, :meth:`CommitmentShield.zone_times` (a waiting
            ego's plans are asked again step after step).
    """

    first: np.ndarray
    fronts: np.ndarray
    settled: np.ndarray
    zone_bits: dict[tuple[float, float], list[int]] = field(default_factory=dict)


class CommitmentShield:
    """Decides the ego's action from the delayed view of every road user (ego-exact)."""

    def __init__(self, bound: BoundShield) -> None:
        occupancy = [k for k in bound.kinds if isinstance(k, KindOccupancy)]
        sc, geometry = bound.scenario, bound.geometry
        if not bound.composed or sc is None or geometry is None:
            raise TypeError("CommitmentShield needs a composed shield (ego-exact)")
        self.bound = bound
        self.kinds: dict[RoadUserKind, KindOccupancy] = {k.kind: k for k in occupancy}
        ego = sc.ego
        self.zones: tuple[EgoZone, ...] = tuple(
            z for z in ego_zones(geometry, ego.length_m) if z.kind in self.kinds
        )
        self.hull_entry_m = geometry.ego_zone.entry_m
        self.accel = np.array(ego.action_accelerations_mps2)
        self.brake_mps2 = ego.decel_mps2
        self.fail_safe_accel_mps2 = ego.accel_mps2  # the fail-safe's, inside a zone
        self.max_speed_mps = ego.max_speed_mps
        self.dt = sc.step_length_s
        self.n_sub = sc.steps_per_decision
        # Per SUMO step of the horizon: its index, and its time since a phase's start.
        self._step_counts = np.arange(self.n_sub * HORIZON + 1)
        self._step_times = self._step_counts[1:] * self.dt
        vehicles = [f for f in sc.flows if f.kind is RoadUserKind.VEHICLE]
        self.leader_decel_mps2 = max(
            (max(f.decel_mps2, f.emergency_decel_mps2) for f in vehicles), default=0.0
        )
        self.lengths = {f.id: f.length_m for f in vehicles}
        self.in_lane = bool(geometry.in_lane)
        self.budget = bound.budget
        self.labels = bound.labels
        self.full_mask = (1 << len(self.labels)) - 1
        self._fronts: deque[float] = deque(maxlen=64)
        self._last_plans: tuple[tuple[float, float], Plans] | None = None
        self._cruises: dict[tuple[float, bytes, bytes], tuple[np.ndarray, np.ndarray]] = {}
        self._braking: dict[float, np.ndarray] = {}  # per leader speed: _braked
        self._braked_cache: dict[
            tuple[float, bytes, bytes, int, bytes], tuple[np.ndarray, np.ndarray, int, bool]
        ] = {}
        self._plan_kinds: dict[
            tuple[float, ...], tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
        ] = {}  # per set of release points: _candidates
        # Per pedestrian, the crossings it was seen past (it never comes back).
        self._crossed: dict[str, set[str]] = {}
        self._walking: dict[str, dict[str, int]] = {}  # and its direction on each
        self._leader_backs: list[float] = []  # the last verdict's, for the fail-safe
        self._beside: set[str] = set()  # seen beside the ego on a lane leaving its lanes
        # keep-walking: per (pedestrian, crossing), its first sighting on the crossing
        # (period, coordinate) and its last occupancy times (period, bits); the
        # crossings on which it was seen breaking the assumption.
        persons = self.kinds.get(RoadUserKind.PERSON)
        self.keep_walking_mps = persons.keep_walking_mps if persons is not None else 0.0
        self.period_s = self.dt * self.n_sub
        self._decision = 0
        self._first_on: dict[tuple[str, str], tuple[int, float]] = {}
        self._last_times: dict[tuple[str, str], tuple[int, int]] = {}
        self._broke: dict[str, set[str]] = {}
        # Traffic lights (fixed-time programs: their future is known) and the time.
        self.signals: Mapping[str, SignalPlan] = {}
        self.now_s = 0.0
        self._held: dict[str, float] = {}  # vehicles held at red, until the red ends
        self._yielded: dict[str, float] = {}  # vehicles yielding to the ego, until when
        # Per zone (a stream at one of its places, VehicleConflict.key): its conflict;
        # what is per stream (the flow's bounds, the demand's) is looked up by its id.
        self.conflicts = {c.key: c for c in geometry.vehicles}
        self.stream_of = {key: c.stream_id for key, c in self.conflicts.items()}
        self.stops = geometry.ego_stops
        self.ego_links = {sid: geometry.ego_link(c) for sid, c in self.conflicts.items()}
        # A driver stops at a red light only if its normal decel lets it (SUMO lets
        # one that would have to brake harder pass: measured, the stress test).
        self.stop_decel_mps2 = {f.id: f.decel_mps2 for f in vehicles}
        self.vehicle_bounds = {f.id: (f.accel_mps2, f.top_speed_mps) for f in vehicles}
        self.right_of_way = sc.right_of_way
        # The demand's schedule (assumption 15): per stream of explicit vehicles, their
        # departures; the road users seen so far; per stream, the first not seen.
        self._schedule = sc.demand.schedule(sc.begin_s) if sc.demand is not None else {}
        self._seen: set[str] = set()
        # When SUMO inserted each vehicle it has (the session's live record; empty:
        # none known, so a scheduled vehicle counts as not inserted until seen).
        self.inserted: Mapping[str, float] = {}
        self._next: dict[str, int] = {}  # per stream
        # Per frame age, per zone: (exit, key, phantoms, those entering the range,
        # the stream if its schedule applies, a crossing's walker streams with a
        # schedule and their own phantoms): :meth:`_phantoms`.
        self._static_phantoms: dict[
            int, list[tuple[float, str, int, int | None, str | None, tuple[tuple[str, int], ...]]]
        ] = {}
        # Streams whose drivers may pass a red light: never held at red (nor given way).
        streams = sc.demand.streams if sc.demand is not None else ()
        self._run_red = frozenset(s.id for s in streams if s.type.may_run_red)
        cars = self.kinds.get(RoadUserKind.VEHICLE)
        self._phantoms_can_stop = {
            sid: cars is not None and self._phantoms_stop(cars, sid) for sid in self.conflicts
        }
        # pedestrian_signals = "obeyed" (assumption 20): per crossing zone under a
        # light, its links and its edge (where SUMO reports a walker on it); the
        # lights at which a walker was seen stepping onto a crossing at red (the
        # assumption no longer held there: never again assumed in this run); per
        # walker, when and on which edge it was last seen.
        obeyed = sc.pedestrian_signals is PedestrianSignals.OBEYED
        self._walk_links = {
            c.crossing_lane_id: c.signal_links
            for c in geometry.crossings
            if obeyed and c.signal_links and RoadUserKind.PERSON in self.kinds
        }
        self._crossing_edge = {c.crossing_lane_id: c.crossing_edge_id for c in geometry.crossings}
        self._red_broken: set[str] = set()
        self._walker_last: dict[str, tuple[float, str | None]] = {}

    # -- the environment: zones' occupancy and leaders -------------------------
    def environment(
        self, view: DelayedView | None
    ) -> tuple[dict[str, int], list[Leader], int] | None:
        """Per zone, when crossing road users may occupy it; the leaders; stale count.

        None: the view is older than the shield is solved for (fail closed).
        """
        # The ego's front when the view was taken: a vehicle ahead of it then is
        # ahead of it now (one lane: nobody overtakes without a collision).
        then = self._fronts[max(-len(self._fronts), -1 - (view.age if view else 0))]
        if view is None:  # nothing known: anyone may be anywhere (leaders: see docs)
            return {z.key: self.kinds[z.kind].everything for z in self.zones}, [], 0
        age = self.budget.read_age(view.age)
        if age > self.budget.horizon:
            return None
        for obs in view.observations:
            self._seen.add(obs.user.id)
        # Zones the ego is past no longer matter (it never goes back): left out.
        front = self._fronts[-1] if self._fronts else -math.inf
        phantoms = self._phantoms(age, front)
        occupied = dict(phantoms)
        closed = self._red_crossings(view, age) if self._walk_links and self.signals else {}
        for key, (_, mask) in closed.items():
            if key in occupied:
                occupied[key] &= ~mask  # the phantoms: none is on a crossing
        leaders: list[Leader] = []
        cars: list[tuple[RoadUser, int]] = []  # crossing vehicles and their zone's times
        stale = 0
        for obs in view.observations:
            stale += obs.stale
            for user in obs.user.at_places():
                self._observed(user, age, then, occupied, leaders, cars, closed)
        if self.keep_walking_mps > 0:
            self._forget({o.user.id for o in view.observations})
        if self.signals or self.right_of_way is RightOfWay.PRIORITY:
            self._hold(occupied, phantoms, cars, age, then)
        return occupied, leaders, stale

    def _observed(
        self,
        user: RoadUser,
        age: int,
        then: float,
        occupied: dict[str, int],
        leaders: list[Leader],
        cars: list[tuple[RoadUser, int]],
        closed: Mapping[str, tuple[float, int]],
    ) -> None:
        """Add what one road user, at one place (:meth:`RoadUser.at_places`), may
        occupy, and whether it leads the ego (``closed``: per crossing zone at red,
        until when and in which periods a walker not seen on it cannot be on it:
        :meth:`_red_crossings`)."""
        if user.kind is RoadUserKind.VEHICLE:
            if user.path_m is not None and user.path_m > then:
                back = user.path_m - self.lengths.get(user.stream_id, user.length_m)
                # On a lane it leaves the ego's lanes by, with its back not ahead
                # of the ego's front: beside the ego (it passed it on another lane
                # or connection), and so until it is in the ego's lanes again.
                if not user.diverging:
                    self._beside.discard(user.id)
                elif back <= then:
                    self._beside.add(user.id)
                if back > then and user.id not in self._beside:
                    leaders.append(Leader(back, user.speed_mps, age))
            if user.stream_id not in occupied:
                return  # no zone of it ahead of the ego (passed, or none at all)
        kind = self.kinds.get(user.kind)
        if kind is None:
            return
        skip: frozenset[str] = frozenset()
        stopped: frozenset[str] = frozenset()
        keeping = self.keep_walking_mps > 0 and user.kind is RoadUserKind.PERSON
        if user.kind is RoadUserKind.PERSON:
            done = self._crossed.setdefault(user.id, set())
            done.update(kind.crossings_walked(user, self._walking.setdefault(user.id, {})))
            skip = frozenset(done)
            if keeping:
                stopped = self._check_keep_walking(kind, user, age)
        for key, times in kind.user_times(user, age, skip, stopped):
            if keeping and key not in stopped:
                times = self._narrowed(user.id, key, times)
            if user.kind is RoadUserKind.VEHICLE:
                cars.append((user, times))
            elif key in closed and user.edge_id != self._crossing_edge[key]:
                times &= ~closed[key][1]
            if key in occupied:
                occupied[key] |= times

    # -- phantoms and the demand's schedule ----------------------------------------
    def _phantoms(self, age: int, front_m: float = -math.inf) -> dict[str, int]:
        """Per zone the ego's front has not passed the exit of, its phantoms:
        :meth:`KindOccupancy.phantom`, less what the demand's schedule rules out
        (assumption 15).

        A stream of the demand's explicit vehicles (a route file's ``<vehicle>``s,
        no ``<flow>``) has its vehicles inserted by SUMO no earlier than their
        ``depart``; one it inserts in view is seen at the next observation. So its
        insertion phantoms stand for the vehicles not seen yet, from the earliest
        ``depart`` among them on (none left: none); those entering through the
        sensing range's edge are kept as they are.

        A crossing's (a person zone's): those walking in from beyond the tracked
        distance, and per pedestrian stream that may walk over it its insertions
        there (:meth:`KindOccupancy.walker_phantoms`), a stream of explicit
        ``<person>``s from the earliest ``depart`` of its walkers not seen yet on.
        """
        static = self._static_phantoms.get(age)
        if static is None:  # what does not change with the time: once per frame age
            static = []
            for z in self.zones:
                occupancy = self.kinds[z.kind]
                walkers: tuple[tuple[str, int], ...] = ()
                if z.kind is RoadUserKind.PERSON:
                    # Walkers in from beyond the tracked distance, and per pedestrian
                    # stream that may walk over this crossing its own insertions; a
                    # stream with a schedule (explicit <person>s) from its next
                    # departure on (below), the others always.
                    bits = occupancy.phantom_edge(age)
                    for sid, own in occupancy.walker_phantoms(age, z.key):
                        if sid in self._schedule:
                            walkers += ((sid, own),)
                        else:
                            bits |= own
                    static.append((z.exit_m, z.key, bits, None, None, walkers))
                    continue
                sid = self.stream_of.get(z.key, z.key)
                timed = sid in self._schedule
                entering = occupancy.phantom_entering(age, z.key) if timed else None
                scheduled = sid if entering is not None else None
                bits = occupancy.phantom(age, z.key)
                static.append((z.exit_m, z.key, bits, entering, scheduled, walkers))
            self._static_phantoms[age] = static
        ahead: dict[str, int | None] = {}
        out: dict[str, int] = {}
        seen_s = self.now_s - age * self.period_s  # when the view was taken
        for exit_m, key, bits, entering, stream, walkers in static:
            if exit_m <= front_m:
                continue
            for sid, own in walkers:
                if sid not in ahead:
                    ahead[sid] = self._next_departure(sid, inserted_by_s=seen_s)
                bits |= self._from_departure(own, ahead[sid])
            if stream is None or entering is None:
                out[key] = bits
                continue
            if stream not in ahead:
                ahead[stream] = self._next_departure(stream, vehicles_by_s=seen_s)
            periods = ahead[stream]
            if periods is None:  # all of them seen: only those entering the range
                out[key] = entering
                continue
            out[key] = entering | self._from_departure(bits & ~entering, periods, bits)
        return out

    @staticmethod
    def _from_departure(inserted: int, periods: int | None, now: int | None = None) -> int:
        """Occupancy times of insertion phantoms whose first road user not seen yet
        departs ``periods`` periods from now (None: none is left): none; as they
        are (``now``, default ``inserted``) if it may already have; else upward
        closed from their first period that late."""
        if periods is None:
            return 0
        if periods <= 0 or not inserted:
            return inserted if now is None else now
        first = (inserted & -inserted).bit_length() - 1  # upward closed from there
        start = min(first + periods, HORIZON - 1)
        return FULL ^ ((1 << start) - 1)

    def _next_departure(
        self, stream: str, inserted_by_s: float = -math.inf, vehicles_by_s: float = -math.inf
    ) -> int | None:
        """Periods from now until the earliest ``depart`` of a vehicle or person of
        ``stream`` not seen yet (None: every one was seen).

        ``vehicles_by_s`` (vehicles only): the time of the view. A vehicle that SUMO
        had inserted a step before it (:attr:`inserted`, as SUMO reports its
        departures) and that the view does not hold is not where it was inserted:
        the view holds every vehicle within the sensing range of its zone (its
        ``d``, which only drops by driving), so it has passed its zone or jumped
        up beyond the range, whence it comes back only through the range's edge
        (those phantoms are kept). So it is skipped, for good. SUMO may insert a
        vehicle later than its ``depart`` (its insertion lane is full): until it
        has, it keeps its insertion phantoms. Before, a vehicle that departed
        before the ego did and never came into view kept its stream's insertion
        phantoms for the whole run.

        ``inserted_by_s`` (walkers only): the time of the view. A walker that SUMO
        had inserted a period before it and that the view does not hold is not
        where it was inserted: that is within the sensing range of the crossing
        (its phantoms' distance is within the tracked one), and the view holds
        every walker in range. SUMO inserts a person in the step of its
        ``depart`` (late by none of 1,851: ``tools/measure_person_insertion.py``).
        Where it is, the phantoms walking in from beyond the tracked distance stand
        for it; so it is skipped, for good (a walker out of
        range comes back only through the range's edge). Before, a walker that had
        departed before the ego (never seen) kept its stream's insertion phantoms
        at its crossing for the whole run.
        """
        times = self._schedule[stream]
        i = self._next.get(stream, 0)
        inserted = inserted_by_s - self.period_s + 1e-9
        by = vehicles_by_s - self.dt + 1e-9
        while i < len(times) and (
            times[i][1] in self._seen
            or times[i][0] <= inserted
            or self.inserted.get(times[i][1], math.inf) <= by
        ):
            i += 1
        self._next[stream] = i
        if i == len(times):
            return None
        return math.floor((times[i][0] - self.now_s) / self.period_s + 1e-9)

    # -- traffic lights -----------------------------------------------------------
    def _phantoms_stop(self, kind: KindOccupancy, stream: str) -> bool:
        """Whether a phantom of ``stream`` appearing while it is held can stop there.

        One inserted by SUMO can: SUMO inserts a vehicle facing a red light only at a
        speed it can stop from before the stop line (assumption 11, measured by
        ``tools/measure_insertion.py``). One entering the sensing range must be far
        enough: each of the stream's such cells is checked against its stop line.
        """
        axis = kind.game.params.vehicle
        assert axis is not None
        d_lo, _, _, v_hi = axis.bounds()
        stop_d = self.conflicts[stream].stop_d_m
        decel = self.stop_decel_mps2.get(self.stream_of[stream], 0.0)
        if decel <= 0:
            return False
        edge = set(kind.phantoms.edge)
        cells = [c for c in kind.phantoms.streams.get(stream, kind.phantoms.edge) if c in edge]
        return all(d_lo[c] - stop_d >= v_hi[c] ** 2 / (2 * decel) for c in cells)

    def _red_crossings(self, view: DelayedView, age: int) -> dict[str, tuple[float, int]]:
        """Per crossing zone at red, until when and in which periods from now no
        walker that the view does not show on the crossing can be on it
        (``pedestrian_signals = "obeyed"``, assumption 20).

        SUMO's walkers do not step onto a crossing whose light shows it red (``r``,
        ``R``), unless SUMO's striping model has them *jammed*. So while every link
        onto a crossing has been red since the view's observations were made (and
        a SUMO step before: a walker and the light may move in one step), a walker
        the view shows off the crossing, and a phantom (one not seen yet is not on
        a crossing: a walker on one is always within the sensing range), stays off
        it until the red ends. The view's walkers are checked first (a monitor):
        one seen on a crossing that was red through since it was last seen off it
        broke the assumption, and at that light it is not assumed again in this
        run (jammed walkers squeeze on in crowds; seen late, by the delay).
        """
        seen_s = self.now_s - age * self.period_s
        for obs in view.observations:
            user = obs.user
            if user.kind is not RoadUserKind.PERSON:
                continue
            last = self._walker_last.get(user.id)
            self._walker_last[user.id] = (seen_s, user.edge_id)
            if last is None or last[1] == user.edge_id or seen_s <= last[0]:
                continue
            for key, links in self._walk_links.items():
                on_it = user.edge_id == self._crossing_edge[key]
                if on_it and held_until(self.signals, links, last[0] - self.dt, seen_s) >= seen_s:
                    self._red_broken.update(t for t, _ in links)
        out: dict[str, tuple[float, int]] = {}
        for key, links in self._walk_links.items():
            if any(t in self._red_broken for t, _ in links):
                continue
            until = held_until(self.signals, links, seen_s - self.dt, self.now_s)
            mask = self._mask(until)
            if mask:
                out[key] = (until, mask)
        return out

    def _hold(
        self,
        occupied: dict[str, int],
        phantoms: dict[str, int],
        cars: list[tuple[RoadUser, int]],
        age: int,
        then: float,
    ) -> dict[str, float]:
        """Clear the periods in which a held stream cannot be in its zone.

        Red (assumption 11): SUMO's drivers do not cross a red stop line they can
        stop before. A stream is held until its links' red ends if they have all
        been red since the view's observations were made; in that time none of its
        vehicles that was then before its stop line and able to stop there with its
        normal ``decel`` (``d - stop_d`` at least that stopping distance; SUMO lets
        a driver who would have to brake harder pass) reaches the zone, nor does a
        phantom (one that can stop, appearing meanwhile).

        Right of way (assumption 14, ``right_of_way = "minor-green"`` or
        ``"priority"``): while a stream's links are minor green and the ego's is
        major green at the same light (or, under ``priority``, for good where the
        right-of-way table of a junction without a light makes it yield to the
        ego), a vehicle of it that can still stop where it waits (its stop line,
        or an internal waiting position: :attr:`VehicleConflict.wait_d_m`), from
        the worst state its observation allows (full acceleration since then, and
        :data:`YIELD_REACTION_S` more; for a yield for good, from the state seen),
        yields to the ego until that ends; so do its phantoms (that can stop). One
        seen past where it waits (beyond :data:`WAIT_SLACK_M`) before the ego's
        front reached that zone (``then``: the ego's front when the view was
        taken) did not yield: it is taken as it is seen. One seen there after that
        follows the ego through (SUMO's drivers keep their gap to a foe inside the
        junction as to a leader): it still yields.

        ``phantoms``: per zone, its phantoms' times (:meth:`_phantoms`), which
        ``occupied`` started from.

        Returns:
            Per vehicle held, the time its hold ends (for checks).
        """
        seen_s = self.now_s - age * self.period_s
        red: dict[str, tuple[float, int]] = {}
        yields: dict[str, tuple[float, int]] = {}
        # Many streams pass one light's link (a city junction's: dozens): ask once.
        held: dict[tuple[tuple[str, int], ...], float] = {}
        yielding: dict[tuple[bool, tuple[tuple[str, int], ...], tuple[str, int] | None], float] = {}
        masks: dict[float, int] = {}
        for sid, c in self.conflicts.items():
            if sid not in occupied or not self._phantoms_can_stop[sid]:
                continue  # a phantom that cannot stop keeps its zone's times as they are
            if self.stream_of[sid] in self._run_red:
                continue  # its drivers may pass a red light (jmDriveAfterRedTime)
            if c.signal_links not in held:
                held[c.signal_links] = held_until(self.signals, c.signal_links, seen_s, self.now_s)
            until = held[c.signal_links]
            if until not in masks:
                masks[until] = self._mask(until)
            if masks[until]:
                red[sid] = (until, masks[until])
            if self.right_of_way is not RightOfWay.NONE:
                # What yield_until reads of a conflict: many streams share it.
                asked = (c.yields_to_ego, c.signal_links, self.ego_links[sid])
                if asked not in yielding:
                    yielding[asked] = yield_until(
                        self.right_of_way, self.signals, c, asked[2], self.now_s
                    )
                until = yielding[asked]
                if until not in masks:
                    masks[until] = self._mask(until)
                if masks[until]:
                    yields[sid] = (until, masks[until])
        kind = self.kinds.get(RoadUserKind.VEHICLE)
        self._held = {k: t for k, t in self._held.items() if t > self.now_s}
        self._yielded = {k: t for k, t in self._yielded.items() if t > self.now_s}
        if not (red or yields) or kind is None:
            return {}
        mine: dict[str, int] = {}
        out: dict[str, float] = {}
        for u, times in cars:
            sid = u.stream_id
            if sid not in red and sid not in yields:
                continue
            c = self.conflicts[sid]
            decel = self.stop_decel_mps2.get(self.stream_of[sid], 0.0)
            if sid in red:
                until, mask = red[sid]
                can_stop = decel > 0 and u.dist_to_zone_m - c.stop_d_m >= u.speed_mps**2 / (
                    2 * decel
                )
                # Held once, held until that red ends: a driver who could stop there with
                # its decel does not pass it (even if it brakes late, as stress drivers do).
                if can_stop or self._held.get(u.id, -math.inf) >= until:
                    times &= ~mask
                    out[u.id] = until
                    self._held[u.id] = until
            if sid in yields:
                until, mask = yields[sid]
                # Yielding once, yielding until that ends: a driver who could stop
                # before the zone while it had to yield waits there (SUMO's drivers
                # at their stop line or internal waiting position; stress drivers).
                # One seen past where it waits before the ego got there did not. A
                # yield for good (a junction's right-of-way table) held when it was
                # seen too: judged on the state seen, not the worst one since.
                since = 0 if until == math.inf else age
                if u.dist_to_zone_m < c.wait_d_m - WAIT_SLACK_M and then < c.ego_zone.entry_m:
                    self._yielded.pop(u.id, None)
                elif self._yielded.get(u.id, -math.inf) >= until or self._can_yield(
                    u, decel, since, c.wait_d_m
                ):
                    times &= ~mask
                    out[u.id] = max(out.get(u.id, -math.inf), until)
                    self._yielded[u.id] = until
            mine[sid] = mine.get(sid, 0) | times
        for sid in red.keys() | yields.keys():
            mask = red.get(sid, (0.0, 0))[1] | yields.get(sid, (0.0, 0))[1]
            if sid in occupied:
                occupied[sid] = (phantoms[sid] & ~mask) | mine.get(sid, 0)
        return out

    def _mask(self, until: float) -> int:
        """The periods from now that end by ``until`` (bits; 0 if none; every bit,
        "that period or later" included, if it never ends)."""
        if until <= self.now_s:
            return 0
        if until == math.inf:
            return FULL
        ahead = min(until - self.now_s, HORIZON * self.period_s)  # inf: for good
        periods = math.floor(ahead / self.period_s + 1e-9)
        return (1 << min(periods, HORIZON - 1)) - 1 if periods >= 1 else 0

    def _can_yield(self, u: RoadUser, decel: float, age: int, wait_d: float = 0.0) -> bool:
        """Whether a vehicle seen ``age`` periods ago may still stop where it waits
        (``d = wait_d``) now, whatever it did since (full acceleration, up to its top
        speed).

        Where it waits, not its stop line: a yielding SUMO driver waits at its stop
        line, or, turning across oncoming traffic, past it at the junction's
        internal waiting position, which is before the oncoming lane but may be
        inside the zone, whose margins are wider
        (:attr:`VehicleConflict.wait_d_m`)."""
        bounds = self.vehicle_bounds.get(self.stream_of.get(u.stream_id, u.stream_id))
        accel, top = bounds or (math.inf, math.inf)
        t = age * self.period_s + YIELD_REACTION_S
        v = min(u.speed_mps + accel * t, top)
        d = u.dist_to_zone_m - wait_d - (u.speed_mps * t + accel * t * t / 2)
        return decel > 0 and d >= v * v / (2 * decel)

    # -- keep-walking: the monitor and the invariant ---------------------------
    def _check_keep_walking(self, kind: KindOccupancy, user: RoadUser, age: int) -> frozenset[str]:
        """The crossings on which a pedestrian was seen breaking ``keep-walking``.

        Broken: on a crossing, its progress in its walking direction since it was
        first seen on it is less than the least speed allows (beyond ``2 J``).
        From then on only ``route-following`` is assumed of it there.
        """
        broke = self._broke.setdefault(user.id, set())
        axis = kind.game.params.pedestrian
        assert axis is not None
        for c in kind.game.geometry.crossings:
            key = c.crossing_lane_id
            if user.edge_id != c.crossing_edge_id or key in broke:
                continue
            seen, u = self._decision - age, kind.walked(c, user)
            t0, u0 = self._first_on.setdefault((user.id, key), (seen, u))
            slow = self.keep_walking_mps * (seen - t0) * self.period_s - 2 * axis.displacement_m
            if u - u0 < slow - EPS_M:
                broke.add(key)
                self._last_times.pop((user.id, key), None)
        return frozenset(broke)

    def _narrowed(self, uid: str, key: str, times: int) -> int:
        """Occupancy times also within what the last step's allowed, one period on.

        Both are sound while the assumptions hold, so their intersection is; and it
        keeps the invariant (a new observation never widens the times, which one
        observation alone cannot promise: SUMO's ``J`` jitter).
        """
        last = self._last_times.get((uid, key))
        if last is not None:
            times &= shift(last[1], self._decision - last[0])
        self._last_times[(uid, key)] = (self._decision, times)
        return times

    def _forget(self, present: set[str]) -> None:
        """Drop the keep-walking memory of pedestrians no longer in view."""
        for memory in (self._first_on, self._last_times):
            for k in [k for k in memory if k[0] not in present]:
                del memory[k]
        for uid in [u for u in self._broke if u not in present]:
            del self._broke[uid]

    # -- the ego's plans ---------------------------------------------------------
    def releases(self, ego_front_m: float) -> list[float]:
        """Ends of the clusters of (overlapping) zones ahead of the ego."""
        out: list[float] = []
        end = -np.inf
        for z in self.zones:
            if z.exit_m <= ego_front_m:
                continue
            if out and z.entry_m <= end:
                end = max(end, z.exit_m)
                out[-1] = end
            else:
                end = z.exit_m
                out.append(end)
        return out

    def plans(self, front_m: float, speed_mps: float) -> Plans:
        """Every candidate commitment from the ego's state, simulated as SUMO drives it.

        The last result is kept: a waiting ego asks for the same state step after step.
        """
        if self._last_plans is not None and self._last_plans[0] == (front_m, speed_mps):
            return self._last_plans[1]
        plans = self._simulate(front_m, speed_mps)
        self._last_plans = ((front_m, speed_mps), plans)
        return plans

    def _simulate(self, front_m: float, speed_mps: float) -> Plans:
        first, acc0, then, release = self._candidates(tuple(self.releases(front_m)))
        fronts, settled = self._drive(front_m, speed_mps, acc0, then, release)
        return Plans(first, fronts, settled)

    def _candidates(
        self, releases: tuple[float, ...]
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The candidate commitments with these release points: per plan its first
        action, that action's acceleration, what follows it until the release, and
        the release (made once per set of release points; read-only)."""
        cached = self._plan_kinds.get(releases)
        if cached is not None:
            return cached
        first, then, release = [], [], []
        for a in range(len(self.labels)):
            first.append(a)
            then.append(-self.brake_mps2)
            release.append(-np.inf)  # the action, then brake at once
            for x in (1, 2):  # keep speed / accelerate until a release point, then brake
                for r in releases:
                    first.append(a)
                    then.append(self.accel[x])
                    release.append(r)
        first_a = np.array(first)
        arrays = (first_a, self.accel[first_a], np.array(then), np.array(release))
        for array in arrays:
            array.setflags(write=False)
        self._plan_kinds[releases] = arrays
        return arrays

    def _drive(
        self, front_m: float, speed_mps: float, acc0: np.ndarray, then: np.ndarray, rel: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`_drive_for` over the periods by which every plan should be at rest
        (:meth:`_rest_by`; the result is then the same as over the whole horizon),
        else over :data:`HORIZON`."""
        periods = self._rest_by(front_m, speed_mps, acc0, then, rel)
        fronts, settled, done = self._drive_for(periods, front_m, speed_mps, acc0, then, rel)
        if done or periods == HORIZON:
            return fronts, settled
        fronts, settled, _ = self._drive_for(HORIZON, front_m, speed_mps, acc0, then, rel)
        return fronts, settled

    def _rest_by(
        self, front_m: float, speed_mps: float, acc0: np.ndarray, then: np.ndarray, rel: np.ndarray
    ) -> int:
        """An estimate (from above, as a rule) of the periods by which every plan is
        at rest: the first period, the way to the release at the speed it ends
        with (or accelerating from rest), a stop from the top speed.

        Per plan in plain floats (a handful of plans: numpy's per-call cost is
        most of the time on arrays this small)."""
        period, top = self.period_s, self.max_speed_mps
        latest = -math.inf
        for a, after, release in zip(acc0.tolist(), then.tolist(), rel.tolist(), strict=True):
            v1 = min(max(speed_mps + a * period, 0.0), top)
            way = max(release - front_m if math.isfinite(release) else 0.0, 0.0)
            if v1 > 0:
                cruise = way / max(v1, 1e-9)
            else:  # from rest
                cruise = math.sqrt(2.0 * way / max(after, 1e-9)) * (after > 0)
            latest = max(latest, period + cruise + top / self.brake_mps2)
        return int(min(HORIZON, math.ceil(latest / period) + 1))

    def _drive_for(
        self,
        horizon: int,
        front_m: float,
        speed_mps: float,
        acc0: np.ndarray,
        then: np.ndarray,
        rel: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, bool]:
        """Each plan as SUMO steps it: ``acc0`` for one period, then ``then`` from each
        period start before ``rel``, then the brake; speeds clipped to ``[0, max]``
        at every SUMO step from the period's start speed (assumption 4).

        In closed form per phase (the same trajectory as stepping period by period,
        to rounding: ``tests/runtime/test_commitment.py``). Returns the fronts at
        every SUMO step, ``(plans, n_sub * periods + 1)``, up to the first period
        that ends with every plan at a standstill for good (at most ``horizon``),
        per plan whether it does, and whether all do.

        Only where each plan starts braking and the final addition of the ego's
        front depend on where the ego is; the rest is kept per speed
        (:meth:`_cruise`, :meth:`_braked_plans`). On arrays this small (a few plans,
        a few hundred steps) numpy's per-call cost outweighs the arithmetic.
        """
        n, dt = self.n_sub, self.dt
        steps, plans = n * horizon, len(acc0)
        _, driven = self._cruise(speed_mps, acc0, then, steps)
        # The period from whose start on it brakes: the first (from the second on)
        # that starts at or past the release (none: the horizon, a last column).
        past = np.ones((plans, horizon), dtype=bool)
        starts = driven[:, n - 1 : n * (horizon - 1) : n] * dt  # periods 1 .. H-1
        starts += front_m
        np.greater_equal(starts, rel[:, None], out=past[:, :-1])
        brake_at = past.argmax(axis=1) + 1
        moved, settled, last, done = self._braked_plans(speed_mps, acc0, then, horizon, brake_at)
        return front_m + moved[:, : n * last + 1], settled, done

    def _braked_plans(
        self,
        speed_mps: float,
        acc0: np.ndarray,
        then: np.ndarray,
        horizon: int,
        brake_at: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, int, bool]:
        """:meth:`_drive_for` from the period each plan brakes from on (``brake_at``;
        the horizon: it does not), which is all that depends on where the ego is: per
        plan how far it has moved by each SUMO step (0 now; ``dt`` times the running
        sum of its speeds), whether it is at rest for good at the end, the periods
        simulated, and whether all are at rest (read-only).

        Kept per speed, plans, horizon and braking periods (:data:`KEEP_AT_MOST`):
        an ego past its last release point, whose plans all brake at once, asks for
        the same ones decision after decision.
        """
        key = (speed_mps, acc0.tobytes(), then.tobytes(), horizon, brake_at.tobytes())
        cached = self._braked_cache.get(key)
        if cached is not None:
            return cached
        n, dt, brake = self.n_sub, self.dt, self.brake_mps2
        steps, plans = n * horizon, len(acc0)
        v, _ = self._cruise(speed_mps, acc0, then, steps)
        b = n * brake_at  # its first braking SUMO step (index from 0: step b + 1)
        vb = v[np.arange(plans), b - 1]  # (unused for a plan not braking by the horizon)
        since = self._step_counts[None, :steps] - (b[:, None] - 1)  # steps since then
        braking = vb[:, None] - brake * dt * since  # below vb <= top where it is taken
        np.maximum(braking, 0.0, out=braking)
        v = np.where(since > 0, braking, v)
        moved = np.zeros((plans, steps + 1))
        np.cumsum(v, axis=1, out=moved[:, 1:])
        moved[:, 1:] *= dt
        # At rest for good at a period's end: stopped, and what follows does not
        # accelerate (the brake, or ``then`` <= 0 before the release).
        stopped = v[:, n - 1 :: n] <= 0.0
        holds = self._step_counts[None, 1 : horizon + 1] >= brake_at[:, None]
        holds |= then[:, None] <= 0.0
        at_rest = stopped & holds
        done: list[bool] = np.asarray(at_rest.all(axis=0)).tolist()
        last = done.index(True) + 1 if True in done else horizon
        settled = at_rest[:, last - 1]
        for array in (moved, settled):
            array.setflags(write=False)
        if len(self._braked_cache) >= KEEP_AT_MOST:
            self._braked_cache.clear()
        self._braked_cache[key] = out = (moved, settled, last, True in done)
        return out

    def _cruise(
        self, speed_mps: float, acc0: np.ndarray, then: np.ndarray, steps: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """Each plan's speeds at its first ``steps`` SUMO steps before any braking
        (``acc0`` for a period, then ``then``, clipped to ``[0, max]``) and their
        running sums (read-only).

        They depend on the ego's speed, not on where it is: an ego at its top speed,
        or at a standstill, asks for the same ones decision after decision. Kept per
        speed and plans (:data:`KEEP_AT_MOST`), over the most steps asked for (the
        first values of a running sum do not depend on how far it runs).
        """
        key = (speed_mps, acc0.tobytes(), then.tobytes())
        cached = self._cruises.get(key)
        if cached is None or cached[0].shape[1] < steps:
            n, top = self.n_sub, self.max_speed_mps
            k = self._step_times[:steps]  # time since a phase's start, per step
            v = np.empty((len(acc0), steps))
            v1, v2 = v[:, :n], v[:, n:]
            np.multiply(acc0[:, None], k[None, :n], out=v1)
            v1 += speed_mps
            np.maximum(v1, 0.0, out=v1)
            np.minimum(v1, top, out=v1)
            np.multiply(then[:, None], k[None, : steps - n], out=v2)
            v2 += v1[:, -1:]
            np.maximum(v2, 0.0, out=v2)
            np.minimum(v2, top, out=v2)
            cached = (v, np.cumsum(v, axis=1))
            for array in cached:
                array.setflags(write=False)
            if len(self._cruises) >= KEEP_AT_MOST:
                self._cruises.clear()
            self._cruises[key] = cached
        return cached[0][:, :steps], cached[1][:, :steps]

    def zone_times(self, plans: Plans, zone: EgoZone) -> list[int]:
        """Per plan, the periods in which the ego may occupy ``zone`` (bit sets)."""
        span = (zone.entry_m, zone.exit_m)
        if span not in plans.zone_bits:
            plans.zone_bits[span] = self._zone_times(plans, zone)
        return plans.zone_bits[span]

    def _zone_times(self, plans: Plans, zone: EgoZone) -> list[int]:
        # A plan's fronts never decrease (its speeds are at least 0), so the periods
        # in which it touches the zone are a run: from the first that ends at or
        # past its entry to the last that starts at or before its exit (bisected,
        # per plan: a few plans of a few dozen periods).
        entry, exit_ = zone.entry_m - EPS_M, zone.exit_m + EPS_M
        out = []
        for b, settled in zip(
            plans.fronts[:, :: self.n_sub].tolist(), plans.settled.tolist(), strict=True
        ):
            n = len(b) - 1  # periods
            first = bisect.bisect_left(b, entry, 1, n + 1) - 1  # periods ending before it
            end = bisect.bisect_right(b, exit_, 0, n)  # periods starting by its exit
            bits = (1 << end) - (1 << first) if end > first else 0
            # Settled: it stays where it is; unsettled at the horizon: it may still come.
            last = b[-1]
            if (entry <= last <= exit_) if settled else last <= exit_:
                # Every period from the last simulated one on (the bucket at least).
                bits |= FULL ^ ((1 << min(n, HORIZON - 1)) - 1)
            out.append(bits & FULL)
        return out

    def behind_leaders(self, plans: Plans, leaders: list[Leader]) -> np.ndarray:
        """Per plan: the ego stays behind every leader's worst case at every step."""
        ok = plans.settled.copy()
        if not leaders:
            return np.ones(len(plans.first), dtype=bool)
        steps = plans.fronts.shape[1] - 1
        for lead in leaders:
            skip = lead.age * self.n_sub
            back = lead.back_m + self._braked(lead.speed_mps, skip + steps)
            worst = back[skip : skip + steps + 1]
            # It is ahead of the ego now (no collision so far): at least at the ego's
            # front, at least as fast as its hardest braking since it was seen.
            v_now = max(lead.speed_mps - self.leader_decel_mps2 * self.dt * skip, 0.0)
            floor = plans.fronts[0, 0] + self._braked(v_now, steps)
            worst = np.maximum(worst, floor)
            ok &= (plans.fronts <= worst[None, :] - LEADER_GAP_M).all(axis=1)
        return ok

    def _braked(self, speed_mps: float, steps: int) -> np.ndarray:
        """How far a leader moving at ``speed_mps`` goes by each of the next
        ``steps`` SUMO steps (0 now) braking as hard as it can: ``steps + 1`` values
        (read-only). Kept per speed, over the most steps asked for (a leader waiting
        or cruising is asked about at the same speed decision after decision; the
        first values of a running sum do not depend on how far it runs)."""
        cached = self._braking.get(speed_mps)
        if cached is None or len(cached) < steps + 1:
            j = np.arange(1, steps + 1)
            v = np.maximum(speed_mps - self.leader_decel_mps2 * self.dt * j, 0.0)
            cached = self.dt * np.concatenate([[0.0], np.cumsum(v)])
            cached.setflags(write=False)
            if len(self._braking) >= KEEP_AT_MOST:
                self._braking.clear()
            self._braking[speed_mps] = cached
        return cached[: steps + 1]

    def obeys_signals(self, plans: Plans, front_m: float) -> np.ndarray:
        """Per plan: the ego crosses each of its stop lines ahead only in a state that
        lets it (green, yellow; :data:`~sumoshield.sim.signals.EGO_MAY_CROSS`)."""
        ok = np.ones(len(plans.first), dtype=bool)
        for tls, link, at in self.stops:
            plan = self.signals.get(tls)
            if plan is None or at < front_m - EPS_M:
                continue  # no light, or already past this stop line
            crossed = plans.fronts > at + EPS_M
            ever = crossed.any(axis=1)
            first = np.argmax(crossed, axis=1)
            for i in np.flatnonzero(ever):
                # It crosses in the step that ends then: the state before and after it.
                t = self.now_s + float(first[i]) * self.dt
                if not (
                    plan.crossing_allowed(link, t) and plan.crossing_allowed(link, t - self.dt)
                ):
                    ok[i] = False
        return ok

    def inside(self, ego: RoadUser) -> bool:
        """For the fail-safe: the ego is in one of its conflict zones (per conflict,
        not their hull) and no leader was seen within its reach; then it drives on
        out of the zone (accelerating for a decision period), else it brakes.

        Its reach: what it covers accelerating for a period (SUMO sets the speed,
        then moves: ``v T + a T (T + dt) / 2``), then braking to a stop at its
        ``decel`` from the speed reached, and at least its stopping distance plus two
        periods at its speed. A leader's back never comes nearer than it was seen
        (it does not reverse), so a leader beyond that reach is still beyond it at
        the next decision, where the same check can brake in time. At a standstill
        the reach is no longer 0: a car stopped 0.2 m ahead keeps the ego braking
        (measured: accelerating there rear-ended it).
        """
        front = self.hull_entry_m - ego.dist_to_zone_m
        if not any(z.entry_m <= front <= z.exit_m for z in self.zones):
            return False
        v, a, b, period = ego.speed_mps, self.fail_safe_accel_mps2, self.brake_mps2, self.period_s
        reached = min(v + a * period, self.max_speed_mps)
        driven = v * period + a * period * (period + self.dt) / 2 + reached**2 / (2 * b)
        reach = max(driven, v**2 / (2 * b) + 2 * v * period)
        return not any(0 <= back - front <= reach for back in self._leader_backs)

    # -- the verdict -------------------------------------------------------------
    def allowed(self, ego: RoadUser, view: DelayedView | None) -> tuple[int, int]:
        """The allowed mask and the number of stale observations."""
        front = self.hull_entry_m - ego.dist_to_zone_m
        self._fronts.append(front)
        self._decision += 1
        env = self.environment(view)
        if env is None:
            return 0, 0
        occupied, leaders, stale = env
        self._leader_backs = [lead.back_m for lead in leaders]
        plans = self.plans(front, ego.speed_mps)
        if view is None and self.in_lane:
            # Nothing known yet, and a car may be just ahead (SUMO inserted the ego
            # behind it with SUMO's own gap): brake until the first view arrives.
            plans = Plans(plans.first[:1], plans.fronts[:1], plans.settled[:1])
        safe = self.behind_leaders(plans, leaders)
        if self.signals and self.stops:
            safe &= self.obeys_signals(plans, front)
        # Zones often coincide (a city junction's: dozens of streams on one span):
        # the ego meets a span's road users in the union of their times.
        spans: dict[tuple[float, float], tuple[EgoZone, int]] = {}
        for zone in self.zones:
            if zone.exit_m <= front or not occupied[zone.key]:
                continue
            times = occupied[zone.key]
            span = (zone.entry_m, zone.exit_m)
            first, union = spans.get(span, (zone, 0))
            spans[span] = (first, union | times)
        ok = safe.tolist()  # per plan, in plain Python from here (a handful of plans)
        for zone, times in spans.values():
            if not any(ok):
                break
            for i, bits in enumerate(self.zone_times(plans, zone)):
                if bits & times:
                    ok[i] = False
        mask = 0
        for a, kept in zip(plans.first.tolist(), ok, strict=True):
            if kept:
                mask |= 1 << a
        return mask, stale

    def decide(self, ego: RoadUser, view: DelayedView | None, proposed: int) -> Verdict:
        """The verdict on ``proposed``; ``view`` None means nothing is known."""
        return self.choose(self.assess(ego, view), proposed)

    def assess(self, ego: RoadUser, view: DelayedView | None) -> Assessment:
        """The allowed set at this decision step, before an action is proposed
        (once per step: :meth:`allowed` tracks the ego and the road users)."""
        start = time.perf_counter_ns()
        mask, stale = self.allowed(ego, view)
        return Assessment(mask, stale, time.perf_counter_ns() - start)

    def choose(self, assessment: Assessment, proposed: int) -> Verdict:
        """The verdict on ``proposed``: it, if allowed, else the least change to it."""
        start = time.perf_counter_ns()
        mask = assessment.allowed
        action = proposed
        if not mask >> proposed & 1:
            action = -1 if mask == 0 else least_change(mask, proposed)
        took = assessment.assess_ns + time.perf_counter_ns() - start
        return Verdict(proposed, action, mask, None, assessment.stale, took)


def least_change(mask: int, proposed: int) -> int:
    """The allowed action nearest the proposed one, the slower on a tie (actions are
    ordered by acceleration: ``D < S < A``)."""
    below = [a for a in range(proposed, -1, -1) if mask >> a & 1]
    if below:
        return below[0]
    return next(a for a in range(proposed, mask.bit_length()) if mask >> a & 1)
