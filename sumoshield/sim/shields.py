"""Sound SUMO shield games, derived from a scenario and its network.

A spec such as ``shields/sumo-intersection.toml`` names a scenario and the grid;
everything physical comes from the scenario and the network geometry:

* timing: SUMO's step length and the decision period;
* the ego: conflict-zone extent (the hull of its zones plus its length), top
  speed (the harness clamps to ``ego.max_speed_mps``), the three actions'
  accelerations (``D = -decel``, ``S = 0``, ``A = +accel``), applied exactly;
* other vehicles: the largest zone extent (zone plus length) over the flows,
  tracked up to ``other_max_distance_m`` (as far as they are inserted, so that
  a road user not seen yet is beyond the range, not at its edge),
  their top speed (``max_speed * speed_factor_max``, written as SUMO's hard
  ``maxSpeed``), their largest acceleration and their emergency deceleration
  (the most any SUMO driver, or the stress driver, can brake);
* pedestrians: their top speed times ``pedestrian_speed_margin`` (SUMO's striping
  model adds lateral moves between stripes and around walking areas) plus a
  repositioning of up to ``pedestrian_jump_m`` per period (SUMO moves a pedestrian
  abruptly between a walking area and the crossing; the stress-mode containment
  test caught it, ``tools/measure_pedestrian_jumps.py`` measures it), and the
  planar distance to the conflict region on the crossing.

:mod:`sumoshield.games.longitudinal` states why the resulting game is an
over-approximation; ``tests/sim/test_containment.py`` checks it against SUMO.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sumoshield.errors import ConfigError
from sumoshield.games.factored import FactoredGame
from sumoshield.games.game import GameSize, IntArray
from sumoshield.games.longitudinal import (
    ABSTRACTION_VERSION,
    LongitudinalParams,
    PedestrianAxis,
    Timing,
    VehicleAxis,
    longitudinal_game,
)
from sumoshield.sim.geometry import ConflictGeometry, CrossingConflict, conflict_geometry
from sumoshield.sim.scenario import RoadUserKind, Scenario, load_scenario
from sumoshield.sim.snapshot import RoadUser

EGO_LABELS = ("D", "S", "A")
"""Brake, keep, accelerate; also the tie-break order of corrective actions."""


@dataclass(frozen=True, slots=True)
class SumoShieldParams:
    """The ``[parameters]`` of a SUMO shield spec."""

    scenario: str = "../scenarios/intersection.toml"
    max_distance_m: float = 100.0
    other_max_distance_m: float = 250.0
    distance_step_m: float = 2.0
    speed_step_mps: float = 1.0
    pedestrian_max_distance_m: float = 30.0
    pedestrian_distance_step_m: float = 0.5
    pedestrian_speed_margin: float = 1.25
    pedestrian_jump_m: float = 1.0
    pedestrian_jump_within_m: float = 6.0


SUMO_BOUNDS = {
    "max_distance_m": (10.0, 500.0),
    "other_max_distance_m": (10.0, 1000.0),
    "distance_step_m": (0.1, 20.0),
    "speed_step_mps": (0.1, 10.0),
    "pedestrian_max_distance_m": (1.0, 200.0),
    "pedestrian_distance_step_m": (0.05, 10.0),
    "pedestrian_speed_margin": (1.0, 3.0),
    "pedestrian_jump_m": (0.0, 10.0),
    "pedestrian_jump_within_m": (0.0, 1000.0),
}


def crossing_width_m(scenario: Scenario, crossing: CrossingConflict) -> float:
    """Width of the crossing lane, read from the network."""
    import sumolib

    net = sumolib.net.readNet(
        str(scenario.network), withInternal=True, withPedestrianConnections=True
    )
    return float(net.getLane(crossing.crossing_lane_id).getWidth())


def derive(
    kind: RoadUserKind, scenario: Scenario, geometry: ConflictGeometry, p: SumoShieldParams
) -> LongitudinalParams:
    """The game parameters a scenario implies for one kind of road user."""
    ego = scenario.ego
    timing = Timing(scenario.step_length_s, scenario.decision_period_s)
    flows = [f for f in scenario.flows if f.kind is kind]
    if not flows:
        raise ConfigError(
            f"Scenario {scenario.source.name} has no {kind.value} flows to derive a shield from."
        )
    step_max = min(ego.decel_mps2, ego.accel_mps2) * scenario.decision_period_s
    if p.speed_step_mps > step_max:
        # Braking from the lowest moving speed cell must reach the stopped cell, and
        # accelerating must leave a speed cell, within one period: otherwise the
        # abstract ego may creep forward or crawl forever, and the shield, planning
        # for that, would hardly ever let it pass. (Not a soundness condition.)
        raise ConfigError(
            f"The 'speed_step_mps' parameter of the shield spec for scenario "
            f"{scenario.source.name} must be a float in (0, {step_max:g}] (the ego's "
            f"speed change over one decision period). Got {p.speed_step_mps!r} instead."
        )
    # The ego's distance is measured to the hull of all its zones (as snapshots do).
    ego_axis = VehicleAxis(
        extent_m=_up(geometry.ego_zone.length_m + ego.length_m),
        max_distance_m=p.max_distance_m,
        distance_step_m=p.distance_step_m,
        max_speed_mps=ego.max_speed_mps,
        speed_step_mps=p.speed_step_mps,
        accel_mps2=ego.accel_mps2,
        decel_mps2=ego.decel_mps2,
    )
    accel = {"D": -ego.decel_mps2, "S": 0.0, "A": ego.accel_mps2}
    if kind is RoadUserKind.VEHICLE:
        extents = []
        for f in flows:
            conflict = geometry.vehicle_conflict(f.id)
            if conflict is not None:
                extents.append(conflict.other_zone.length_m + f.length_m)
        vehicle = VehicleAxis(
            extent_m=_up(max(extents)),
            max_distance_m=p.other_max_distance_m,
            distance_step_m=p.distance_step_m,
            max_speed_mps=_up(max(f.top_speed_mps for f in flows)),
            speed_step_mps=p.speed_step_mps,
            accel_mps2=_up(max(f.accel_mps2 for f in flows)),
            decel_mps2=_up(max(max(f.decel_mps2, f.emergency_decel_mps2) for f in flows)),
        )
        return LongitudinalParams(timing, ego_axis, accel, vehicle=vehicle)
    pedestrian = PedestrianAxis(
        max_distance_m=p.pedestrian_max_distance_m,
        distance_step_m=p.pedestrian_distance_step_m,
        max_speed_mps=_up(max(f.top_speed_mps for f in flows) * p.pedestrian_speed_margin),
        jump_m=p.pedestrian_jump_m,
        jump_within_m=p.pedestrian_jump_within_m,
    )
    return LongitudinalParams(timing, ego_axis, accel, pedestrian=pedestrian)


def _up(x: float) -> float:
    """Round up to a centimetre, so that derived numbers hash stably."""
    return math.ceil(x * 100 - 1e-9) / 100


def spec_kind(game: str) -> RoadUserKind:
    return RoadUserKind.VEHICLE if game == "sumo-intersection" else RoadUserKind.PERSON


@dataclass(frozen=True, slots=True)
class SumoGame:
    """A SUMO shield game with what the runtime needs to map observations."""

    kind: RoadUserKind
    params: LongitudinalParams
    scenario: Scenario
    geometry: ConflictGeometry
    crossing_width_m: float

    def game(self, name: str) -> FactoredGame:
        return longitudinal_game(name, self.params)

    def pedestrian_q(self, users: Sequence[RoadUser]) -> np.ndarray:
        """Pedestrians' planar distances to the conflict region."""
        return pedestrian_distance(
            self.geometry.crossings[0],
            self.crossing_width_m,
            np.array([u.length_m for u in users]),
            np.array([u.x_m for u in users]),
            np.array([u.y_m for u in users]),
        )

    def other_cell(self, user: RoadUser) -> int:
        """:meth:`other_cells` of one road user, without numpy's per-call overhead."""
        p = self.params
        if p.vehicle is not None:
            return p.vehicle.cell_of(user.dist_to_zone_m, user.speed_mps)
        assert p.pedestrian is not None
        crossing = self.geometry.crossings[0]
        dx, dy = user.x_m - crossing.origin[0], user.y_m - crossing.origin[1]
        ax, ay = crossing.axis
        along, across = dx * ax + dy * ay, -dx * ay + dy * ax
        lo = crossing.pedestrian_zone.entry_m - user.length_m / 2
        hi = crossing.pedestrian_zone.exit_m + user.length_m / 2
        half = self.crossing_width_m / 2 + user.length_m / 2
        q = math.hypot(max(lo - along, along - hi, 0.0), max(abs(across) - half, 0.0))
        return min(int(q // p.pedestrian.distance_step_m), p.pedestrian.n_states - 1)

    def other_cells(self, users: Sequence[RoadUser]) -> IntArray:
        """The other part's cells of many road users of this game's kind."""
        if not users:
            return np.zeros(0, dtype=np.int64)
        p = self.params
        if p.vehicle is not None:
            d = np.array([u.dist_to_zone_m for u in users])
            v = np.array([u.speed_mps for u in users])
            return p.vehicle.cell(d, v)
        assert p.pedestrian is not None
        return p.pedestrian.cell(self.pedestrian_q(users))


def resolve(game: str, p: SumoShieldParams, spec_dir: Path) -> SumoGame:
    """Load the spec's scenario and derive its game."""
    path = (spec_dir / p.scenario).resolve()
    scenario = load_scenario(path)
    return bind(game, p, scenario)


def bind(game: str, p: SumoShieldParams, scenario: Scenario) -> SumoGame:
    """Derive the game of a spec's kind and grid for the given scenario."""
    kind = spec_kind(game)
    geometry, width = scenario_geometry(scenario)
    return SumoGame(kind, derive(kind, scenario, geometry, p), scenario, geometry, width)


def scenario_geometry(scenario: Scenario) -> tuple[ConflictGeometry, float]:
    """Conflict geometry and crossing width; computed once per network and routes."""
    key = (
        scenario.network,
        scenario.ego.route,
        scenario.ego.width_m,
        tuple((f.id, f.kind, f.route, f.width_m, f.length_m) for f in scenario.flows),
    )
    return _geometry(key, scenario)


_GEOMETRY: dict[tuple[Any, ...], tuple[ConflictGeometry, float]] = {}


def _geometry(key: tuple[Any, ...], scenario: Scenario) -> tuple[ConflictGeometry, float]:
    found = _GEOMETRY.get(key)
    if found is None:
        geometry = conflict_geometry(scenario)
        width = crossing_width_m(scenario, geometry.crossings[0]) if geometry.crossings else 0.0
        found = _GEOMETRY[key] = (geometry, width)
    return found


def build(game: str, p: SumoShieldParams, spec_dir: Path) -> FactoredGame:
    return resolve(game, p, spec_dir).game(game)


def size(game: str, p: SumoShieldParams, spec_dir: Path) -> GameSize:
    """The game's state counts from its derived parameters (nothing is built)."""
    params = resolve(game, p, spec_dir).params
    other = params.vehicle if params.vehicle is not None else params.pedestrian
    assert other is not None
    return GameSize.factored(len(params.ego_accel_mps2), params.ego.n_states, other.n_states)


def fingerprint(game: str, p: SumoShieldParams, spec_dir: Path) -> dict[str, Any]:
    """The derived physical parameters and the abstraction's version: part of the spec hash."""
    derived = dataclasses.asdict(resolve(game, p, spec_dir).params)
    derived["abstraction_version"] = ABSTRACTION_VERSION
    return derived


def check_matches(
    spec_name: str, built_for: LongitudinalParams, needed: LongitudinalParams
) -> None:
    """Fail if a shield was derived for other physical parameters than a scenario's."""
    a, b = _flatten(dataclasses.asdict(built_for)), _flatten(dataclasses.asdict(needed))
    for key in sorted(set(a) | set(b)):
        if a.get(key) != b.get(key):
            raise ConfigError(
                f"The '{key}' parameter of shield spec {spec_name} was derived as "
                f"{a.get(key)!r}, but the scenario needs {b.get(key)!r}; synthesise a shield "
                "for this scenario (a spec naming it)."
            )


def _flatten(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, dict) and k != "ego_accel_mps2":
            out.update(_flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def pedestrian_distance(
    crossing: CrossingConflict,
    width_m: float,
    size_m: float | np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
) -> np.ndarray:
    """Planar distance from pedestrians' centres to the conflict region.

    The region is the part of the crossing where a pedestrian's body can overlap
    the ego's lane: along the crossing axis the pedestrian zone widened by half a
    body, across it the crossing's width widened by half a body.
    """
    ox, oy = crossing.origin
    ax, ay = crossing.axis
    dx, dy = np.asarray(x) - ox, np.asarray(y) - oy
    along = dx * ax + dy * ay
    across = -dx * ay + dy * ax
    lo = crossing.pedestrian_zone.entry_m - size_m / 2
    hi = crossing.pedestrian_zone.exit_m + size_m / 2
    half = width_m / 2 + size_m / 2
    da = np.maximum(np.maximum(lo - along, along - hi), 0.0)
    dc = np.maximum(np.abs(across) - half, 0.0)
    return np.hypot(da, dc)
