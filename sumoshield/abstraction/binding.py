"""From a run's world and a shield spec to one immutable :class:`BoundShield`.

:func:`bind_shield` is handed the run's :class:`~sumoshield.abstraction.world.World`
(made once by the run), finds the spec (``--shield`` or the scenario's), checks that
it was derived for this scenario's physical parameters, loads the shield from
the cache or synthesises it once, and places the phantoms for road users not
seen yet. Everything a run, a recording or a sweep needs to know about the
shield is on the returned object; nothing works those values out again.

What a process reuses between runs (parsed specs, loaded shield files, network
geometry, derived games, phantoms) lives in one explicit :class:`ShieldCache`,
owned by whoever decides its lifetime: a run makes its own unless given one; a
sweep worker keeps one for all its runs.
"""

from __future__ import annotations

import dataclasses
import sys
from collections import OrderedDict
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from sumoshield.abstraction.cells import KindShield
from sumoshield.abstraction.derive import (
    SumoGame,
    SumoShieldParams,
    check_matches,
    spec_kind,
)
from sumoshield.abstraction.kinds import (
    AUTO_GAMES,
    AUTO_SUFFIX,
    auto_spec,
    auto_spec_path,
    load_any_spec,
    spec_scenario_path,
    sumo_kinds,
)
from sumoshield.abstraction.occupancy import KindOccupancy, drop, near_jump, tracked_to_the_range
from sumoshield.abstraction.phantoms import Phantoms, phantom_cells
from sumoshield.abstraction.world import World
from sumoshield.data import locate
from sumoshield.errors import ConfigError
from sumoshield.games.longitudinal import TRAFFIC_LABELS
from sumoshield.games.solve import InfoModel
from sumoshield.games.spec import GameKind, ShieldSpec
from sumoshield.shield.artifact import cache_dir, cache_name, save_artifact
from sumoshield.shield.cache import load_cached
from sumoshield.shield.shield import Shield
from sumoshield.shield.synth import stderr_log, stderr_progress, synthesize
from sumoshield.sim.budget import DelayBudget
from sumoshield.sim.geometry import (
    ConflictGeometry,
    conflict_geometry,
    merge_refusal,
)
from sumoshield.sim.network import read_network
from sumoshield.sim.scenario import (
    PedestrianSignals,
    RightOfWay,
    RoadUserKind,
    Scenario,
    load_scenario,
    pedestrian_signals_refusal,
    read_scenario,
    right_of_way_refusal,
)

WORLDS_KEPT = 8
"""Worlds a :class:`ShieldCache` keeps (a sweep worker's runs move from scenario to scenario)."""

REFERENCE_GAMES = {"paper-intersection": "sumo-intersection", "paper-crosswalk": "sumo-crosswalk"}
"""The paper's games that can shield a SUMO run, and the SUMO game giving their geometry."""


@dataclass(frozen=True, eq=False)
class BoundShield:
    """A shield bound to one run: everything the loop, the recorder and a sweep read.

    Attributes:
        kinds: One shield per kind of road user in the scenario: the solved
            tables (:class:`KindShield`, the full-state model), or the occupancy
            times the composed shield reads (:class:`KindOccupancy`, ego-exact).
        spec_path: The shield spec used.
        spec_hash: Its hash (also in the artifact's metadata).
        info_model: Ego-exact or full state.
        budget: The run's delays: the injected one, the shield's bound ``k`` and
            the horizon ``H`` it is solved to, and whether the run is unsound.
        assumptions: The environment assumptions the shield is sound under.
        world: The run's world it is bound to: its scenario, network and
            conflict geometry (the session and the recorder read them from here).
    """

    kinds: tuple[KindShield | KindOccupancy, ...]
    spec_path: Path
    spec_hash: str
    info_model: InfoModel
    budget: DelayBudget
    assumptions: tuple[tuple[str, str], ...] = ()
    world: World | None = None

    @property
    def scenario(self) -> Scenario | None:
        """The scenario it is bound to (None: not bound to a world)."""
        return None if self.world is None else self.world.scenario

    @property
    def geometry(self) -> ConflictGeometry | None:
        """Its conflict geometry (None: not bound to a world)."""
        return None if self.world is None else self.world.geometry

    @property
    def composed(self) -> bool:
        """Ego-exact: the composed shield over occupancy times
        (:mod:`sumoshield.runtime.commitment`); else the tables, intersected."""
        return all(isinstance(k, KindOccupancy) for k in self.kinds)

    @property
    def assumptions_text(self) -> str:
        """``pedestrians=route-following, vehicles=route-following`` (for rows and logs)."""
        return ", ".join(f"{k}={v}" for k, v in self.assumptions)

    @property
    def keep_walking_mps(self) -> float:
        """The least speed ``keep-walking`` pedestrians keep on a crossing (0: the
        shield does not assume it; only a composed shield reads it)."""
        return max(
            (k.keep_walking_mps for k in self.kinds if isinstance(k, KindOccupancy)), default=0.0
        )

    @property
    def labels(self) -> tuple[str, ...]:
        first = self.kinds[0] if self.kinds else None
        return first.shield.labels if isinstance(first, KindShield) else TRAFFIC_LABELS


