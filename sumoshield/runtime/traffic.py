"""Traffic-level shielding: one game per kind of road user, many road users at once.

Each decision step the ego's allowed set is the intersection, over every
relevant road user, of what the shield of that road user's kind allows; the
corrective action maximises the *minimum* heuristic score over them. Road users
that may exist but are not in the view are covered by *phantoms*:

* while nothing is known (during the first ``k`` steps, before the first frame
  is delivered, and when lost frames exceed the loss assumption; see
  :mod:`sumoshield.runtime.delay`) every other cell is possible: the allowed set
  is the intersection over all of them, at the largest delay solved;
* otherwise, a road user not in the view (observed ``a`` steps ago) entered the
  network at its departure point at most ``a`` steps ago: a phantom there (for
  vehicles the open cell beyond the range, at any speed) with delay ``a``. (Both
  kinds of phantom cell can stay where they are for a round, so a phantom aged
  ``a`` covers a road user that entered later as well.)

An empty intersection is an event: it is counted and the ego brakes as hard as
it can. A shield never allows everything by default.

Information models:

* ego-exact: the knowledge is ``(ego cell now, other's cell when observed)``;
* full state: the knowledge is ``((ego cell, other's cell) when observed, the
  ego's actions since)``; the harness keeps the ego's own history.
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from sumoshield.errors import ConfigError
from sumoshield.games.game import IntArray
from sumoshield.games.longitudinal import LongitudinalParams
from sumoshield.games.solve import InfoModel
from sumoshield.runtime.delay import DelayedView
from sumoshield.shield.shield import Shield
from sumoshield.sim.scenario import RoadUserKind
from sumoshield.sim.shields import SumoGame
from sumoshield.sim.snapshot import RoadUser


@dataclass(frozen=True, slots=True)
class Verdict:
    """The shield's verdict at one decision step."""

    proposed: int
    action: int  # -1: empty allowed set, brake as hard as possible
    allowed: int
    scores: tuple[float, ...] | None
    stale: int
    decide_ns: int

    @property
    def intervened(self) -> bool:
        return self.action != self.proposed

    @property
    def empty(self) -> bool:
        return self.allowed == 0


@dataclass
class KindShield:
    """The shield of one kind of road user, bound to a scenario."""

    kind: RoadUserKind
    shield: Shield
    game: SumoGame
    phantom_cells: tuple[int, ...]
    n_other: int = field(init=False)
    passed: int = field(init=False)

    def __post_init__(self) -> None:
        p = self.params
        axis = p.vehicle if p.vehicle is not None else p.pedestrian
        assert axis is not None
        self.n_other = axis.n_states + 1
        self.passed = axis.n_states

    @property
    def params(self) -> LongitudinalParams:
        return self.game.params

    def ego_cell(self, ego: RoadUser) -> int:
        return self.params.ego.cell_of(ego.dist_to_zone_m, ego.speed_mps)

    def other_cells(self, users: list[RoadUser]) -> IntArray:
        """Cells of many road users of this kind at once."""
        return self.game.other_cells(users)

    def other_cell(self, user: RoadUser) -> int:
        """The cell of one road user."""
        return self.game.other_cell(user)

    def allowed_many(
        self, delay: int, ego_state: int, history: tuple[int, ...], cells: IntArray
    ) -> int:
        """Bitwise AND of the allowed masks of ``(ego, other cell)`` over ``cells``."""
        if len(cells) == 0:
            return (1 << len(self.shield.labels)) - 1
        table = self.shield.artifact.arrays[f"allowed_{delay}"]
        if self.shield.info_model is InfoModel.EGO_EXACT:
            return int(np.bitwise_and.reduce(table[ego_state, cells]))
        idx = 0
        for a in history:
            idx = idx * len(self.shield.labels) + a
        return int(np.bitwise_and.reduce(table[self.state_index(ego_state, cells), idx]))

    def state_index(self, ego_state: int, cells: IntArray) -> IntArray:
        """Controller states of the solved game for an ego cell and other cells."""
        return ego_state * self.n_other + cells

    def any_other(self, delay: int, ego_state: int, history: tuple[int, ...]) -> int:
        """Actions allowed whatever cell the other road user is in."""
        idx = 0
        for a in history:
            idx = idx * len(self.shield.labels) + a
        table = self.shield.artifact.arrays[f"allowed_{delay}"]
        if self.shield.info_model is InfoModel.EGO_EXACT:
            row = table[ego_state, :]
        else:
            row = table[self.state_index(ego_state, np.arange(self.n_other)), idx]
        return int(np.bitwise_and.reduce(row))


