"""The paper's reference games as SUMO shields, mapped the way the reference did.

For comparison only: the reference maps continuous state onto its grid by
rounding, which is not an over-approximation (the paper notes that its shield
"occasionally enters states with empty strategy due to discretization errors").

* ``paper-intersection``: ``ed``/``ad`` are the distances to the conflict zone
  rounded to the nearest even metre and clamped to ``[0, 100]`` (inside the zone:
  0), ``ev``/``av`` the speeds rounded and clamped to ``[0, 10]``, ``w = 0``; a
  road user past its zone is the joint sink.
* ``paper-crosswalk``: ``d1`` the ego's distance rounded to ``[0, 100]``, ``v`` its
  speed rounded to ``[0, 20]``, ``d2`` the pedestrian's distance to the conflict
  region rounded to ``[0, 100]``.

Both games have the full-state model only.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from sumoshield.abstraction.cells import KindShield
from sumoshield.abstraction.derive import SumoGame
from sumoshield.abstraction.phantoms import Phantoms
from sumoshield.games.game import IntArray
from sumoshield.games.paper import CarParams, PedestrianParams, _car_part
from sumoshield.shield.shield import Shield
from sumoshield.sim.scenario import RoadUserKind
from sumoshield.sim.snapshot import RoadUser

PASSED = -1


@dataclass(frozen=True, eq=False)
class ReferenceKind(KindShield):
    """A :class:`KindShield` over one of the paper's games (full state)."""

    reference: CarParams | PedestrianParams = field(default_factory=CarParams)
    extent_ego_m: float = 0.0
    extent_other_m: float = 0.0

    @cached_property
    def _indexes(self) -> tuple[IntArray, IntArray | None]:
        if isinstance(self.reference, CarParams):
            p = self.reference
            return _car_part(p, with_flag=True).index, _car_part(p, with_flag=False).index
        q = self.reference
        cp = CarParams(
            max_distance_m=q.max_distance_m,
            distance_step_m=1,
            max_speed_mps=q.max_speed_mps,
            flag_max_speed_mps=q.flag_max_speed_mps,
        )
        return _car_part(cp, with_flag=True).index, None

    @property
    def _ego_index(self) -> IntArray:
        return self._indexes[0]

    @property
    def _adv_index(self) -> IntArray:
        adv = self._indexes[1]
        assert adv is not None
        return adv

    @property
    def n_ego_states(self) -> int:
        return int(self._ego_index.max()) + 1

    @cached_property
    def n_other(self) -> int:
        if isinstance(self.reference, CarParams):
            return int(self._adv_index.max()) + 1
        return self.reference.max_pedestrian + 1

    @cached_property
    def passed(self) -> int:
        return PASSED

    @property
    def sink(self) -> int:
        return self.n_ego_states * self.n_other

    def ego_cell(self, ego: RoadUser) -> int:
        if ego.dist_to_zone_m < -self.extent_ego_m:
            return PASSED
        if isinstance(self.reference, CarParams):
            p = self.reference
            d = int(np.clip(2 * round(ego.dist_to_zone_m / 2), 0, p.max_distance_m))
            v = int(np.clip(round(ego.speed_mps), 0, p.max_speed_mps))
            return int(self._ego_index[d // p.distance_step_m, v, 0])
        q = self.reference
        d = int(np.clip(round(ego.dist_to_zone_m), 0, q.max_distance_m))
        v = int(np.clip(round(ego.speed_mps), 0, q.max_speed_mps))
        return int(self._ego_index[d, v, 0])

    def other_cells(self, users: list[RoadUser]) -> IntArray:
        if not users:
            return np.zeros(0, dtype=np.int64)
        if isinstance(self.reference, CarParams):
            p = self.reference
            d = np.array([u.dist_to_zone_m for u in users])
            v = np.array([u.speed_mps for u in users])
            dd = np.clip(2 * np.round(d / 2), 0, p.max_distance_m).astype(np.int64)
            vv = np.clip(np.round(v), 0, p.max_speed_mps).astype(np.int64)
            cells = self._adv_index[dd // p.distance_step_m, vv, 0]
            return np.where(d < -self.extent_other_m, PASSED, cells)
        q = self.game.pedestrian_q(users)
        return np.clip(np.round(q), 0, self.reference.max_pedestrian).astype(np.int64)

    def other_cell(self, user: RoadUser) -> int:
        return int(self.other_cells([user])[0])

    def state_index(self, ego_state: int, cells: IntArray) -> IntArray:
        if ego_state == PASSED:
            return np.full(len(cells), self.sink, dtype=np.int64)
        return np.where(cells == PASSED, self.sink, ego_state * self.n_other + cells)


def reference_kind(
    shield: Shield, game: SumoGame, params: CarParams | PedestrianParams
) -> ReferenceKind:
    """Bind a paper game's shield to a SUMO scenario."""
    p = game.params
    if p.vehicle is not None:
        assert isinstance(params, CarParams)
        top = params.max_distance_m // params.distance_step_m
        adv_index = _car_part(params, with_flag=False).index
        edge = tuple(int(adv_index[top, v, 0]) for v in range(params.max_speed_mps + 1))
        return ReferenceKind(
            RoadUserKind.VEHICLE,
            shield,
            game,
            Phantoms(edge, ()),
            reference=params,
            extent_ego_m=p.ego.extent_m,
            extent_other_m=p.vehicle.extent_m,
        )
    assert isinstance(params, PedestrianParams)
    return ReferenceKind(
        RoadUserKind.PERSON,
        shield,
        game,
        Phantoms((params.max_pedestrian,), ()),
        reference=params,
        extent_ego_m=p.ego.extent_m,
    )
