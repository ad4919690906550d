"""Shield specs: TOML files in ``shields/`` that name a game and its parameters.

A spec looks like::

    game = "paper-intersection"

    [shield]
    info_model = "full-state"      # default information model for synthesis
    heuristic = "robustness"       # or "controllability"
    controllability_max_delay = 3

    [parameters]                   # optional; the reference's values by default
    max_speed_mps = 10

    [assumptions]                  # where the game declares some (SUMO games)
    pedestrians = "route-following"

Unknown keys and values of the wrong type or range are a :class:`ConfigError`
naming the file and key. The spec's hash covers the game, every resolved
parameter and any layout file it reads, so an artifact can be checked against
the spec it claims to implement.
"""

from __future__ import annotations

import dataclasses
import enum
import hashlib
import json
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sumoshield.data import LAYOUTS_DIR, locate
from sumoshield.errors import ConfigError
from sumoshield.games.factored import FactoredGame
from sumoshield.games.game import Game, GameSize
from sumoshield.games.longitudinal import TRAFFIC_LABELS
from sumoshield.games.paper import (
    CarParams,
    Layout,
    PedestrianParams,
    car_factored,
    car_factored_size,
    gridworld_size,
    pedestrian_game,
    pedestrian_game_size,
)
from sumoshield.games.paper import gridworld as build_gridworld
from sumoshield.games.solve import InfoModel
from sumoshield.inputs import read_text, read_toml


class Heuristic(enum.StrEnum):
    """How the shield picks a corrective action."""

    ROBUSTNESS = "robustness"
    CONTROLLABILITY = "controllability"


@dataclass(frozen=True, slots=True)
class GridworldParams:
    """Parameters of the gridworld game."""

    layout: str = "park2"


@dataclass(frozen=True, slots=True)
class GameKind:
    """A buildable game: its parameter type, builder and supported models.

    ``fingerprint`` adds whatever else determines the game (a layout file's text,
    the physical parameters derived from a scenario) to the spec hash. ``size``
    counts its states from the parameters alone, without building transitions
    (the memory check before synthesis).
    """

    params: type[Any]
    build: Callable[[Any, Path], Game | FactoredGame]
    info_models: tuple[InfoModel, ...]
    bounds: Mapping[str, tuple[float, float]]
    size: Callable[[Any, Path], GameSize]
    fingerprint: Callable[[Any, Path], dict[str, Any]] | None = None
    assumptions: Mapping[str, tuple[str, ...]] | None = None
    """The environment assumptions a spec may declare in its ``[assumptions]``
    table, with their allowed values (the first is the default); each is a field
    of ``params`` that only that table sets."""


def _layout_path(params: GridworldParams, spec_dir: Path) -> Path:
    name = params.layout
    bundled = LAYOUTS_DIR / f"{name}.txt"
    if bundled.is_file():
        return bundled
    return (spec_dir / name).resolve()


def _build_gridworld(params: GridworldParams, spec_dir: Path) -> Game:
    layout = Layout.load(_layout_path(params, spec_dir))
    try:
        return build_gridworld(layout).game
    except ValueError as exc:  # e.g. a kid with no legal move somewhere
        raise ConfigError(f"Layout {params.layout!r} does not make a game: {exc}.") from None


_TRAFFIC_BOUNDS = {
    "max_distance_m": (1, 1000),
    "distance_step_m": (1, 100),
    "max_speed_mps": (1, 60),
    "round_s": (0.01, 10.0),
    "zone_m": (0, 1000),
    "unsafe_min_speed_mps": (0, 60),
    "flag_max_speed_mps": (0, 60),
    "max_pedestrian": (1, 1000),
}