@dataclass
class ShieldCache:
    """What a process reuses between runs; one object, owned by its user.

    Args:
        max_shields: Shield files kept loaded at once (a full-state shield is
            about 0.5 GB in memory; the least recently used is dropped).
    """

    max_shields: int = 4
    _specs: dict[tuple[Path, str | None], ShieldSpec] = field(default_factory=dict)
    _shields: OrderedDict[tuple[str, str, int], Shield] = field(default_factory=OrderedDict)
    _geometry: dict[tuple[Any, ...], ConflictGeometry] = field(default_factory=dict)
    _scenarios: dict[Path, Scenario] = field(default_factory=dict)
    _worlds: dict[Scenario, World] = field(default_factory=dict)
    _phantoms: dict[tuple[Any, ...], Phantoms] = field(default_factory=dict)
    _occupancy: dict[tuple[Any, ...], KindOccupancy] = field(default_factory=dict)

    def scenario(self, name_or_path: str | Path) -> Scenario:
        """A scenario, loaded once per file (:func:`~sumoshield.sim.scenario.load_scenario`:
        a bundled name or a TOML path). A run's scenario and the one its shield's
        spec names are often one file: it is read once for both (:meth:`scenario_file`)."""
        key = locate(name_or_path, "scenarios")
        if "\0" not in str(key):  # resolve() raises on one; the reader says it is missing
            key = key.resolve()
        found = self._scenarios.get(key)
        if found is None:
            found = self._scenarios[key] = load_scenario(name_or_path)
        return found

    def scenario_file(self, path: Path) -> Scenario:
        """The scenario of the file a shield spec names, loaded once per file (keyed
        on the path it is handed, which :meth:`scenario` shares)."""
        key = path.resolve()
        found = self._scenarios.get(key)
        if found is None:
            found = self._scenarios[key] = read_scenario(key)
        return found

    def world(self, scenario: Scenario) -> World:
        """The world of a scenario, made once per scenario (equal scenarios share it)
        and its conflict geometry once per network and routes (:meth:`geometry`)."""
        found = self._worlds.get(scenario)
        if found is None:
            geometry = self.geometry(scenario)
            found = self._worlds[scenario] = World(
                scenario, read_network(scenario.network), geometry
            )
            while len(self._worlds) > WORLDS_KEPT:
                del self._worlds[next(iter(self._worlds))]
        return found

    @property
    def kinds(self) -> dict[str, GameKind]:
        """The game kinds a spec may name, the SUMO ones derived from this cache's worlds."""
        return sumo_kinds(self.spec_game)

    def spec_game(self, game: str, params: SumoShieldParams, spec_dir: Path) -> SumoGame:
        """The game a SUMO spec was derived for, from the world of the scenario it
        names (loaded once): what its hash, its size and its build read."""
        path = spec_scenario_path(params, spec_dir)
        return self.world(self.scenario_file(path)).game(game, params)

    def spec(self, path: Path, pedestrians: str | None = None) -> ShieldSpec:
        """A shield spec, parsed once (an auto spec's path: derived from its scenario,
        with ``pedestrians`` for the scenario's pedestrian assumption if given)."""
        path = Path(path).resolve()
        key = (path, pedestrians)
        if key not in self._specs:
            if path.name.endswith(AUTO_SUFFIX) and not path.is_file():
                source = path.with_name(path.name.removesuffix(AUTO_SUFFIX) + ".toml")
                world = self.world(self.scenario_file(source))
                self._specs[key] = auto_spec(
                    world.scenario, world.crossing_kinds, world.crossing_top_speed_mps,
                    pedestrians, self.kinds,
                )  # fmt: skip
            else:
                self._specs[key] = load_any_spec(path, self.kinds)
        return self._specs[key]

    def geometry(self, scenario: Scenario) -> ConflictGeometry:
        """Conflict geometry, computed once per what it depends on: the network, the
        ego, the flows (their speeds too: a zone's top speed is the flow's, but not
        their densities), the sensing range and the decision period; not the seed,
        the delay or the assumptions, so a sweep's runs of one scenario share it."""
        key = (
            scenario.network, scenario.ego, tuple(replace(f, per_h=0.0) for f in scenario.flows),
            scenario.sensing_range_m, scenario.decision_period_s, scenario.source,
        )  # fmt: skip
        if key not in self._geometry:
            self._geometry[key] = conflict_geometry(scenario)
        return self._geometry[key]

    def built_for(self, spec: ShieldSpec) -> SumoGame:
        """The game a SUMO spec was derived for (from the scenario it names)."""
        params = spec.parameters
        assert isinstance(params, SumoShieldParams)
        return self.spec_game(spec.game, params, spec.path.parent)

    def shield(
        self, spec: ShieldSpec, info_model: InfoModel, horizon: int, quiet: bool = False
    ) -> Shield:
        """The cached shield for a spec covering ``0 .. horizon``, synthesised once if missing.

        A shield file already loaded for a larger delay serves smaller ones. A file
        read from the shield cache is checked first (:func:`~sumoshield.shield.cache.
        load_cached`: a bad one is set aside); one synthesised here is used as built.
        """
        for (spec_hash, model, k), loaded in reversed(self._shields.items()):
            if spec_hash == spec.spec_hash and model == info_model.value and k >= horizon:
                self._shields.move_to_end((spec_hash, model, k))
                return loaded
        shield = load_cached(spec, info_model, horizon)
        if shield is None:
            if not quiet:
                print(
                    f"sumoshield: synthesising {spec.path.name} ({info_model.value}, "
                    f"delays 0..{horizon}) into {cache_dir()} ...",
                    file=sys.stderr,
                )
            log, progress = (None, None) if quiet else (stderr_log, stderr_progress)
            artifact, _ = synthesize(spec, horizon, info_model, progress=progress, log=log)
            found = cache_dir() / cache_name(spec.game, spec.spec_hash, info_model.value, horizon)
            if log is not None:
                log(f"writing {artifact.nbytes / 1e6:,.0f} MB to {found}")
            save_artifact(artifact, found)
            shield = Shield(artifact, where=str(found))
        self._shields[(spec.spec_hash, info_model.value, shield.max_delay)] = shield
        while len(self._shields) > self.max_shields:
            self._shields.popitem(last=False)
        return shield

    def drop_shields(self) -> None:
        """Forget the loaded shield files (they are the large part)."""
        self._shields.clear()

    def phantoms(self, game: SumoGame, scheduled: bool = False) -> Phantoms:
        """Phantom cells of a game (the network is read for them), computed once
        (``scheduled``: for the composed shield, which reads the demand's schedule)."""
        key = (
            scheduled,
            game.scenario.begin_s,
            repr(game.params),
            game.scenario.network,
            tuple(
                (
                    f.id,
                    f.route,
                    f.depart_pos_m,
                    f.depart_pos_max_m,
                    f.depart_speed_max_mps,
                    f.length_m,
                    f.width_m,
                )
                for f in game.scenario.flows
            ),
        )
        if key not in self._phantoms:
            self._phantoms[key] = phantom_cells(game, scheduled)
        return self._phantoms[key]

    def occupancy(self, game: SumoGame) -> KindOccupancy:
        """Occupancy times of a game's cells and phantoms, computed once (walkers
        tracked as far as they are seen: :func:`tracked_to_the_range`)."""
        game = tracked_to_the_range(game)
        phantoms = self.phantoms(game, scheduled=True)
        key = (
            repr(game.params), game.scenario.network, phantoms,
            near_jump(game.geometry), drop(game.geometry),
        )  # fmt: skip
        if key not in self._occupancy:
            self._occupancy[key] = KindOccupancy.build(game, phantoms)
        found = self._occupancy[key]
        if found.game is not game:  # the same numbers; this run's scenario and geometry
            found = KindOccupancy(found.kind, game, phantoms, found.times)
        return found