class TrafficShield:
    """Decides the ego's action from the delayed view of every road user."""

    def __init__(
        self,
        kinds: list[KindShield],
        delay_steps: int,
        info_model: InfoModel,
        trust_stale: bool = False,
        horizon: int | None = None,
        injected_delay: int | None = None,
    ) -> None:
        """
        Args:
            kinds: One shield per kind of road user.
            delay_steps: The shield's delay bound ``k``.
            info_model: Ego-exact or full state.
            trust_stale: Treat observations older than the bound as if they were
                ``k`` steps old (what an unsound shield under a larger delay does;
                only with ``--allow-unsound``). Otherwise they fail closed.
            horizon: ``H``, the largest delay the shield is solved for
                (:func:`~sumoshield.runtime.delay.history_horizon` of ``k``; default ``k``).
            injected_delay: The run's delay when it is below the bound ``k``
                (default ``k``): observations then age from it to it plus
                ``H - k`` lost frames.
        """
        self.kinds = {k.kind: k for k in kinds}
        self.k = delay_steps
        self.horizon = delay_steps if horizon is None else horizon
        first = delay_steps if injected_delay is None else min(injected_delay, delay_steps)
        self.ages = range(first, first + self.horizon - delay_steps + 1)  # the ages a run brings
        if not trust_stale:
            self._check_loss_proof()
        self.trust_stale = trust_stale
        self.info_model = info_model
        self.labels = kinds[0].shield.labels
        self.full_mask = (1 << len(self.labels)) - 1
        # Full state: the ego's cells (per kind) and actions of the last k+extra steps.
        self._ego_cells: deque[dict[RoadUserKind, int]] = deque(maxlen=64)
        self._actions: deque[int] = deque(maxlen=64)

    def _check_loss_proof(self) -> None:
        """Refuse up front a horizon whose lost frames could empty the allowed set.

        Observations may age through :attr:`ages`, one lost frame at a time: each
        step ``a -> a + 1`` must keep every allowed action's outcome winning
        (:meth:`~sumoshield.shield.shield.Shield.loss_proof`).
        """
        lo, hi = self.ages[0], self.ages[-1]
        for ks in self.kinds.values():
            for age in self.ages[:-1]:
                if not ks.shield.loss_proof(age):
                    raise ConfigError(
                        f"The {ks.kind.value} shield of scenario {ks.game.scenario.source.name} "
                        f"cannot cope with lost frames: an action it allows at observation age "
                        f"{age} can leave none allowed at age {age + 1}, and the run needs ages "
                        f"{lo}..{hi} (delay {lo} plus max_consecutive_losses {hi - lo}); set "
                        f"max_consecutive_losses to at most {age - lo}."
                    )

    def decide(self, ego: RoadUser, view: DelayedView | None, proposed: int) -> Verdict:
        """The verdict on ``proposed``; ``view`` None means nothing is known."""
        start = time.perf_counter_ns()
        self._ego_cells.append({kind: ks.ego_cell(ego) for kind, ks in self.kinds.items()})
        mask = self.full_mask
        stale = 0
        queries: list[tuple[KindShield, int, IntArray]] = []  # (kind, delay, other cells)
        for kind, ks in self.kinds.items():
            limit = ks.shield.max_delay
            if self.info_model is InfoModel.FULL_STATE:
                limit = min(limit, len(self._ego_cells) - 1)
            if view is None:  # nothing known: the other may be anywhere
                d = min(self.horizon, limit)
                state, hist = self._knowledge(ks, d)
                mask &= ks.any_other(d, state, hist)
                continue
            # Every observation of a view has the view's age (one frame, or all k old).
            age = min(view.age, self.k) if self.trust_stale else view.age
            if age > limit:
                mask = 0  # no sound strategy for an observation this old: fail closed
                continue
            found = set(ks.phantom_cells)
            # A plain loop: a few dozen road users, where numpy's per-call cost dominates.
            for obs in view.observations:
                if obs.user.kind is not kind:
                    continue
                stale += obs.stale
                cell = ks.other_cell(obs.user)
                if cell != ks.passed:
                    found.add(cell)
            queries.append((ks, age, np.fromiter(found, dtype=np.int64, count=len(found))))
        for ks, delay, other in queries:
            state, hist = self._knowledge(ks, delay)
            mask &= ks.allowed_many(delay, state, hist, other)
        action, scores = proposed, None
        if not mask >> proposed & 1:
            if mask == 0:
                action = -1
            elif mask & (mask - 1) == 0:  # a single allowed action: nothing to choose
                action = mask.bit_length() - 1
            else:
                scores = self._min_scores(queries)
                best, best_score = -1, -np.inf
                for a, score in enumerate(scores):
                    if mask >> a & 1 and score > best_score:
                        best, best_score = a, score
                action = best
        self._actions.append(max(action, 0))
        return Verdict(proposed, action, mask, scores, stale, time.perf_counter_ns() - start)

    def _knowledge(self, ks: KindShield, delay: int) -> tuple[int, tuple[int, ...]]:
        """The ego part of a knowledge state ``delay`` steps old, and the pending actions.

        Ego-exact: the ego's current cell. Full state: its cell ``delay`` steps ago
        and the actions applied since.
        """
        if self.info_model is InfoModel.EGO_EXACT:
            return self._ego_cells[-1][ks.kind], ()
        e_old = self._ego_cells[-1 - delay][ks.kind]
        hist = tuple(self._actions)[len(self._actions) - delay :] if delay else ()
        return e_old, hist

    def _min_scores(self, queries: list[tuple[KindShield, int, IntArray]]) -> tuple[float, ...]:
        """Per action, the minimum over road users of its forward-set mean."""
        worst = [np.inf] * len(self.labels)
        for ks, delay, cells in queries:
            e, hist = self._knowledge(ks, delay)
            for state in ks.state_index(e, cells):
                for a, score in enumerate(ks.shield.scores(delay, int(state), hist)):
                    worst[a] = min(worst[a], score)
        return tuple(worst)
