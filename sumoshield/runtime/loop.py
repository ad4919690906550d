"""One shielded (or unshielded) SUMO run: a pure function from config to result.

Each decision step: **observe** (one batched read) → **delay** (the injector's
view of the other road users) → **shield** (the traffic shield's verdict on the
agent's proposal: the reckless agent's, or any :class:`~sumoshield.runtime.agent.Agent`'s)
→ **actuate** (the chosen action's acceleration,
applied exactly over the decision period) → **record** (a :class:`Sink`).
"""

from __future__ import annotations

import dataclasses
import enum
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from sumoshield._version import __version__
from sumoshield.abstraction.binding import BoundShield, ShieldCache, bind_shield
from sumoshield.abstraction.world import World
from sumoshield.errors import ConfigError
from sumoshield.games.longitudinal import TRAFFIC_LABELS
from sumoshield.games.solve import InfoModel
from sumoshield.runtime.agent import Agent, RecklessAgent, agent_name, propose
from sumoshield.runtime.commitment import CommitmentShield
from sumoshield.runtime.delay import SEED_OFFSET, DelayedObservation, DelayedView, DelayInjector
from sumoshield.runtime.traffic import Assessment, TrafficShield, Verdict
from sumoshield.sim.backend import DEFAULT_LAUNCH, EgoVerdict, SumoLaunch, backend_binary
from sumoshield.sim.budget import DelayBudget
from sumoshield.sim.ids import EGO_ID
from sumoshield.sim.scenario import Scenario
from sumoshield.sim.session import OthersMode, Simulator, SumoSession
from sumoshield.sim.snapshot import CollisionRecord, RoadUser, Snapshot

STOPPED_MPS = 0.1
"""The ego counts as waiting at a decision step when it is slower than this."""


class EgoDriver(enum.Enum):
    """Who drives the ego."""

    RECKLESS = "reckless"
    """The reckless agent (full speed ahead, no right of way), shielded or not."""
    SUMO = "sumo"
    """SUMO's own driver model: right of way, yields to pedestrians, perfect and
    current information, the ego's vType bounds; no shield (the baseline)."""


@dataclass(frozen=True, slots=True)
class RunConfig:
    """Everything a run depends on (picklable: runs go to process pools and Dask).

    Attributes:
        scenario: The scenario (with its delay, seed and densities).
        shielded: Shield the ego, or let the reckless agent drive.
        info_model: Ego-exact (the ego's own state is current) or full state.
        others: SUMO's drivers and walkers, or the stress driver.
        shield_spec: Shield spec to use (default: the scenario's).
        shield_delay: The shield's delay bound (default: the injected delay).
        allow_unsound: Permit an injected delay above the shield's bound.
        ego_driver: The reckless agent, or SUMO's driver (never shielded).
        sumo: Which SUMO runs it (libsumo, or ``sumo``/``sumo-gui`` through TraCI),
            SUMO options passed through, a folder for the replay files.
        stress_breaks_assumptions: Stress mode drives road users past the shield's
            assumptions too (``keep-walking`` pedestrians stop on a crossing,
            vehicles run red lights): what a broken assumption costs, measured.
        agent: The controller in place of the reckless agent (any
            :class:`~sumoshield.runtime.agent.Agent`; it must be picklable for a
            process pool); shielded unless ``shielded`` is False.
    """

    scenario: Scenario
    shielded: bool = True
    info_model: InfoModel = InfoModel.EGO_EXACT
    others: OthersMode = OthersMode.SUMO
    shield_spec: Path | None = None
    shield_delay: int | None = None
    allow_unsound: bool = False
    ego_driver: EgoDriver = EgoDriver.RECKLESS
    sumo: SumoLaunch = DEFAULT_LAUNCH
    stress_breaks_assumptions: bool = False
    agent: Agent | None = None

    @property
    def budget(self) -> DelayBudget:
        """The run's delays: the injected one, the shield's bound and its horizon
        (:meth:`DelayBudget.of`, which checks them against the limits and refuses
        an unsound run without ``allow_unsound``)."""
        return DelayBudget.of(self.scenario, self.shield_delay, self.allow_unsound)


