"""One kind of road user's shield, bound to a scenario: road users to cells, cells to tables.

A :class:`KindShield` maps the ego and the other road users of one kind onto the
cells of its game (:class:`~sumoshield.abstraction.derive.SumoGame` does the
geometry) and reads the allowed-action tables of the shield solved for it.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from sumoshield.abstraction.derive import SumoGame
from sumoshield.abstraction.phantoms import Phantoms
from sumoshield.games.game import IntArray
from sumoshield.games.longitudinal import LongitudinalParams
from sumoshield.games.solve import InfoModel
from sumoshield.shield.shield import Shield
from sumoshield.sim.scenario import RoadUserKind
from sumoshield.sim.snapshot import RoadUser


@dataclass(frozen=True, eq=False)
class KindShield:
    """The shield of one kind of road user, bound to a scenario.

    Attributes:
        kind: Vehicles or pedestrians.
        shield: The solved shield.
        game: The game it was solved for, with the scenario's geometry.
        phantoms: Cells where a road user not seen yet may be (see
            :mod:`sumoshield.abstraction.phantoms`).
    """

    kind: RoadUserKind
    shield: Shield
    game: SumoGame
    phantoms: Phantoms

    @property
    def params(self) -> LongitudinalParams:
        return self.game.params

    @cached_property
    def n_other(self) -> int:
        """The other part's states, its passed state included."""
        return self.game.n_other_states + 1

    @cached_property
    def inserted_cells(self) -> IntArray:
        """:attr:`Phantoms.inserted` as an array (queried every step)."""
        return np.array(self.phantoms.inserted, dtype=np.int64)

    @cached_property
    def passed(self) -> int:
        """The other part's passed state: no longer a threat."""
        return self.game.n_other_states

    def ego_cell(self, ego: RoadUser) -> int:
        return self.params.ego.cell_of(ego.dist_to_zone_m, ego.speed_mps)

    def other_cells(self, users: list[RoadUser]) -> IntArray:
        """Cells of many road users of this kind at once."""
        return self.game.other_cells(users)

    def other_cell(self, user: RoadUser) -> int:
        """The cell of one road user."""
        return self.game.other_cell(user)

    def _table(self, delay: int) -> np.ndarray:
        return self.shield.artifact.arrays[f"allowed_{delay}"]

    def _history_index(self, history: tuple[int, ...]) -> int:
        idx = 0
        for a in history:
            idx = idx * len(self.shield.labels) + a
        return idx

    def allowed_many(
        self, delay: int, ego_state: int, history: tuple[int, ...], cells: IntArray
    ) -> int:
        """Bitwise AND of the allowed masks of ``(ego, other cell)`` over ``cells``."""
        if len(cells) == 0:
            return (1 << len(self.shield.labels)) - 1
        table = self._table(delay)
        if self.shield.info_model is InfoModel.EGO_EXACT:
            return int(np.bitwise_and.reduce(table[ego_state, cells]))
        idx = self._history_index(history)
        return int(np.bitwise_and.reduce(table[self.state_index(ego_state, cells), idx]))

    def state_index(self, ego_state: int, cells: IntArray) -> IntArray:
        """Controller states of the solved game for an ego cell and other cells."""
        return ego_state * self.n_other + cells

    def any_other(self, delay: int, ego_state: int, history: tuple[int, ...]) -> int:
        """Actions allowed whatever cell the other road user is in."""
        table = self._table(delay)
        if self.shield.info_model is InfoModel.EGO_EXACT:
            row = table[ego_state, :]
        else:
            idx = self._history_index(history)
            row = table[self.state_index(ego_state, np.arange(self.n_other)), idx]
        return int(np.bitwise_and.reduce(row))