def shield_spec_for(scenario: Scenario, info_model: InfoModel, override: Path | None) -> Path:
    """The spec to use: ``--shield``, else the scenario's (its ``-full`` sibling
    for the full-state model, whose knowledge states need a coarser grid)."""
    if override is not None:
        return override
    if scenario.shield_auto:
        return auto_spec_path(scenario.source.resolve())
    spec = scenario.shield
    if spec is None:
        raise ConfigError(
            f"Scenario {scenario.source.name} names no shield; set its 'shield' key "
            "or pass --shield."
        )
    full = spec.with_name(f"{spec.stem}-full{spec.suffix}")
    if info_model is InfoModel.FULL_STATE and full.is_file():
        return full
    return spec


def bind_shield(
    world: World,
    info_model: InfoModel,
    spec_override: Path | None,
    budget: DelayBudget,
    cache: ShieldCache,
    quiet: bool = False,
    composed: bool = True,
) -> BoundShield:
    """The shield for a run in ``world`` (its scenario, network and conflict geometry,
    made once by the run) with the delays of ``budget`` (made by
    :meth:`DelayBudget.of`, which refused an unsound run without ``--allow-unsound``):
    sound for its bound, solved to its horizon.

    Ego-exact SUMO shields are composed (:func:`_bind_composed`) unless
    ``composed`` is False: then the solved tables of the spec's one kind are
    bound, as the full-state model always does (and their intersection over road
    users is not promised to stay non-empty).

    Raises:
        ConfigError: If the spec does not match the scenario, or does not cover
            its kinds of road users.
    """
    scenario, geometry = world.scenario, world.geometry
    kinds = world.crossing_kinds
    assumed = scenario.pedestrians.value if scenario.shield_auto and not spec_override else None
    spec = cache.spec(shield_spec_for(scenario, info_model, spec_override), assumed)
    sumo = isinstance(spec.parameters, SumoShieldParams)
    if composed and info_model is InfoModel.EGO_EXACT and sumo:
        return _bind_composed(spec, world, kinds, budget, cache)
    merging = next((c for c in geometry.vehicles if c.merges), None)
    if merging is not None:
        ego_lanes = set(geometry.ego_path.lane_ids)
        lanes = merging.path.lane_ids
        lane = next((la for la in lanes[1:] if la in ego_lanes), lanes[-1])
        why = f"this run's shield is {info_model.value}{'' if composed else ', not composed'}"
        raise merge_refusal(scenario, merging.stream_id, lane, why)
    again = next((c for c in geometry.vehicles if c.place > 0), None)
    if again is not None:
        raise ConfigError(
            f"Vehicle stream {again.stream_id!r} of scenario {scenario.source.name} meets the "
            f"ego's route at {len(geometry.places(again.stream_id))} places; only the composed "
            f"shield (ego-exact) keeps a zone per place, and this run's shield is "
            f"{info_model.value}{'' if composed else ', not composed'}."
        )
    ks = _kind_shield(spec, world, info_model, budget.horizon, cache, quiet)
    if {ks.kind} != kinds:
        raise ConfigError(
            f"Shield spec {spec.path.name} covers {ks.kind.value}s, but scenario "
            f"{scenario.source.name} has {', '.join(sorted(x.value for x in kinds))} flows "
            "crossing the ego's route."
        )
    return BoundShield(
        (ks,),
        spec.path,
        spec.spec_hash,
        info_model,
        budget,
        tuple(sorted((k, v) for k, v in spec.assumptions.items() if k in _kinds_named(kinds))),
        world,
    )


