"""From a scenario and a shield spec to a ready :class:`TrafficShield`.

Finds the spec (``--shield`` or the scenario's), checks that it was derived for
this scenario's physical parameters, loads the shield from the cache or
synthesises it once, and places the phantoms for road users not seen yet. The
paper's reference games are bound here too (:mod:`.reference`).
"""

from __future__ import annotations

import functools
import sys
from pathlib import Path
from typing import Any

import numpy as np

from sumoshield.errors import ConfigError
from sumoshield.games.solve import InfoModel
from sumoshield.games.spec import ShieldSpec, load_spec
from sumoshield.runtime.traffic import KindShield, TrafficShield
from sumoshield.shield.artifact import cache_dir, cache_name, save_artifact
from sumoshield.shield.cache import load_cached
from sumoshield.shield.shield import Shield
from sumoshield.shield.synth import synthesize
from sumoshield.sim.scenario import DelayMode, RoadUserKind, Scenario
from sumoshield.sim.shields import (
    SumoGame,
    SumoShieldParams,
    bind,
    check_matches,
    pedestrian_distance,
)

DROP_MARGIN_STEPS = 3
"""Extra delays a shield is solved for when messages may be lost."""


def traffic_shield(
    scenario: Scenario,
    info_model: InfoModel,
    spec_override: Path | None,
    shield_delay: int,
    allow_unsound: bool,
    quiet: bool = False,
) -> TrafficShield:
    """The traffic shield for a run of ``scenario`` with a delay bound ``shield_delay``."""
    k = scenario.delay_steps
    if k > shield_delay and not allow_unsound:
        raise ConfigError(
            f"The 'delay_steps' parameter of scenario {scenario.source.name} is {k}, above the "
            f"shield's bound {shield_delay}; pass --allow-unsound to run it anyway."
        )
    kinds = {f.kind for f in scenario.flows}
    spec_path = shield_spec_for(scenario, info_model, spec_override)
    # With lossy delivery an older observation stands in for a lost one; strategies
    # for a few more rounds of delay keep that sound instead of failing closed.
    solve_to = shield_delay + (DROP_MARGIN_STEPS if scenario.delay_mode is DelayMode.DROP else 0)
    ks = [kind_shield(spec_path, scenario, info_model, solve_to, quiet)]
    if {s.kind for s in ks} != kinds:
        raise ConfigError(
            f"Shield spec {spec_path.name} covers {ks[0].kind.value}s, but scenario "
            f"{scenario.source.name} has {', '.join(sorted(x.value for x in kinds))} flows."
        )
    return TrafficShield(ks, shield_delay, info_model, trust_stale=k > shield_delay)


def shield_spec_for(scenario: Scenario, info_model: InfoModel, override: Path | None) -> Path:
    """The spec to use: ``--shield``, else the scenario's (its ``-full`` sibling
    for the full-state model, whose knowledge states need a coarser grid)."""
    if override is not None:
        return override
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


@functools.lru_cache(maxsize=8)
def spec_at(path: Path) -> ShieldSpec:
    """A shield spec, parsed once per process."""
    return load_spec(path)


@functools.lru_cache(maxsize=8)
def load_shield(spec_path: Path, info_model: InfoModel, delay: int, quiet: bool = False) -> Shield:
    """The cached shield for a spec, synthesised (once) if the cache has none."""
    spec = spec_at(spec_path)
    cached = load_cached(spec, info_model, delay)
    if cached is not None:
        return cached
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


def kind_shield(
    spec_path: Path, scenario: Scenario, info_model: InfoModel, delay: int, quiet: bool
) -> KindShield:
    spec = spec_at(spec_path)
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
