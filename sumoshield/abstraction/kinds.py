"""The SUMO game kinds a shield spec can name, and the loader that knows them.

The game core's :func:`sumoshield.games.spec.load_spec` knows the paper's games
only; :func:`load_any_spec` adds ``sumo-intersection`` and ``sumo-crosswalk``,
whose games are derived from the scenario a spec names (and its network).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from sumoshield.abstraction.derive import (
    ASSUMPTIONS,
    SUMO_BOUNDS,
    SumoGame,
    SumoShieldParams,
    bind,
)
from sumoshield.games.factored import FactoredGame
from sumoshield.games.game import GameSize
from sumoshield.games.longitudinal import ABSTRACTION_VERSION
from sumoshield.games.solve import InfoModel
from sumoshield.games.spec import KINDS, GameKind, ShieldSpec, load_spec
from sumoshield.sim.geometry import conflict_geometry
from sumoshield.sim.scenario import Scenario, load_scenario

SUMO_GAMES = ("sumo-intersection", "sumo-crosswalk")


def scenario_game(game: str, p: SumoShieldParams, scenario: Scenario) -> SumoGame:
    """The SUMO game of a spec's kind and grid for a scenario (reads its network)."""
    return bind(game, p, scenario, conflict_geometry(scenario))


def spec_game(game: str, p: SumoShieldParams, spec_dir: Path) -> SumoGame:
    """The game a spec was derived for: from the scenario it names."""
    return scenario_game(game, p, load_scenario((spec_dir / p.scenario).resolve()))


def _build(game: str, p: SumoShieldParams, spec_dir: Path) -> FactoredGame:
    return spec_game(game, p, spec_dir).game(game)


def _size(game: str, p: SumoShieldParams, spec_dir: Path) -> GameSize:
    """The game's state counts from its derived parameters (nothing is built)."""
    params = spec_game(game, p, spec_dir).params
    other = params.vehicle if params.vehicle is not None else params.pedestrian
    assert other is not None
    return GameSize.factored(len(params.ego_accel_mps2), params.ego.n_states, other.n_states)


def _fingerprint(game: str, p: SumoShieldParams, spec_dir: Path) -> dict[str, Any]:
    """The derived physical parameters and the abstraction's version: part of the spec hash."""
    derived = dataclasses.asdict(spec_game(game, p, spec_dir).params)
    derived["abstraction_version"] = ABSTRACTION_VERSION
    return derived


def _sumo_kind(game: str) -> GameKind:
    return GameKind(
        SumoShieldParams,
        lambda p, d: _build(game, p, d),
        (InfoModel.EGO_EXACT, InfoModel.FULL_STATE),
        SUMO_BOUNDS,
        lambda p, d: _size(game, p, d),
        lambda p, d: _fingerprint(game, p, d),
        ASSUMPTIONS,
    )


ALL_KINDS: dict[str, GameKind] = {**KINDS, **{g: _sumo_kind(g) for g in SUMO_GAMES}}
"""The paper's games and the SUMO games."""


def load_any_spec(path: Path) -> ShieldSpec:
    """Read and validate a spec of any game kind (the paper's or a SUMO one)."""
    return load_spec(path, ALL_KINDS)
