"""Sound SUMO shield games, derived from a scenario and its network geometry.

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
* pedestrians: their top speed times ``pedestrian_speed_margin``, the planar
  distance to the nearest conflict region on a crossing, and a displacement
  allowance ``pedestrian_displacement_m`` between what SUMO reports and a smooth
  walk (its striping model moves pedestrians between stripes and repositions
  them between walking areas and the crossing;
  ``tools/measure_pedestrian_displacement.py`` measures what is needed).

The environment assumptions a shield is sound under are named in its spec's
``[assumptions]`` table (:data:`ASSUMPTIONS`): for pedestrians ``planar`` (they
may turn and walk anywhere at any moment), ``route-following`` (their progress
along their walking route never decreases, beyond the displacement allowance:
once past the conflict region they stay past it; they may stop and wait
anywhere) or ``keep-walking`` (route-following, and once on a crossing a
pedestrian keeps walking towards its end at no less than
``pedestrian_keep_walking_fraction`` of the least desired speed SUMO may draw
for it, beyond the displacement allowance; opt-in, measured by
``tools/measure_pedestrian_progress.py``); for vehicles ``route-following``
(they follow their route's lanes within their speed and acceleration bounds).

:mod:`sumoshield.games.longitudinal` states why the resulting game is an
over-approximation; ``tests/sim/test_containment.py`` checks it against SUMO.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from sumoshield.errors import ConfigError
from sumoshield.games.factored import FactoredGame
from sumoshield.games.game import IntArray
from sumoshield.games.longitudinal import (
    TRAFFIC_LABELS,
    LongitudinalParams,
    PedestrianAxis,
    Timing,
    VehicleAxis,
    longitudinal_game,
)
from sumoshield.sim.geometry import (
    ConflictGeometry,
    nearest_crossing_distance,
    pedestrian_distance,
)
from sumoshield.sim.scenario import PedestrianAssumption, RoadUserKind, Scenario
from sumoshield.sim.snapshot import RoadUser

KEEP_WALKING_FRACTION = 0.5
"""The least walking speed of ``keep-walking`` pedestrians on a crossing, over the
least desired speed SUMO may draw for them (measured by
``tools/measure_pedestrian_progress.py``; see ``docs/soundness.md``)."""


@dataclass(frozen=True, slots=True)
class SumoShieldParams:
    """The ``[parameters]`` of a SUMO shield spec."""

    scenario: str = "../scenarios/intersection.toml"
    max_distance_m: float = 100.0
    other_max_distance_m: float = 250.0
    distance_step_m: float = 2.0
    """The ego's distance cells (and the other vehicles', unless ``other_distance_step_m``)."""
    speed_step_mps: float = 1.0
    """The ego's speed cells (and the other vehicles', unless ``other_speed_step_mps``)."""
    other_distance_step_m: float = 0.0
    """Other vehicles' distance cells; 0: ``distance_step_m``."""
    other_speed_step_mps: float = 0.0
    """Other vehicles' speed cells; 0: ``speed_step_mps``."""
    pedestrian_max_distance_m: float = 30.0
    pedestrian_distance_step_m: float = 0.5
    pedestrian_speed_margin: float = 1.0
    pedestrian_displacement_m: float = 1.0
    pedestrian_keep_walking_fraction: float = KEEP_WALKING_FRACTION
    """``keep-walking``: the least walking speed on a crossing, as a fraction of the
    least desired speed SUMO can draw for the scenario's pedestrians."""
    pedestrians: str = "route-following"
    """The pedestrian assumption (the spec's ``[assumptions]`` table)."""
    vehicles: str = "route-following"
    """The vehicle assumption (the spec's ``[assumptions]`` table)."""

    @property
    def assumptions(self) -> dict[str, str]:
        return {"pedestrians": self.pedestrians, "vehicles": self.vehicles}


ASSUMPTIONS: dict[str, tuple[str, ...]] = {
    "pedestrians": tuple(a.value for a in PedestrianAssumption),
    "vehicles": ("route-following",),
}
"""The ``[assumptions]`` a SUMO spec may declare; the first value is the default."""