def _bind_composed(
    spec: ShieldSpec,
    world: World,
    kinds: set[RoadUserKind],
    budget: DelayBudget,
    cache: ShieldCache,
) -> BoundShield:
    """The composed shield: one game per kind of road user crossing the ego, all at once.

    The spec's own kind is checked against the scenario as for a solved shield;
    the other kind, if the scenario has it too, takes the same grid parameters.
    Nothing is synthesised: the composed shield reads the games' occupancy times
    (:class:`~sumoshield.abstraction.occupancy.KindOccupancy`), computed here.
    """
    scenario, geometry = world.scenario, world.geometry
    params = spec.parameters
    assert isinstance(params, SumoShieldParams)
    built = cache.built_for(spec).params  # derived already, for the spec's hash
    refusal = right_of_way_refusal(scenario) or pedestrian_signals_refusal(scenario)
    if refusal is not None:
        raise refusal
    own = spec_kind(spec.game)
    games = []
    for kind in sorted(kinds, key=lambda k: k.value):
        name = spec.game if kind is own else AUTO_GAMES[kind]
        game = world.game(name, params)
        if kind is own:  # the ego's axis is not used here (its plans are simulated)
            check_matches(
                spec.path.name, dataclasses.replace(built, ego=game.params.ego), game.params
            )
        games.append(cache.occupancy(game))
    named = _kinds_named(kinds) | ({"vehicles"} if geometry.in_lane else set())
    return BoundShield(
        tuple(games),
        spec.path,
        spec.spec_hash,
        InfoModel.EGO_EXACT,
        budget,
        tuple(sorted((k, v) for k, v in _composed_assumptions(params, scenario) if k in named)),
        world,
    )