KINDS: dict[str, GameKind] = {
    "paper-intersection": GameKind(
        CarParams,
        lambda p, _d: car_factored(p),
        (InfoModel.FULL_STATE, InfoModel.EGO_EXACT),
        _TRAFFIC_BOUNDS,
        lambda p, _d: car_factored_size(p),
    ),
    "paper-crosswalk": GameKind(
        PedestrianParams,
        lambda p, _d: pedestrian_game(p),
        (InfoModel.FULL_STATE,),
        _TRAFFIC_BOUNDS,
        lambda p, _d: pedestrian_game_size(p),
    ),
    "paper-gridworld": GameKind(
        GridworldParams,
        _build_gridworld,
        (InfoModel.FULL_STATE,),
        {},
        lambda p, d: gridworld_size(Layout.load(_layout_path(p, d))),
        lambda p, d: {"layout_text": read_text(_layout_path(p, d), "Layout file")},
    ),
}
"""Every game kind a spec can name."""


@dataclass(frozen=True, slots=True)
class ShieldSpec:
    """A parsed, validated shield spec."""

    path: Path
    game: str
    parameters: Any
    info_model: InfoModel
    heuristic: Heuristic
    controllability_max_delay: int
    spec_hash: str
    kind: GameKind

    @property
    def assumptions(self) -> dict[str, str]:
        """The environment assumptions the shield is sound under (empty if none)."""
        return {k: getattr(self.parameters, k) for k in self.kind.assumptions or {}}

    def build(self) -> Game | FactoredGame:
        """The game, factored where the kind is factored."""
        return self.kind.build(self.parameters, self.path.parent)

    def size(self) -> GameSize:
        """The game's state counts, without building it."""
        return self.kind.size(self.parameters, self.path.parent)

    def build_flat(self) -> Game:
        """The flat game the full-state model solves.

        The paper's intersection keeps the reference's joint sink here, so that
        its counts are the reference's; other factored games get a sink per part.
        """
        return self.flatten(self.build())

    @property
    def joint_sink(self) -> bool:
        """Whether :meth:`build_flat` gives the factored game one joint sink."""
        return self.game == "paper-intersection"

    def flatten(self, game: Game | FactoredGame) -> Game:
        """:meth:`build_flat` for an already built game."""
        if isinstance(game, FactoredGame):
            return game.product(joint_sink=self.joint_sink)
        return game


def _fail(path: Path, key: str, allowed: str, got: object) -> ConfigError:
    return ConfigError(
        f"The '{key}' parameter of shield spec {path.name} must be {allowed}. Got {got!r} instead."
    )


def _check_keys(path: Path, table: Mapping[str, Any], allowed: set[str], where: str) -> None:
    for key in table:
        if key not in allowed:
            raise ConfigError(
                f"Unknown key '{where}{key}' in shield spec {path.name}; "
                f"allowed keys are {', '.join(sorted(allowed))}."
            )


def _parameters(path: Path, kind: GameKind, table: Mapping[str, Any]) -> Any:
    defaults = kind.params()
    fields = {
        f.name: getattr(defaults, f.name)
        for f in dataclasses.fields(defaults)
        if f.name not in (kind.assumptions or {})
    }
    _check_keys(path, table, set(fields), "parameters.")
    values: dict[str, Any] = {}
    for key, value in table.items():
        default = fields[key]
        if isinstance(default, dict):
            if not isinstance(value, dict) or set(value) != set(default):
                raise _fail(path, key, f"a table with keys {', '.join(default)}", value)
            if not all(isinstance(v, int) and not isinstance(v, bool) for v in value.values()):
                raise _fail(path, key, "a table of ints", value)
            values[key] = dict(value)
            continue
        want: tuple[type, ...] = (int, float) if isinstance(default, float) else (type(default),)
        if isinstance(value, bool) or not isinstance(value, want):
            raise _fail(path, key, f"a {type(default).__name__}", value)
        lo, hi = kind.bounds.get(key, (float("-inf"), float("inf")))
        if isinstance(value, (int, float)) and not lo <= value <= hi:
            raise _fail(path, key, f"a {type(default).__name__} in [{lo}, {hi}]", value)
        values[key] = type(default)(value)
    return dataclasses.replace(defaults, **values)