SUMO_BOUNDS = {
    "max_distance_m": (10.0, 500.0),
    "other_max_distance_m": (10.0, 1000.0),
    "distance_step_m": (0.1, 20.0),
    "speed_step_mps": (0.1, 10.0),
    "other_distance_step_m": (0.0, 20.0),
    "other_speed_step_mps": (0.0, 10.0),
    "pedestrian_max_distance_m": (1.0, 200.0),
    "pedestrian_distance_step_m": (0.05, 10.0),
    "pedestrian_speed_margin": (1.0, 3.0),
    "pedestrian_displacement_m": (0.0, 10.0),
    "pedestrian_keep_walking_fraction": (0.05, 1.0),
}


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
    tracked = (
        p.other_max_distance_m if kind is RoadUserKind.VEHICLE else p.pedestrian_max_distance_m
    )
    if tracked > scenario.sensing_range_m:
        key = (
            "other_max_distance_m" if kind is RoadUserKind.VEHICLE else "pedestrian_max_distance_m"
        )
        # A road user entering the sensed range must land in the open cell beyond
        # the tracked distance, where the phantoms for unseen road users are.
        raise ConfigError(
            f"The '{key}' parameter of the shield spec for scenario {scenario.source.name} "
            f"must be at most its sensing_range_m={scenario.sensing_range_m:g}. "
            f"Got {tracked:g} instead."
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
    accel = dict(zip(TRAFFIC_LABELS, ego.action_accelerations_mps2, strict=True))
    if kind is RoadUserKind.VEHICLE:
        extents, jumps = [], [0.0]
        places = geometry.by_stream()
        for f in flows:
            for conflict in places.get(f.id, ()):
                extents.append(conflict.zone_length_m + f.length_m)
                jumps.append(conflict.jump_m)
        if not extents:
            raise ConfigError(
                f"No vehicle flow of scenario {scenario.source.name} meets the ego's route."
            )
        # Only the streams that meet the ego are tracked (the session ignores the rest).
        flows = [f for f in flows if f.id in places]
        # The fastest any of them may be while seen (the lanes near the ego, not the
        # fastest road of its route: VehicleConflict.top_speed_mps).
        fastest = max(c.top_speed_mps for f in flows for c in places[f.id])
        vehicle = VehicleAxis(
            extent_m=_up(max(extents)),
            max_distance_m=p.other_max_distance_m,
            distance_step_m=p.other_distance_step_m or p.distance_step_m,
            max_speed_mps=_up(fastest),
            speed_step_mps=p.other_speed_step_mps or p.speed_step_mps,
            accel_mps2=_up(max(f.accel_mps2 for f in flows)),
            decel_mps2=_up(max(max(f.decel_mps2, f.emergency_decel_mps2) for f in flows)),
            jump_m=_up(max(jumps)),
        )
        return LongitudinalParams(timing, ego_axis, accel, vehicle=vehicle)
    keep_walking = 0.0
    if p.pedestrians == "keep-walking":
        slowest = min(flows, key=lambda f: f.slowest_desired_mps)
        if slowest.slowest_desired_mps <= 0.0:
            raise ConfigError(
                f'Scenario {scenario.source.name}: the pedestrian assumption "keep-walking" '
                f"needs a least walking speed, and the speed factor of person stream "
                f"{slowest.id!r} (from a demand file) has no known lower bound; use "
                '"route-following"'
            )
        keep_walking = _down(p.pedestrian_keep_walking_fraction * slowest.slowest_desired_mps)
    pedestrian = PedestrianAxis(
        max_distance_m=p.pedestrian_max_distance_m,
        distance_step_m=p.pedestrian_distance_step_m,
        max_speed_mps=_up(max(f.top_speed_mps for f in flows) * p.pedestrian_speed_margin),
        displacement_m=p.pedestrian_displacement_m,
        route_following=p.pedestrians in ("route-following", "keep-walking"),
        keep_walking_mps=keep_walking,
    )

    return LongitudinalParams(timing, ego_axis, accel, pedestrian=pedestrian)


def _up(x: float) -> float:
    """Round up to a centimetre, so that derived numbers hash stably."""
    return math.ceil(x * 100 - 1e-9) / 100


def _down(x: float) -> float:
    """Round down to a centimetre (a lower bound stays one)."""
    return math.floor(x * 100 + 1e-9) / 100


VEHICLE_GAMES = ("sumo-vehicles", "sumo-intersection")
"""The SUMO game of the ego against crossing vehicles, under its name and the name
of the bundled scenario it was first written for (the same game)."""

PEDESTRIAN_GAMES = ("sumo-pedestrians", "sumo-crosswalk")
"""The SUMO game of the ego against pedestrians on crossings (likewise)."""


def spec_kind(game: str) -> RoadUserKind:
    return RoadUserKind.VEHICLE if game in VEHICLE_GAMES else RoadUserKind.PERSON


@dataclass(frozen=True, slots=True)
class SumoGame:
    """A SUMO shield game with what the runtime needs to map observations."""

    kind: RoadUserKind
    params: LongitudinalParams
    scenario: Scenario
    geometry: ConflictGeometry

    def game(self, name: str) -> FactoredGame:
        return longitudinal_game(name, self.params)

    @property
    def n_other_states(self) -> int:
        """The other part's cells (without its passed state)."""
        axis = self.params.vehicle if self.params.vehicle is not None else self.params.pedestrian
        assert axis is not None
        return axis.n_states

    def pedestrian_q(self, users: Sequence[RoadUser]) -> np.ndarray:
        """Pedestrians' planar distances to the nearest conflict region (over crossings)."""
        size = np.array([u.length_m for u in users])
        x = np.array([u.x_m for u in users])
        y = np.array([u.y_m for u in users])
        return np.asarray(
            np.min(
                [pedestrian_distance(c, c.width_m, size, x, y) for c in self.geometry.crossings],
                axis=0,
            )
        )

    def other_cell(self, user: RoadUser) -> int:
        """The cell of one road user (scalar maths: a few dozen per step)."""
        p = self.params
        if p.vehicle is not None:
            return p.vehicle.cell_of(user.dist_to_zone_m, user.speed_mps)
        axis = p.pedestrian
        assert axis is not None
        if axis.route_following and self.walked_past(user):
            return axis.n_states
        q = nearest_crossing_distance(self.geometry.crossings, user.length_m, user.x_m, user.y_m)
        # The nearest cell the smooth coordinate may be in: the tables are monotone
        # in it (a farther pedestrian allows at least as much; tested), so it
        # stands for every cell of [q - J, q + J].
        return axis.nearest_cell_of(q)

    def walked_past(self, user: RoadUser) -> bool:
        """Route-following: the rest of its route keeps it out of every conflict region.

        It is on an edge of its route after the first, and from ``2 J`` behind
        where it is (SUMO may report it that far back), in the direction it walks
        that edge in, the rest of the route stays more than ``J`` away from every
        region: its progress never decreases, so it never comes back.
        """
        axis = self.params.pedestrian
        assert axis is not None
        if user.edge_id is None or user.edge_pos_m is None:
            return False
        clear = self.geometry.clearance(
            user.stream_id, user.edge_id, user.edge_pos_m, 2 * axis.displacement_m
        )
        return clear is not None and clear > axis.displacement_m

    def other_cells(self, users: Sequence[RoadUser]) -> IntArray:
        """The other part's cells of many road users of this game's kind."""
        if not users:
            return np.zeros(0, dtype=np.int64)
        p = self.params
        if p.vehicle is not None:
            d = np.array([u.dist_to_zone_m for u in users])
            v = np.array([u.speed_mps for u in users])
            return p.vehicle.cell(d, v)
        return np.array([self.other_cell(u) for u in users], dtype=np.int64)


def bind(
    game: str,
    p: SumoShieldParams,
    scenario: Scenario,
    geometry: ConflictGeometry,
) -> SumoGame:
    """Derive the game of a spec's kind and grid for the given scenario."""
    kind = spec_kind(game)
    params = derive(kind, scenario, geometry, p)
    return SumoGame(kind, params, scenario, geometry)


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
