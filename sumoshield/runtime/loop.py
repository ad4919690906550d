"""One shielded (or unshielded) SUMO run: a pure function from config to result.

Each decision step: **observe** (one batched read) → **delay** (the injector's
view of the other road users) → **shield** (the traffic shield's verdict on the
reckless agent's proposal) → **actuate** (the chosen action's acceleration,
applied exactly over the decision period) → **record** (a :class:`Sink`).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from sumoshield import __version__
from sumoshield.errors import ConfigError
from sumoshield.games.solve import InfoModel
from sumoshield.games.spec import ShieldSpec, load_spec
from sumoshield.runtime.agent import RecklessAgent
from sumoshield.runtime.delay import DelayedObservation, DelayInjector
from sumoshield.runtime.traffic import KindShield, TrafficShield, Verdict
from sumoshield.shield.artifact import cache_dir, cache_name, find_cached, save_artifact
from sumoshield.shield.shield import Shield
from sumoshield.shield.synth import synthesize
from sumoshield.sim.scenario import DelayMode, RoadUserKind, Scenario
from sumoshield.sim.session import OthersMode, SumoSession
from sumoshield.sim.shields import (
    SumoGame,
    SumoShieldParams,
    bind,
    check_matches,
    pedestrian_distance,
    scenario_geometry,
)
from sumoshield.sim.snapshot import CollisionRecord, Snapshot

EGO_ID = "ego"

DROP_MARGIN_STEPS = 3
"""Extra delays a shield is solved for when messages may be lost."""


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
    """

    scenario: Scenario
    shielded: bool = True
    info_model: InfoModel = InfoModel.EGO_EXACT
    others: OthersMode = OthersMode.SUMO
    shield_spec: Path | None = None
    shield_delay: int | None = None
    allow_unsound: bool = False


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


def shield_spec_for(config: RunConfig) -> Path:
    """The spec to use: ``--shield``, else the scenario's (its ``-full`` sibling
    for the full-state model, whose knowledge states need a coarser grid)."""
    if config.shield_spec is not None:
        return config.shield_spec
    spec = config.scenario.shield
    if spec is None:
        raise ConfigError(
            f"Scenario {config.scenario.source.name} names no shield; set its 'shield' key "
            "or pass --shield."
        )
    full = spec.with_name(f"{spec.stem}-full{spec.suffix}")
    if config.info_model is InfoModel.FULL_STATE and full.is_file():
        return full
    return spec


@functools.lru_cache(maxsize=8)
def _spec(path: Path) -> ShieldSpec:
    return load_spec(path)


@functools.lru_cache(maxsize=8)
def load_shield(spec_path: Path, info_model: InfoModel, delay: int, quiet: bool = False) -> Shield:
    """The cached shield for a spec, synthesised (once) if the cache has none."""
    import sys

    spec = _spec(spec_path)
    found = find_cached(spec.game, spec.spec_hash, info_model.value, delay)
    if found is not None:
        return _load_file(found, spec.spec_hash, info_model)
    if not quiet:
        print(
            f"sumoshield: synthesising {spec.path.name} ({info_model.value}, delays 0..{delay}) "
            f"into {cache_dir()} ...",
            file=sys.stderr,
        )
    artifact, _ = synthesize(spec, delay, info_model)
    save_artifact(
        artifact, cache_dir() / cache_name(spec.game, spec.spec_hash, info_model.value, delay)
    )
    return Shield(artifact)


@functools.lru_cache(maxsize=4)
def _load_file(path: Path, spec_hash: str, info_model: InfoModel) -> Shield:
    """One artifact file loaded once, whatever delay the runs using it need."""
    return Shield.load(path, {"spec_hash": spec_hash, "info_model": info_model.value})


def _kind_shield(
    spec_path: Path, scenario: Scenario, info_model: InfoModel, delay: int, quiet: bool
) -> KindShield:
    spec = _spec(spec_path)
    if spec.game in REFERENCE_GAMES:
        return _reference_kind(spec, scenario, info_model, delay, quiet)
    if not isinstance(spec.parameters, SumoShieldParams):
        raise ConfigError(
            f"Shield spec {spec_path.name} is a {spec.game} game, not a SUMO shield; "
            "use shields/sumo-intersection.toml or shields/sumo-crosswalk.toml."
        )
    game = bind(spec.game, spec.parameters, scenario)
    built_for = _built_for(spec)
    check_matches(spec_path.name, built_for.params, game.params)
    shield = load_shield(spec.path, info_model, delay, quiet)
    return KindShield(game.kind, shield, game, _phantoms(game))


REFERENCE_GAMES = {"paper-intersection": "sumo-intersection", "paper-crosswalk": "sumo-crosswalk"}
"""The paper's games that can shield a SUMO run, and the SUMO game giving their geometry."""


