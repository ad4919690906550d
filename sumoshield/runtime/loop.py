"""One shielded (or unshielded) SUMO run: a pure function from config to result.

Each decision step: **observe** (one batched read) → **delay** (the injector's
view of the other road users) → **shield** (the traffic shield's verdict on the
reckless agent's proposal) → **actuate** (the chosen action's acceleration,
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

from sumoshield import __version__
from sumoshield.games.solve import InfoModel
from sumoshield.runtime.agent import RecklessAgent
from sumoshield.runtime.binding import traffic_shield
from sumoshield.runtime.delay import DelayedObservation, DelayInjector
from sumoshield.runtime.traffic import Verdict
from sumoshield.sim.scenario import Scenario
from sumoshield.sim.session import OthersMode, SumoSession
from sumoshield.sim.shields import (
    scenario_geometry,
)
from sumoshield.sim.snapshot import CollisionRecord, Snapshot

EGO_ID = "ego"

WAITING_SPEED_MPS = 0.1
"""Below this speed the ego counts as waiting (:attr:`RunResult.waited_s`)."""


class EgoDriver(enum.Enum):
    """Who drives the ego.

    ``RECKLESS`` is the agent the shield corrects; ``SUMO`` is SUMO's own driver
    model (right of way, perfect information): the baseline a shield's
    permissiveness is measured against. A SUMO-driven run is never shielded.
    """

    RECKLESS = "reckless"
    SUMO = "sumo"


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
        ego_driver: Who drives the ego.
    """

    scenario: Scenario
    shielded: bool = True
    info_model: InfoModel = InfoModel.EGO_EXACT
    others: OthersMode = OthersMode.SUMO
    shield_spec: Path | None = None
    shield_delay: int | None = None
    allow_unsound: bool = False
    ego_driver: EgoDriver = EgoDriver.RECKLESS


@dataclass(frozen=True, slots=True)
class RunResult:
    """What a run measured; ``as_json()`` is the CLI's ``--json`` object."""

    scenario: str
    delay: int
    seed: int
    shielded: bool
    info_model: str
    others: str
    shield_delay: int | None
    steps: int
    collisions: int
    interventions: int
    empty_allowed_steps: int
    stale_observation_steps: int
    ego_travel_time_s: float | None
    min_distance_m: float | None
    wall_s: float
    shield_decide_us_mean: float | None
    road_users_mean: float
    ego_driver: str
    arrived: bool
    waited_s: float
    collision_records: tuple[tuple[float, str, str, str], ...] = ()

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

    def start(self, config: RunConfig, meta: dict[str, Any]) -> None: ...

    def record(self, step: StepRecord) -> None: ...

    def close(self, result: RunResult) -> None: ...


class NullSink:
    """Records nothing."""

    def start(self, config: RunConfig, meta: dict[str, Any]) -> None:
        pass

    def record(self, step: StepRecord) -> None:
        pass

    def close(self, result: RunResult) -> None:
        pass


def run(config: RunConfig, sink: Sink | None = None, quiet: bool = False) -> RunResult:
    """Run one scenario to the ego's arrival or the scenario's duration."""
    start_wall = time.perf_counter()
    sink = sink or NullSink()
    sc = config.scenario
    k = sc.delay_steps
    shield_delay = config.shield_delay if config.shield_delay is not None else k
    traffic = (
        traffic_shield(
            sc, config.info_model, config.shield_spec, shield_delay, config.allow_unsound, quiet
        )
        if config.shielded
        else None
    )
    agent = RecklessAgent(sc.ego.target_speed_mps)
    injector = DelayInjector(k, sc.delay_mode, sc.drop_probability, seed=sc.seed + 7919)
    accel = {0: -sc.ego.decel_mps2, 1: 0.0, 2: sc.ego.accel_mps2}
    meta = {
        "scenario": sc.name,
        "seed": sc.seed,
        "delay": k,
        "info_model": config.info_model.value,
        "shielded": config.shielded,
        "others": config.others.value,
        "shield_artifact_hash": None
        if traffic is None
        else next(iter(traffic.kinds.values())).shield.artifact.meta["spec_hash"],
        "sumoshield_version": __version__,
    }
    steps = interventions = empty = stale = waiting = 0
    decide_ns: list[int] = []
    users_seen: list[int] = []
    min_dist = math.inf
    pairs: set[frozenset[str]] = set()
    records: list[tuple[float, str, str, str]] = []
    depart_t: float | None = None
    arrive_t: float | None = None
    geometry = scenario_geometry(sc)[0]
    with SumoSession(sc, config.others, geometry=geometry) as sim:
        sink.start(config, meta)
        n_steps = sc.steps_per_decision
        while sim.time_s < sc.duration_s and not sim.ego_arrived:
            if not sim.ego_departed:
                sim.step()
                continue
            snap = sim.observe()
            if snap is None:
                sim.step()
                continue
            if depart_t is None:
                depart_t = snap.time_s
            # observe -> delay
            injector.send(steps, snap.others)
            view = injector.view(steps)
            # shield
            proposed = agent.propose(snap.ego.speed_mps)
            verdict = None
            applied = proposed
            if traffic is not None:
                verdict = traffic.decide(snap.ego, view, proposed)
                applied = verdict.action
                decide_ns.append(verdict.decide_ns)
                interventions += verdict.intervened
                empty += verdict.empty
                stale += verdict.stale > 0
            # actuate
            a = accel[applied] if applied >= 0 else -sc.ego.emergency_decel_mps2
            sim.set_ego_speed_profile(a)
            step_collisions: list[CollisionRecord] = []
            for _ in range(n_steps):
                step_collisions.extend(sim.step())
                if sim.ego_arrived:
                    arrive_t = sim.time_s
                    break
            for c in step_collisions:
                if EGO_ID in c.pair and c.pair not in pairs:
                    pairs.add(c.pair)
                    records.append((c.time_s, c.collider, c.victim, c.kind))
            if snap.others:
                ex, ey = snap.ego.x_m, snap.ego.y_m
                d = min(math.hypot(u.x_m - ex, u.y_m - ey) for u in snap.others)
                min_dist = min(min_dist, d)
            users_seen.append(len(snap.others))
            waiting += snap.ego.speed_mps < WAITING_SPEED_MPS
            # record
            sink.record(
                StepRecord(
                    steps,
                    snap.time_s,
                    snap,
                    view,
                    verdict,
                    proposed,
                    applied,
                    a,
                    tuple(step_collisions),
                )
            )
            steps += 1
        result = RunResult(
            scenario=sc.name,
            delay=k,
            seed=sc.seed,
            shielded=config.shielded,
            info_model=config.info_model.value,
            others=config.others.value,
            shield_delay=shield_delay if config.shielded else None,
            steps=steps,
            collisions=len(pairs),
            interventions=interventions,
            empty_allowed_steps=empty,
            stale_observation_steps=stale,
            ego_travel_time_s=None if arrive_t is None or depart_t is None else arrive_t - depart_t,
            min_distance_m=None if math.isinf(min_dist) else round(min_dist, 3),
            wall_s=round(time.perf_counter() - start_wall, 4),
            shield_decide_us_mean=round(float(np.mean(decide_ns)) / 1000, 2) if decide_ns else None,
            road_users_mean=round(float(np.mean(users_seen)), 2) if users_seen else 0.0,
            ego_driver=config.ego_driver.value,
            arrived=arrive_t is not None and not pairs,
            waited_s=round(waiting * sc.decision_period_s, 3),
            collision_records=tuple(records),
        )
        sink.close(result)
    return result
