"""Traffic-level shielding: one game per kind of road user, many road users at once.

Each decision step the ego's allowed set is the intersection, over every
relevant road user, of what the shield of that road user's kind allows; the
corrective action maximises the *minimum* heuristic score over them. Road users
that may exist but are not in the view are covered by *phantoms*:

* during the first ``k`` steps nothing has been delivered yet, so every other
  cell is possible: the allowed set is the intersection over all of them;
* after that, a road user first seen within the last ``k`` steps entered the
  network at its departure point at most ``k`` steps ago: a phantom there (for
  vehicles the open cell beyond the range, at any speed) with delay ``k``.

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
from dataclasses import dataclass

import numpy as np

from sumoshield.abstraction.binding import BoundShield
from sumoshield.abstraction.cells import KindShield
from sumoshield.games.game import IntArray
from sumoshield.games.solve import InfoModel
from sumoshield.runtime.delay import DelayedObservation
from sumoshield.sim.scenario import RoadUserKind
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


class TrafficShield:
    """Decides the ego's action from the delayed view of every road user."""

    def __init__(self, bound: BoundShield) -> None:
        """
        Args:
            bound: The shield bound to the run. When it is unsound (the injected
                delay exceeds its bound ``k``, only with ``--allow-unsound``),
                observations older than ``k`` are treated as if they were ``k``
                steps old (what an unsound shield under a larger delay does);
                otherwise they fail closed.
        """
        self.bound = bound
        self.kinds = {k.kind: k for k in bound.kinds}
        self.k = bound.bound
        self.trust_stale = bound.unsound
        self.info_model = bound.info_model
        self.labels = bound.labels
        self.full_mask = (1 << len(self.labels)) - 1
        # Full state: the ego's cells (per kind) and actions of the last k+extra steps.
        self._ego_cells: deque[dict[RoadUserKind, int]] = deque(maxlen=64)
        self._actions: deque[int] = deque(maxlen=64)

    def decide(
        self, ego: RoadUser, view: tuple[DelayedObservation, ...] | None, proposed: int
    ) -> Verdict:
        start = time.perf_counter_ns()
        self._ego_cells.append({kind: ks.ego_cell(ego) for kind, ks in self.kinds.items()})
        mask = self.full_mask
        stale = 0
        queries: list[tuple[KindShield, int, IntArray]] = []  # (kind, delay, other cells)
        for kind, ks in self.kinds.items():
            if view is None:  # nothing delivered yet: the other may be anywhere
                d = min(self.k, len(self._ego_cells) - 1)
                state, hist = self._knowledge(ks, d)
                mask &= ks.any_other(d, state, hist)
                continue
            limit = ks.shield.max_delay
            if self.info_model is InfoModel.FULL_STATE:
                limit = min(limit, len(self._ego_cells) - 1)
            # Phantoms: a road user not in the view appeared less than k steps ago,
            # so it was at a phantom cell some j <= k steps ago.
            by_age: dict[int, set[int]] = {
                j: set(ks.phantoms.inserted) for j in range(min(self.k, limit) + 1)
            }
            by_age[self.k].update(ks.phantoms.edge)
            # A plain loop: a few dozen road users, where numpy's per-call cost dominates.
            for obs in view:
                if obs.user.kind is not kind:
                    continue
                stale += obs.stale
                age = min(obs.age, self.k) if self.trust_stale else obs.age
                if age > limit:
                    mask = 0  # no sound strategy for an observation this old: fail closed
                    continue
                cell = ks.other_cell(obs.user)
                if cell != ks.passed:
                    by_age.setdefault(age, set()).add(cell)
            for age, found in by_age.items():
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