def _assumptions(path: Path, kind: GameKind, table: object) -> dict[str, str]:
    allowed = kind.assumptions or {}
    if not isinstance(table, Mapping):
        raise _fail(path, "assumptions", "a table", table)
    if not allowed and table:
        raise ConfigError(
            f"Shield spec {path.name} declares [assumptions], but its game has none to declare."
        )
    _check_keys(path, table, set(allowed), "assumptions.")
    out = {}
    for key, values in allowed.items():
        value = table.get(key, values[0])
        if value not in values:
            raise _fail(path, f"assumptions.{key}", f"one of {', '.join(values)}", value)
        out[key] = value
    return out


def load_spec(path: Path, kinds: Mapping[str, GameKind] = KINDS) -> ShieldSpec:
    """Read and validate a shield spec.

    Args:
        path: The spec's TOML file, or a bundled spec's name or path (see
            :func:`sumoshield.data.locate`).
        kinds: The game kinds it may name: the paper's games by default; the
            SUMO abstraction (:func:`sumoshield.abstraction.kinds.load_any_spec`)
            adds its own, so that this core module knows nothing of SUMO.
    """
    path = locate(path, "shields")
    return parse_spec(read_toml(path, "Shield spec"), path, kinds)


def parse_spec(
    raw: Mapping[str, Any], path: Path, kinds: Mapping[str, GameKind] = KINDS
) -> ShieldSpec:
    """Validate an already parsed spec (see :func:`load_spec`); ``path`` places it
    (its folder resolves relative paths) and names it in messages."""
    _check_keys(path, raw, {"game", "description", "shield", "parameters", "assumptions"}, "")
    game = raw.get("game")
    if not isinstance(game, str) or game not in kinds:
        raise _fail(path, "game", f"one of {', '.join(sorted(kinds))}", game)
    if not isinstance(raw.get("description", ""), str):
        raise _fail(path, "description", "a string", raw["description"])
    for table in ("shield", "parameters"):
        if not isinstance(raw.get(table, {}), dict):
            raise _fail(path, table, "a table", raw[table])
    kind = kinds[game]
    shield = raw.get("shield", {})
    _check_keys(path, shield, {"info_model", "heuristic", "controllability_max_delay"}, "shield.")
    info = shield.get("info_model", kind.info_models[0].value)
    models = [m.value for m in kind.info_models]
    if info not in models:
        raise _fail(path, "shield.info_model", f"one of {', '.join(models)}", info)
    heuristic = shield.get("heuristic", "robustness")
    if heuristic not in [h.value for h in Heuristic]:
        raise _fail(path, "shield.heuristic", "one of robustness, controllability", heuristic)
    d_max = shield.get("controllability_max_delay", 3)
    if isinstance(d_max, bool) or not isinstance(d_max, int) or not 0 <= d_max <= 8:
        raise _fail(path, "shield.controllability_max_delay", "an int in [0, 8]", d_max)
    params = _parameters(path, kind, raw.get("parameters", {}))
    params = dataclasses.replace(params, **_assumptions(path, kind, raw.get("assumptions", {})))
    return ShieldSpec(
        path=path.resolve(),
        game=game,
        parameters=params,
        info_model=InfoModel(info),
        heuristic=Heuristic(heuristic),
        controllability_max_delay=d_max,
        spec_hash=spec_hash(
            game,
            kind,
            params,
            path.parent,
            {"heuristic": heuristic, "controllability_max_delay": d_max},
        ),
        kind=kind,
    )


def spec_hash(
    game: str, kind: GameKind, params: Any, spec_dir: Path, shield: Mapping[str, Any] | None = None
) -> str:
    """Hash of everything that determines the game and the artifact's heuristic tables.

    ``shield`` (heuristic, controllability horizon) is in it too: the cache finds
    artifacts by this hash, and one computed for another heuristic must not be reused.
    """
    content: dict[str, Any] = {"game": game, "parameters": dataclasses.asdict(params)}
    if shield:
        content["shield"] = dict(shield)
    if kind.fingerprint is not None:
        content["derived"] = kind.fingerprint(params, spec_dir)
    blob = json.dumps(content, sort_keys=True).encode()
    return hashlib.sha256(blob).hexdigest()


__all__ = ["KINDS", "TRAFFIC_LABELS", "Heuristic", "ShieldSpec", "load_spec", "parse_spec"]
