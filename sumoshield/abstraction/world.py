"""A run's world: its scenario and what is read and derived from it, once.

A shielded run needs the scenario, the facts of its network, its conflict
geometry and the games derived from them for the shield's spec; the binding,
the session, the recorder and the spec hash all read them. :class:`World` holds
them together, made once per run by :meth:`sumoshield.abstraction.binding.
ShieldCache.world` (a sweep worker's cache makes it once per scenario for all its
runs) and handed down; nothing below it reads the scenario's files again.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from sumoshield.abstraction.derive import SumoGame, SumoShieldParams, bind
from sumoshield.sim.geometry import ConflictGeometry
from sumoshield.sim.network import NetworkFacts
from sumoshield.sim.scenario import RoadUserKind, Scenario


@dataclass(frozen=True, eq=False)
class World:
    """One scenario and what is read and derived from it.

    Attributes:
        scenario: The scenario (with a run's overrides).
        network: The facts of its network (read when it was loaded).
        geometry: Its conflict geometry.
    """

    scenario: Scenario
    network: NetworkFacts
    geometry: ConflictGeometry
    _games: dict[tuple[str, str], SumoGame] = field(default_factory=dict, repr=False)

    @property
    def crossing_kinds(self) -> set[RoadUserKind]:
        """The kinds of road user whose paths cross the ego's (the ones a shield must cover)."""
        kinds = set()
        if self.geometry.vehicles:
            kinds.add(RoadUserKind.VEHICLE)
        if self.geometry.crossings:
            kinds.add(RoadUserKind.PERSON)
        return kinds

    @property
    def crossing_top_speed_mps(self) -> float:
        """The top speed of the fastest vehicle flow meeting the ego's route (0: none)."""
        geometry = self.geometry
        return max(
            (
                f.top_speed_mps
                for f in self.scenario.flows
                if geometry.vehicle_conflict(f.id) is not None
            ),
            default=0.0,
        )

    def game(self, name: str, params: SumoShieldParams) -> SumoGame:
        """The SUMO game ``name`` with the grid of ``params`` derived for this world,
        once (:func:`~sumoshield.abstraction.derive.bind`).

        Raises:
            ConfigError: As :func:`~sumoshield.abstraction.derive.derive`.
        """
        key = (name, repr(params))
        found = self._games.get(key)
        if found is None:
            found = self._games[key] = bind(name, params, self.scenario, self.geometry)
        return found


__all__ = ["World"]