def _composed_assumptions(params: SumoShieldParams, scenario: Scenario) -> list[tuple[str, str]]:
    """The spec's assumptions, the vehicles' with right of way where the scenario
    assumes it (``vehicles=route-following+right-of-way:minor-green``), the
    pedestrians' with their signals (``pedestrians=route-following+signals:obeyed``)."""
    out = dict(params.assumptions)
    if scenario.right_of_way is not RightOfWay.NONE:
        out["vehicles"] += f"+right-of-way:{scenario.right_of_way.value}"
    if scenario.pedestrian_signals is not PedestrianSignals.NOT_ASSUMED and "pedestrians" in out:
        out["pedestrians"] += f"+signals:{scenario.pedestrian_signals.value}"
    return list(out.items())


def _kinds_named(kinds: set[RoadUserKind]) -> set[str]:
    """The ``[assumptions]`` keys about the scenario's kinds of road user."""
    return {"vehicles" if k is RoadUserKind.VEHICLE else "pedestrians" for k in kinds}


def _kind_shield(
    spec: ShieldSpec,
    world: World,
    info_model: InfoModel,
    horizon: int,
    cache: ShieldCache,
    quiet: bool,
) -> KindShield:
    if spec.game in REFERENCE_GAMES:
        from sumoshield.abstraction.reference import reference_kind

        if info_model is not InfoModel.FULL_STATE:
            raise ConfigError(
                f"The reference game of shield spec {spec.path.name} has the full-state model "
                "only; pass --info-model full-state."
            )
        game = world.game(REFERENCE_GAMES[spec.game], SumoShieldParams())
        return reference_kind(cache.shield(spec, info_model, horizon, quiet), game, spec.parameters)
    if not isinstance(spec.parameters, SumoShieldParams):
        raise ConfigError(
            f"Shield spec {spec.path.name} is a {spec.game} game, not a SUMO shield; "
            "use a sumo-vehicles or sumo-pedestrians spec (e.g. shields/sumo-intersection.toml)."
        )
    built = cache.built_for(spec).params
    game = world.game(spec.game, spec.parameters)
    check_matches(spec.path.name, built, game.params)
    shield = cache.shield(spec, info_model, horizon, quiet)
    return KindShield(game.kind, shield, game, cache.phantoms(game))


__all__ = ["REFERENCE_GAMES", "BoundShield", "RoadUserKind", "ShieldCache", "bind_shield"]
