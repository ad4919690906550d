"""Traffic-level shielding: one game per kind of road user, many road users at once.

Each decision step the ego's allowed set is the intersection, over every
relevant road user, of what the shield of that road user's kind allows; the
corrective action maximises the *minimum* heuristic score over them. Road users
that may exist but are not in the view are covered by *phantoms*:

* while nothing is known (during the first ``k`` steps, before the first frame
  is delivered, and when lost frames exceed the loss assumption; see
  :mod:`sumoshield.runtime.delay`) every other cell is possible: the allowed set
  is the intersection over all of them, at the largest delay solved;
* otherwise, a road user not in the view (taken ``a`` steps ago) appeared after
  it: it came in through the edge of the sensing range, or SUMO inserted it,
  some ``j <= a`` steps ago. Phantoms at the range's edge (the open cells) are
  queried at age ``a`` (what they reach in ``j`` steps they reach in ``a``),
  phantoms at insertion positions at every age ``0..a``
  (:mod:`sumoshield.abstraction.phantoms`).

An empty intersection is an event: it is counted, and the ego brakes as hard as it
can before its zone, or accelerates out of it once inside
(:func:`sumoshield.runtime.loop.fail_safe_acceleration`). A shield never allows
everything by default.

Information models:

* ego-exact: the knowledge is ``(ego cell now, other's cell when observed)``;
* full state: the knowledge is ``((ego cell, other's cell) when observed, the
  ego's actions since)``; the harness keeps the ego's own history.
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass

import numpy as np

from sumoshield.abstraction.binding import BoundShield
from sumoshield.abstraction.cells import KindShield
from sumoshield.errors import ConfigError
from sumoshield.games.game import IntArray
from sumoshield.games.heuristics import best_action
from sumoshield.games.solve import InfoModel
from sumoshield.runtime.delay import DelayedView
from sumoshield.sim.scenario import RoadUserKind
from sumoshield.sim.snapshot import RoadUser


@dataclass(frozen=True, slots=True)
class Verdict:
    """The shield's verdict at one decision step."""

    proposed: int
    action: int  # -1: empty allowed set (the loop's fail-safe acceleration)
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


@dataclass(frozen=True, slots=True)
class Assessment:
    """A shield's allowed set at one decision step, before an action is proposed.

    ``allowed`` is a bit mask over the labels (bit ``a`` set: action ``a`` keeps the
    ego safe), ``stale`` the stale observations read, ``assess_ns`` the time taken;
    ``queries`` are the per-kind tables' queries (:class:`TrafficShield`), from which
    a corrective action is scored.
    """

    allowed: int
    stale: int
    assess_ns: int
    queries: tuple[tuple[KindShield, int, IntArray], ...] = ()


class TrafficShield:
    """Decides the ego's action from the delayed view of every road user."""

    def __init__(self, bound: BoundShield) -> None:
        """
        Args:
            bound: The shield bound to the run, with its delay budget: the
                injected delay, the bound ``k`` and the horizon ``H`` it is solved
                to (observations age through :attr:`~sumoshield.sim.budget.DelayBudget.ages`).
                When it is unsound (the injected delay exceeds ``k``, only with
                ``--allow-unsound``), observations older than ``k`` are read as if
                they were ``k`` steps old (:meth:`~sumoshield.sim.budget.DelayBudget.read_age`:
                what an unsound shield under a larger delay does); otherwise they
                fail closed.
        """
        self.bound = bound
        if bound.composed:
            raise TypeError("a composed shield is decided by runtime.commitment")
        self.kinds = {k.kind: k for k in bound.kinds if isinstance(k, KindShield)}
        self.budget = bound.budget
        if not self.budget.unsound:
            self._check_loss_proof()
        self.info_model = bound.info_model
        self.labels = bound.labels
        self.full_mask = (1 << len(self.labels)) - 1
        # Full state: the ego's cells (per kind) and actions of the last k+extra steps.
        self._ego_cells: deque[dict[RoadUserKind, int]] = deque(maxlen=64)
        self._actions: deque[int] = deque(maxlen=64)

    def _check_loss_proof(self) -> None:
        """Refuse up front a horizon whose lost frames could empty the allowed set.

        Observations may age through the budget's ages, one lost frame at a time: each
        step ``a -> a + 1`` must keep every allowed action's outcome winning
        (:meth:`~sumoshield.shield.shield.Shield.loss_proof`).
        """
        ages = self.budget.ages
        lo, hi = ages[0], ages[-1]
        for ks in self.kinds.values():
            for age in ages[:-1]:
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
        return self.choose(self.assess(ego, view), proposed)

    def assess(self, ego: RoadUser, view: DelayedView | None) -> Assessment:
        """The allowed set at this decision step, before an action is proposed
        (once per step: it records the ego's cell for the full-state history)."""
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
                d = min(self.budget.horizon, limit)
                state, hist = self._knowledge(ks, d)
                mask &= ks.any_other(d, state, hist)
                continue
            # Every observation of a view has the view's age (one frame, or all k old).
            age = self.budget.read_age(view.age)
            if age > limit:
                mask = 0  # no sound strategy for an observation this old: fail closed
                continue
            found = set(ks.phantoms.edge)
            # A plain loop: a few dozen road users, where numpy's per-call cost dominates.
            for obs in view.observations:
                if obs.user.kind is not kind or obs.user.dist_to_zone_m == np.inf:
                    continue  # another kind, or only ever in the ego's lanes
                stale += obs.stale
                cell = ks.other_cell(obs.user)
                if cell != ks.passed:
                    found.add(cell)
            queries.append((ks, age, np.fromiter(found, dtype=np.int64, count=len(found))))
            # A road user not in the view appeared after it was taken: some j <= age
            # steps ago, at an insertion cell (phantoms at the range's edge need only
            # age `age`: see sumoshield.abstraction.phantoms).
            if ks.phantoms.inserted:
                inserted = ks.inserted_cells
                queries.extend((ks, j, inserted) for j in range(min(age, limit) + 1))
        for ks, delay, other in queries:
            state, hist = self._knowledge(ks, delay)
            mask &= ks.allowed_many(delay, state, hist, other)
        return Assessment(mask, stale, time.perf_counter_ns() - start, tuple(queries))

    def choose(self, assessment: Assessment, proposed: int) -> Verdict:
        """The verdict on ``proposed`` given this step's :meth:`assess` (once per step:
        it records the applied action for the full-state history)."""
        start = time.perf_counter_ns()
        mask, queries = assessment.allowed, list(assessment.queries)
        action, scores = proposed, None
        if not mask >> proposed & 1:
            if mask == 0:
                action = -1
            elif mask & (mask - 1) == 0:  # a single allowed action: nothing to choose
                action = mask.bit_length() - 1
            else:
                scores = self._min_scores(queries)
                action = best_action(mask, scores)
        self._actions.append(max(action, 0))
        took = assessment.assess_ns + time.perf_counter_ns() - start
        return Verdict(proposed, action, mask, scores, assessment.stale, took)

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
