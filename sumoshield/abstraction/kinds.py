"""The SUMO game kinds a shield spec can name, and the loader that knows them.

The game core's :func:`sumoshield.games.spec.load_spec` knows the paper's games
only; :func:`load_any_spec` adds the SUMO games, whose games are derived from the
scenario a spec names (and its network): ``sumo-vehicles`` (the ego against
crossing vehicles, also called ``sumo-intersection`` after the bundled scenario)
and ``sumo-pedestrians`` (against pedestrians on crossings, also ``sumo-crosswalk``).
A spec's hash covers the name it uses, so each name has its own cached artifacts.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from sumoshield.abstraction.derive import (
    ASSUMPTIONS,
    PEDESTRIAN_GAMES,
    SUMO_BOUNDS,
    VEHICLE_GAMES,
    SumoGame,
    SumoShieldParams,
    bind,
)
from sumoshield.errors import ConfigError
from sumoshield.games.game import GameSize
from sumoshield.games.longitudinal import ABSTRACTION_VERSION, LongitudinalParams
from sumoshield.games.solve import InfoModel
from sumoshield.games.spec import KINDS, GameKind, ShieldSpec, load_spec, parse_spec
from sumoshield.sim.geometry import conflict_geometry
from sumoshield.sim.scenario import RoadUserKind, Scenario, load_scenario

SUMO_GAMES = (*VEHICLE_GAMES, *PEDESTRIAN_GAMES)


SpecGame = Callable[[str, SumoShieldParams, Path], SumoGame]
"""Where a SUMO spec's game comes from: ``(game, parameters, spec folder)`` to the
game derived for the scenario the spec names (:func:`spec_game` reads it from
disk; a :class:`~sumoshield.abstraction.binding.ShieldCache` from its worlds)."""


def scenario_game(game: str, p: SumoShieldParams, scenario: Scenario) -> SumoGame:
    """The SUMO game of a spec's kind and grid for a scenario (reads its network)."""
    return bind(game, p, scenario, conflict_geometry(scenario))


def spec_game(game: str, p: SumoShieldParams, spec_dir: Path) -> SumoGame:
    """The game a spec was derived for: from the scenario it names, read from disk."""
    return scenario_game(game, p, load_scenario(spec_scenario_path(p, spec_dir)))


def spec_scenario_path(p: SumoShieldParams, spec_dir: Path) -> Path:
    """The scenario file a SUMO spec names (relative to the spec's folder)."""
    return (spec_dir / p.scenario).resolve()


def _size(params: LongitudinalParams) -> GameSize:
    """The game's state counts from its derived parameters (nothing is built)."""
    other = params.vehicle if params.vehicle is not None else params.pedestrian
    assert other is not None
    return GameSize.factored(len(params.ego_accel_mps2), params.ego.n_states, other.n_states)


def _fingerprint(params: LongitudinalParams) -> dict[str, Any]:
    """The derived physical parameters and the abstraction's version: part of the spec hash."""
    derived = dataclasses.asdict(params)
    derived["abstraction_version"] = ABSTRACTION_VERSION
    return derived


def _sumo_kind(game: str, games: SpecGame) -> GameKind:
    return GameKind(
        SumoShieldParams,
        lambda p, d: games(game, p, d).game(game),
        (InfoModel.EGO_EXACT, InfoModel.FULL_STATE),
        SUMO_BOUNDS,
        lambda p, d: _size(games(game, p, d).params),
        lambda p, d: _fingerprint(games(game, p, d).params),
        ASSUMPTIONS,
    )


def sumo_kinds(games: SpecGame = spec_game) -> dict[str, GameKind]:
    """The paper's games and the SUMO games, whose games (for building, sizing and
    the spec hash) come from ``games``."""
    return {**KINDS, **{g: _sumo_kind(g, games) for g in SUMO_GAMES}}


ALL_KINDS: dict[str, GameKind] = sumo_kinds()
"""The paper's games and the SUMO games (a SUMO spec's scenario read from disk)."""


def load_any_spec(path: Path, kinds: Mapping[str, GameKind] = ALL_KINDS) -> ShieldSpec:
    """Read and validate a spec of any game kind (the paper's or a SUMO one; ``kinds``:
    :func:`sumo_kinds` with another source of the SUMO games)."""
    return load_spec(path, kinds)