class Comparison(enum.Enum):
    """A way of driving the ego that a run is compared with, in its traffic.

    The value is the name of the comparison in ``run --json --compare``.
    """

    SUMO_DRIVER = "sumo_driver"
    """SUMO's own driver (:attr:`EgoDriver.SUMO`): the baseline."""
    RECKLESS_UNSHIELDED = "reckless_unshielded"
    """The reckless agent with no shield: what the shield prevents."""
    RECKLESS_SHIELDED = "reckless_shielded"
    """The reckless agent, shielded: what the shield costs."""

    def config(self, of: RunConfig) -> RunConfig:
        """This way of driving in the traffic of ``of``: its scenario (seed, delay,
        densities, duration), its other road users and its shield options, run in
        libsumo with nothing passed to SUMO and nothing kept, so that it writes no
        file (not even the scenario's ``[sumo]`` outputs, which would overwrite
        the run's)."""
        return dataclasses.replace(
            of,
            scenario=dataclasses.replace(of.scenario, sumo_options=()),
            shielded=self is Comparison.RECKLESS_SHIELDED,
            ego_driver=EgoDriver.SUMO if self is Comparison.SUMO_DRIVER else EgoDriver.RECKLESS,
            sumo=DEFAULT_LAUNCH,
            agent=None,
        )


def comparisons(config: RunConfig) -> tuple[Comparison, ...]:
    """The two ways of driving a run is compared with: SUMO's driver and the reckless
    ego unshielded, or, in place of the one the run is itself, the reckless ego
    shielded. A run with its own controller (``agent``) is compared with the first two."""
    if config.ego_driver is EgoDriver.SUMO:
        own: Comparison | None = Comparison.SUMO_DRIVER
    elif config.agent is not None:
        own = None
    else:
        own = Comparison.RECKLESS_SHIELDED if config.shielded else Comparison.RECKLESS_UNSHIELDED
    return tuple(r for r in Comparison if r is not own)[:2]