def _reference_kind(
    spec: ShieldSpec, scenario: Scenario, info_model: InfoModel, delay: int, quiet: bool
) -> KindShield:
    from sumoshield.runtime.reference import reference_kind

    if info_model is not InfoModel.FULL_STATE:
        raise ConfigError(
            f"The reference game of shield spec {spec.path.name} has the full-state model "
            "only; pass --info-model full-state."
        )
    game = bind(REFERENCE_GAMES[spec.game], SumoShieldParams(), scenario)
    shield = load_shield(spec.path, info_model, delay, quiet)
    return reference_kind(shield, game, spec.parameters)


@functools.lru_cache(maxsize=8)
def _built_for(spec: ShieldSpec) -> SumoGame:
    """The game a spec was derived for (from the scenario it names)."""
    return bind(spec.game, spec.parameters, _spec_scenario(spec))


def _spec_scenario(spec: ShieldSpec) -> Scenario:
    from sumoshield.sim.scenario import load_scenario

    return load_scenario((spec.path.parent / spec.parameters.scenario).resolve())


_PHANTOMS: dict[tuple[Any, ...], tuple[int, ...]] = {}


def _phantoms(game: SumoGame) -> tuple[int, ...]:
    """Cells where a road user not seen yet may be (see :mod:`sumoshield.runtime.traffic`).

    Computed once per game and departure points (the network is read for them).
    """
    departures = tuple(
        (f.route[0], f.depart_pos_m, f.length_m, f.width_m)
        for f in game.scenario.flows
        if f.kind is RoadUserKind.PERSON
    )
    key = (repr(game.params), game.scenario.network, departures)
    if key not in _PHANTOMS:
        _PHANTOMS[key] = _phantom_cells(game)
    return _PHANTOMS[key]


def _phantom_cells(game: SumoGame) -> tuple[int, ...]:
    p = game.params
    if p.vehicle is not None:
        top = (p.vehicle.n_d - 1) * p.vehicle.n_v
        return tuple(range(top, top + p.vehicle.n_v))
    assert p.pedestrian is not None
    import sumolib
    from sumolib.geomhelper import positionAtShapeOffset

    net = sumolib.net.readNet(str(game.scenario.network), withPedestrianConnections=True)
    cells = set()
    for flow in game.scenario.flows:
        if flow.kind is not RoadUserKind.PERSON:
            continue
        edge = net.getEdge(flow.route[0])
        lane = next(la for la in edge.getLanes() if la.allows("pedestrian"))
        pos = flow.depart_pos_m if flow.depart_pos_m is not None else 0.0
        x, y = positionAtShapeOffset(lane.getShape(), min(pos, lane.getLength()))
        size = max(flow.length_m, flow.width_m)
        # Anywhere across the sidewalk's width: take the nearest point to the region.
        centre = pedestrian_distance(
            game.geometry.crossings[0], game.crossing_width_m, size, np.array(x), np.array(y)
        )
        nearest = max(0.0, float(centre) - lane.getWidth() / 2)
        cells.add(int(p.pedestrian.cell(np.array(nearest))))
    return tuple(sorted(cells))


def run(config: RunConfig, sink: Sink | None = None, quiet: bool = False) -> RunResult:
    """Run one scenario to the ego's arrival or the scenario's duration."""
    start_wall = time.perf_counter()
    sink = sink or NullSink()
    sc = config.scenario
    k = sc.delay_steps
    shield_delay = config.shield_delay if config.shield_delay is not None else k
    traffic: TrafficShield | None = None
    if config.shielded:
        if k > shield_delay and not config.allow_unsound:
            raise ConfigError(
                f"The 'delay_steps' parameter of scenario {sc.source.name} is {k}, above the "
                f"shield's bound {shield_delay}; pass --allow-unsound to run it anyway."
            )
        kinds = {f.kind for f in sc.flows}
        spec_path = shield_spec_for(config)
        # With lossy delivery an older observation stands in for a lost one; strategies
        # for a few more rounds of delay keep that sound instead of failing closed.
        solve_to = shield_delay + (DROP_MARGIN_STEPS if sc.delay_mode is DelayMode.DROP else 0)
        ks = [_kind_shield(spec_path, sc, config.info_model, solve_to, quiet)]
        if {s.kind for s in ks} != kinds:
            raise ConfigError(
                f"Shield spec {spec_path.name} covers {ks[0].kind.value}s, but scenario "
                f"{sc.source.name} has {', '.join(sorted(x.value for x in kinds))} flows."
            )
        traffic = TrafficShield(ks, shield_delay, config.info_model, trust_stale=k > shield_delay)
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
    steps = interventions = empty = stale = 0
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
            collision_records=tuple(records),
        )
        sink.close(result)
    return result