AUTO_SUFFIX = ".auto-shield.toml"
"""``<scenario stem>.auto-shield.toml``: the name of the spec ``shield = "auto"``
derives in memory for a scenario file (no such file is read or written)."""

AUTO_GAMES = {RoadUserKind.VEHICLE: VEHICLE_GAMES[0], RoadUserKind.PERSON: PEDESTRIAN_GAMES[0]}
"""The SUMO game kind of each kind of road user crossing the ego."""


def auto_spec_path(scenario: Path) -> Path:
    """Where the auto spec of a scenario file is said to live (its folder, for paths)."""
    return scenario.with_name(scenario.stem + AUTO_SUFFIX)


AUTO_OTHER_SPEED_CELLS = 17
"""Speed cells of the other vehicles in an auto spec (the bundled intersection's:
16.7 m/s top speed in 1 m/s cells); faster traffic gets wider cells, so that the
game stays near the bundled one's 11.6M states (about 4 GiB to synthesise)."""


def auto_spec(
    scenario: Scenario,
    kinds: set[RoadUserKind],
    other_top_speed_mps: float = 0.0,
    pedestrians: str | None = None,
    all_kinds: Mapping[str, GameKind] = ALL_KINDS,
) -> ShieldSpec:
    """The shield spec ``shield = "auto"`` stands for, built in memory.

    The game kind follows the road users that cross the ego (vehicles:
    ``sumo-vehicles``; pedestrians: ``sumo-pedestrians``); the grid is the bundled
    specs' (``shields/sumo-intersection.toml``, ``shields/sumo-crosswalk.toml``),
    with tracked distances cut to the scenario's sensing range, the ego's speed
    cells to what it can change in one decision period, and the other vehicles'
    speed cells widened for fast traffic (:data:`AUTO_OTHER_SPEED_CELLS`). Its
    hash covers every derived number, so the shield cache keeps one artifact per
    scenario physics.

    With both kinds crossing the ego, the spec is a ``sumo-vehicles`` one whose
    parameters also carry the pedestrian grid: the composed shield binds one
    game per kind from it (:func:`sumoshield.abstraction.binding.bind_shield`).

    ``scenario`` is the scenario file's, as loaded (its ``source`` names the spec);
    ``pedestrians`` replaces its pedestrian assumption (a run's scenario with
    another one, :meth:`~sumoshield.sim.scenario.Scenario.with_overrides`);
    ``all_kinds`` as for :func:`load_any_spec`.

    Raises:
        ConfigError: If no road user crosses the ego.
    """
    scenario_path = scenario.source
    name = scenario_path.name
    if not kinds:
        raise ConfigError(
            f"The 'shield' parameter of scenario {name} is \"auto\", which derives a shield "
            "from the road users crossing the ego; none cross it."
        )
    kind = RoadUserKind.VEHICLE if RoadUserKind.VEHICLE in kinds else RoadUserKind.PERSON
    ego = scenario.ego
    step = min(1.0, min(ego.accel_mps2, ego.decel_mps2) * scenario.decision_period_s)
    sensing = scenario.sensing_range_m
    params: dict[str, Any] = {"scenario": name, "max_distance_m": 100.0, "speed_step_mps": step}
    assumptions: dict[str, str] = {}
    if RoadUserKind.PERSON in kinds:
        params |= {
            "distance_step_m": 2.0,
            "pedestrian_max_distance_m": min(30.0, sensing),
            "pedestrian_distance_step_m": 0.5,
            "pedestrian_speed_margin": 1.0,
            "pedestrian_displacement_m": 0.75,
        }
        assumptions["pedestrians"] = pedestrians or scenario.pedestrians.value
    if RoadUserKind.VEHICLE in kinds:
        params |= {
            "other_max_distance_m": min(250.0, sensing),
            "distance_step_m": 1.0,
            "other_distance_step_m": 2.0,
            "other_speed_step_mps": max(
                1.0, math.ceil(other_top_speed_mps / AUTO_OTHER_SPEED_CELLS * 10) / 10
            ),
        }
        assumptions["vehicles"] = "route-following"
    raw = {
        "game": AUTO_GAMES[kind],
        "description": f"Derived from scenario {name} (shield = \"auto\")",
        "shield": {"info_model": "ego-exact", "heuristic": "robustness",
                   "controllability_max_delay": 3},
        "parameters": params,
        "assumptions": assumptions,
    }  # fmt: skip
    return parse_spec(raw, auto_spec_path(scenario_path.resolve()), all_kinds)