@dataclass(frozen=True, slots=True)
class RunResult:
    """What a run measured; ``as_json()`` is the CLI's ``--json`` object.

    ``arrived``: the ego reached the end of its route without colliding (SUMO's
    ``warn`` collision action lets a collided car drive on; that is no arrival).
    ``ego_travel_time_s`` is set only then. ``waited_s``: decision steps at which
    the ego was slower than :data:`STOPPED_MPS`, times the decision period.
    ``unsound``: shielded with an injected delay above the shield's bound.
    ``assumptions``: what the shield is sound under (its spec's ``[assumptions]``).
    ``agent``: the controller's name (``--agent``'s value) when one drove the ego in
    place of the reckless agent.
    """

    scenario: str
    delay: int
    seed: int
    shielded: bool
    info_model: str
    others: str
    ego_driver: str
    shield_delay: int | None
    unsound: bool
    assumptions: str | None
    steps: int
    collisions: int
    interventions: int
    empty_allowed_steps: int
    stale_observation_steps: int
    beyond_bound_steps: int
    arrived: bool
    ego_travel_time_s: float | None
    waited_s: float
    min_distance_m: float | None
    wall_s: float
    shield_decide_us_mean: float | None
    road_users_mean: float
    collision_records: tuple[tuple[float, str, str, str], ...] = ()
    agent: str | None = None

    def as_json(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["collision_records"] = [list(r) for r in self.collision_records]
        return d


@dataclass(frozen=True, slots=True)
class StepRecord:
    """One decision step, as a sink sees it."""

    step: int
    time_s: float
    snapshot: Snapshot
    view: tuple[DelayedObservation, ...] | None
    verdict: Verdict | None
    proposed: int
    applied: int
    acceleration_mps2: float
    collisions: tuple[CollisionRecord, ...]


class Sink(Protocol):
    """Where a run's steps go (the rerun recording is one)."""

    def start(
        self,
        config: RunConfig,
        meta: dict[str, Any],
        shield: BoundShield | None = None,
        world: World | None = None,
    ) -> None:
        """Begin a run: its config, metadata, shield (None: unshielded) and world
        (the scenario's geometry; None: a loop over a fake simulator)."""

    def record(self, step: StepRecord) -> None: ...

    def close(self, result: RunResult) -> None: ...


class NullSink:
    """Records nothing."""

    def start(
        self,
        config: RunConfig,
        meta: dict[str, Any],
        shield: BoundShield | None = None,
        world: World | None = None,
    ) -> None:
        pass

    def record(self, step: StepRecord) -> None:
        pass

    def close(self, result: RunResult) -> None:
        pass


class DecisionLog(NullSink):
    """Keeps each decision step's time, proposed and applied action, and the ego's
    and the other road users' observed distance and speed: two runs decided alike
    exactly when their logs are equal (libsumo against TraCI, say)."""

    def __init__(self) -> None:
        self.steps: list[tuple[Any, ...]] = []

    def record(self, step: StepRecord) -> None:
        ego = step.snapshot.ego
        others = tuple((u.id, u.dist_to_zone_m, u.speed_mps) for u in step.snapshot.others)
        self.steps.append(
            (step.time_s, step.proposed, step.applied, ego.dist_to_zone_m, ego.speed_mps, others)
        )


def fail_safe_acceleration(ego: RoadUser, scenario: Scenario, inside: bool | None = None) -> float:
    """What the ego does when no action is allowed (an empty set, or knowing nothing).

    Before its conflict zone it brakes as hard as it can, to stop outside it.
    Inside the zone it accelerates out: stopping there leaves it in the way of
    every crossing road user until it moves again (measured: drop-mode runs
    beyond the loss bound parked the ego in the zone, and it was hit).
    ``inside``: whether it is in a zone, as the shield sees it (default: in the
    hull of its zones, :attr:`RoadUser.in_zone`).
    """
    if ego.in_zone if inside is None else inside:
        return scenario.ego.accel_mps2
    return -scenario.ego.emergency_decel_mps2


def ego_verdict(verdict: Verdict | None) -> EgoVerdict:
    """What a decision step's verdict was, as :meth:`Simulator.show_verdict` shows it."""
    if verdict is None:
        return EgoVerdict.UNSHIELDED
    if verdict.empty:
        return EgoVerdict.FAIL_SAFE
    return EgoVerdict.INTERVENED if verdict.intervened else EgoVerdict.KEPT


def bind(
    config: RunConfig,
    cache: ShieldCache,
    quiet: bool = False,
    composed: bool = True,
    world: World | None = None,
) -> BoundShield | None:
    """The shield of a run (None for an unshielded one, or SUMO's driver), bound to
    ``world`` (the run's, as :func:`run` made it; default: the cache's world of the
    run's scenario); ``composed`` False binds an ego-exact run's solved tables
    instead (:func:`bind_shield`)."""
    if not config.shielded or config.ego_driver is EgoDriver.SUMO:
        return None
    world = cache.world(config.scenario) if world is None else world
    return bind_shield(
        world, config.info_model, config.shield_spec, config.budget, cache, quiet, composed
    )


def run(
    config: RunConfig,
    sink: Sink | None = None,
    quiet: bool = False,
    cache: ShieldCache | None = None,
) -> RunResult:
    """Run one scenario to the ego's arrival or the scenario's duration.

    Args:
        config: What to run.
        sink: Where the steps go (a recording), or nowhere.
        quiet: No progress messages on stderr (synthesis).
        cache: Specs, shields and geometry to reuse (a sweep worker's); a fresh
            one otherwise.
    """
    start_wall = time.perf_counter()
    by_sumo = config.ego_driver is EgoDriver.SUMO
    if by_sumo and sink is not None and not isinstance(sink, NullSink):
        raise ConfigError(
            "A run of SUMO's own driver cannot be recorded (its actions are not the "
            "game's); run it without --record."
        )
    cache = cache if cache is not None else ShieldCache()
    world = cache.world(config.scenario)  # read once, handed to the binding and the session
    backend_binary(config.sumo.backend)  # a missing SUMO binary fails before synthesis
    shield = bind(config, cache, quiet, world=world)
    # Stress mode drives pedestrians at the edge of the shield's assumption (on a
    # crossing no slower than keep-walking's least speed), or past it if asked to.
    walk_min = 0.0
    if shield is not None and not config.stress_breaks_assumptions:
        walk_min = shield.keep_walking_mps
    with SumoSession(
        config.scenario,
        config.others,
        geometry=world.geometry,
        drive_ego=not by_sumo,
        launch=config.sumo,
        stress_walk_min_mps=walk_min,
        stress_runs_red=config.stress_breaks_assumptions,
    ) as sim:
        return drive(config, shield, sim, sink or NullSink(), start_wall, world)


class EgoControl:
    """The delay, shield and actuation stages of a run, one decision step at a time.

    The loop (:func:`drive`) and the Gymnasium environment (:mod:`sumoshield.envs`)
    both step through them: :meth:`perceive` (observe → delay, and the shield's
    allowed set), the agent's proposal, :meth:`act` (shield → actuate), then
    :meth:`advance` (the SUMO steps of one decision period). It counts what the
    run reports about the shield (interventions, empty sets, stale and
    beyond-bound steps, decision times).
    """

    def __init__(self, config: RunConfig, shield: BoundShield | None, sim: Simulator) -> None:
        sc = config.scenario
        self.scenario = sc
        self.sim = sim
        self.by_sumo = config.ego_driver is EgoDriver.SUMO
        self.traffic: TrafficShield | CommitmentShield | None = None
        if shield is not None:
            self.traffic = CommitmentShield(shield) if shield.composed else TrafficShield(shield)
        if isinstance(self.traffic, CommitmentShield):
            self.traffic.signals = sim.signal_plans()
            self.traffic.inserted = sim.insertions()
        self.injector = DelayInjector(
            sc.delay_steps,
            sc.delay_mode,
            sc.drop_probability,
            seed=sc.seed + SEED_OFFSET,
            max_consecutive_losses=sc.max_consecutive_losses,
        )
        self.accel = sc.ego.action_accelerations_mps2
        self.steps = 0
        self.interventions = self.empty = self.stale = self.beyond = 0
        self.decide_ns: list[int] = []

    def perceive(self, snap: Snapshot) -> Perception:
        """Observe → delay: the step's delayed view, and what the shield allows in it."""
        step = self.steps
        self.steps += 1
        self.injector.send(step, snap.others)
        view = self.injector.view(step)
        assessment = None
        if self.traffic is not None:
            if isinstance(self.traffic, CommitmentShield):
                self.traffic.now_s = snap.time_s
            assessment = self.traffic.assess(snap.ego, view)
        return Perception(step, snap, view, assessment)

    def act(self, seen: Perception, proposed: int, enforce: bool = True) -> Decision:
        """Shield → actuate: the verdict on ``proposed`` and the acceleration applied
        over the next decision period (SUMO's driver needs no command). ``enforce``
        False applies ``proposed`` whatever the verdict (an unshielded learner that
        is shown the mask; nothing is counted then)."""
        verdict = None
        applied = proposed
        if self.traffic is not None and seen.assessment is not None:
            verdict = self.traffic.choose(seen.assessment, proposed)
            if not enforce:
                return self._actuate(seen, None, proposed)
            applied = verdict.action
            self.decide_ns.append(verdict.decide_ns)
            self.interventions += verdict.intervened
            # Beyond the loss bound the shield knows nothing and fails closed by
            # design: counted apart from empty sets within the bound.
            if self.injector.beyond_bound(seen.step):
                self.beyond += 1
            else:
                self.empty += verdict.empty
            k = self.scenario.delay_steps
            self.stale += seen.view is not None and seen.view.age > k
        return self._actuate(seen, verdict, applied)

    def _actuate(self, seen: Perception, verdict: Verdict | None, applied: int) -> Decision:
        ego = seen.snapshot.ego
        if applied >= 0:
            a = self.accel[applied]
        else:
            traffic = self.traffic
            inside = traffic.inside(ego) if isinstance(traffic, CommitmentShield) else None
            a = fail_safe_acceleration(ego, self.scenario, inside)
        if not self.by_sumo:
            self.sim.set_ego_speed_profile(a)
            ghosts = None if seen.view is None else seen.view.observations
            self.sim.show_verdict(ego_verdict(verdict), ghosts)
        proposed = applied if verdict is None else verdict.proposed
        return Decision(verdict, proposed, applied, a)

    def counts(self) -> dict[str, Any]:
        """What the run reports about the shield, by :class:`RunResult` field."""
        decide_ns = self.decide_ns
        return {
            "steps": self.steps,
            "interventions": self.interventions,
            "empty_allowed_steps": self.empty,
            "beyond_bound_steps": self.beyond,
            "stale_observation_steps": self.stale,
            "shield_decide_us_mean": (
                round(float(np.mean(decide_ns)) / 1000, 2) if decide_ns else None
            ),
        }

    def advance(self) -> tuple[tuple[CollisionRecord, ...], float | None]:
        """The SUMO steps of one decision period: their collisions, and the time the
        ego arrived at if it did (the period ends there)."""
        collisions: list[CollisionRecord] = []
        for _ in range(self.scenario.steps_per_decision):
            collisions.extend(self.sim.step())
            if self.sim.ego_arrived:
                return tuple(collisions), self.sim.time_s
        return tuple(collisions), None


@dataclass(frozen=True, slots=True)
class Perception:
    """What a decision step starts from: its index, the snapshot, the delayed view
    (None: nothing known), and the shield's allowed set (None: unshielded)."""

    step: int
    snapshot: Snapshot
    view: DelayedView | None
    assessment: Assessment | None

    @property
    def allowed(self) -> int:
        """The allowed actions as a bit mask (every action when unshielded)."""
        if self.assessment is None:
            return (1 << len(TRAFFIC_LABELS)) - 1
        return self.assessment.allowed


@dataclass(frozen=True, slots=True)
class Decision:
    """What a decision step did: the verdict (None: unshielded), the proposed and
    applied actions (-1: the fail-safe), the acceleration applied."""

    verdict: Verdict | None
    proposed: int
    applied: int
    acceleration_mps2: float


def drive(
    config: RunConfig,
    shield: BoundShield | None,
    sim: Simulator,
    sink: Sink,
    start_wall: float | None = None,
    world: World | None = None,
) -> RunResult:
    """The loop of one run over any :class:`Simulator` (a fake one in unit tests);
    ``world`` is handed to the sink (the recorder draws its geometry)."""
    start_wall = time.perf_counter() if start_wall is None else start_wall
    sc = config.scenario
    if config.ego_driver is EgoDriver.SUMO and config.agent is not None:
        raise ConfigError(
            "A run of SUMO's own driver takes no controller (--agent); SUMO drives the ego."
        )
    control = EgoControl(config, shield, sim)
    agent = config.agent if config.agent is not None else RecklessAgent(sc.ego.target_speed_mps)
    identity = run_identity(config, shield)
    tally = Tally()
    sink.start(config, run_meta(identity, shield), shield, world)
    while sim.time_s < sc.end_s and not sim.ego_arrived:
        snap = sim.observe() if sim.ego_departed else None
        if snap is None:
            sim.step()
            continue
        seen = control.perceive(snap)  # observe -> delay
        proposed = propose(agent, snap.ego, seen.view, sc.ego, snap.time_s)
        decision = control.act(seen, proposed)  # shield -> actuate
        collisions, arrived_at = control.advance()
        tally.add(snap, collisions, arrived_at)
        sink.record(step_record(seen, proposed, decision, collisions))  # record
    result = RunResult(
        **identity,
        assumptions=None if shield is None else shield.assumptions_text,
        **control.counts(),
        **tally.fields(sc.decision_period_s),
        wall_s=round(time.perf_counter() - start_wall, 2),
        agent=None if config.agent is None else agent_name(config.agent),
    )
    sink.close(result)
    return result


def run_identity(config: RunConfig, shield: BoundShield | None) -> dict[str, Any]:
    """What a run is, by :class:`RunResult` field: the fields its recording's
    metadata and its result share."""
    sc = config.scenario
    budget = None if shield is None else shield.budget
    return {
        "scenario": sc.name,
        "seed": sc.seed,
        "delay": sc.delay_steps,
        "info_model": config.info_model.value,
        "shielded": shield is not None,
        "shield_delay": None if budget is None else budget.bound,
        "unsound": budget is not None and budget.unsound,
        "others": config.others.value,
        "ego_driver": config.ego_driver.value,
    }


def run_meta(identity: dict[str, Any], shield: BoundShield | None) -> dict[str, Any]:
    """The metadata a sink starts with: the run's identity, its shield's artifact
    hash and assumptions, and this package's version."""
    return {
        **identity,
        "shield_artifact_hash": None if shield is None else shield.spec_hash,
        "assumptions": None if shield is None else shield.assumptions_text,
        "sumoshield_version": __version__,
    }


def step_record(
    seen: Perception,
    proposed: int,
    decision: Decision,
    collisions: tuple[CollisionRecord, ...],
) -> StepRecord:
    """What a sink records of one decision step."""
    return StepRecord(
        seen.step,
        seen.snapshot.time_s,
        seen.snapshot,
        None if seen.view is None else seen.view.observations,
        decision.verdict,
        proposed,
        decision.applied,
        decision.acceleration_mps2,
        collisions,
    )


@dataclass(slots=True)
class Tally:
    """What a run measures of the ego and the traffic, one decision step at a time."""

    waited: int = 0
    users_seen: list[int] = dataclasses.field(default_factory=list)
    min_dist: float = math.inf
    pairs: set[frozenset[str]] = dataclasses.field(default_factory=set)
    records: list[tuple[float, str, str, str]] = dataclasses.field(default_factory=list)
    depart_t: float | None = None
    arrive_t: float | None = None

    def add(
        self,
        snap: Snapshot,
        collisions: tuple[CollisionRecord, ...],
        arrived_at: float | None,
    ) -> None:
        """One decision step: its snapshot, the collisions of its period, and the
        time the ego arrived at if it did."""
        if self.depart_t is None:
            self.depart_t = snap.time_s
        self.arrive_t = arrived_at if arrived_at is not None else self.arrive_t
        for c in ego_collisions(collisions):
            if c.pair not in self.pairs:
                self.pairs.add(c.pair)
                self.records.append((c.time_s, c.collider, c.victim, c.kind))
        if snap.others:
            ex, ey = snap.ego.x_m, snap.ego.y_m
            d = min(math.hypot(u.x_m - ex, u.y_m - ey) for u in snap.others)
            self.min_dist = min(self.min_dist, d)
        self.users_seen.append(len(snap.others))
        self.waited += snap.ego.speed_mps < STOPPED_MPS

    def fields(self, decision_period_s: float) -> dict[str, Any]:
        """What was measured, by :class:`RunResult` field."""
        depart_t, arrive_t = self.depart_t, self.arrive_t
        arrived = arrive_t is not None and depart_t is not None and not self.pairs
        travel = None
        if arrived and arrive_t is not None and depart_t is not None:
            travel = round(arrive_t - depart_t, 1)
        users = self.users_seen
        return {
            "collisions": len(self.pairs),
            "arrived": arrived,
            "ego_travel_time_s": travel,
            "waited_s": round(self.waited * decision_period_s, 1),
            "min_distance_m": None if math.isinf(self.min_dist) else round(self.min_dist, 3),
            "road_users_mean": round(float(np.mean(users)), 2) if users else 0.0,
            "collision_records": tuple(self.records),
        }


def ego_collisions(collisions: tuple[CollisionRecord, ...]) -> list[CollisionRecord]:
    """The collisions the ego is a party to."""
    return [c for c in collisions if EGO_ID in c.pair]
