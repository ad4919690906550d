"""The runtime side of a shield: allowed sets and corrective actions by lookup.

A :class:`Shield` wraps a loaded artifact. Knowledge states are addressed by a
controller-state index of the solved game and, in the full-state model, the
pending actions (oldest first):

* full state: ``state`` indexes the flat game, ``history`` has ``delay`` actions;
* ego-exact: ``state = e * n_other_states + o`` over the parts (with their passed
  states), ``o`` being the other road user's *delayed* state; ``history`` is empty.

:meth:`Shield.allowed` is one array lookup. :meth:`Shield.scores` computes the
mean heuristic over each action's forward set on demand, and caches it: only
the knowledge states a run visits and that need a correction pay for it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sumoshield.errors import ArtifactError
from sumoshield.games.heuristics import best_action, forward_from, forward_set
from sumoshield.games.solve import InfoModel
from sumoshield.games.spec import ShieldSpec
from sumoshield.shield.artifact import ShieldArtifact, load_artifact
from sumoshield.shield.verify import check_structure, verify_remembered


@dataclass(frozen=True, slots=True)
class Decision:
    """What the shield did with a proposed action.

    ``action`` is ``-1`` when the allowed set is empty (the caller fails closed).
    """

    proposed: int
    action: int
    allowed: int

    @property
    def intervened(self) -> bool:
        return self.action != self.proposed


class Shield:
    """Query interface over a shield artifact."""

    def __init__(self, artifact: ShieldArtifact, where: str | None = None) -> None:
        """Wrap an artifact after checking its structure (shapes, delays, label bits).

        Args:
            artifact: The loaded artifact.
            where: How to name it in messages (its path).
        """
        check_structure(artifact, where)
        self.artifact = artifact
        meta = artifact.meta
        self.labels: tuple[str, ...] = tuple(meta["labels"])
        self.info_model = InfoModel(meta["info_model"])
        self.heuristic: str = meta["heuristic"]
        self.max_delay: int = artifact.max_delay
        arrays = artifact.arrays
        try:
            self._allowed = [arrays[f"allowed_{k}"] for k in artifact.delays]
            self._value = arrays[self.heuristic].astype(np.float64)
            if self.info_model is InfoModel.FULL_STATE:
                self._rounds = [arrays[f"round_succ_{a}"] for a in range(len(self.labels))]
            else:
                self._ego = [arrays[f"ego_succ_{a}"] for a in range(len(self.labels))]
                self._other = arrays["other_succ"]
        except KeyError as exc:
            raise ArtifactError(f"Shield artifact lacks array {exc}.") from None
        self._cache: dict[tuple[int, int, tuple[int, ...]], tuple[float, ...]] = {}
        self._reach_cache: dict[tuple[int, int], NDArray[np.int64]] = {}
        self._loss_proof: dict[int, bool] = {}
        if self.info_model is InfoModel.EGO_EXACT:
            self.n_other_states = self._other.shape[0]
            self.n_ego_states = self._ego[0].shape[0]

    @staticmethod
    def load(
        path: Path, expect: dict[str, Any] | None = None, spec: ShieldSpec | None = None
    ) -> Shield:
        """Load an artifact: checksums, metadata and structure always; with ``spec``
        also the certificate check against the spec's game, remembered beside the
        file (what the cache does, :func:`~sumoshield.shield.cache.load_cached`;
        :func:`~sumoshield.shield.verify.verify_remembered`)."""
        artifact = load_artifact(path, expect)
        shield = Shield(artifact, where=str(path))
        if spec is not None:
            verify_remembered(artifact, spec, Path(path))
        return shield

    def loss_proof(self, age: int) -> bool:
        """Whether one more lost observation never empties the allowed set.

        That is: at every knowledge state of observation age ``age``, every allowed
        action leads to knowledge states of age ``age + 1`` (the same observation,
        one round older) that are winning. Ego-exact: ``(e, o)`` with action ``b``
        to ``(e', o)`` for every ego successor ``e'``. Full state: ``(s, h)`` to
        ``(s, h b)``. The maximally permissive strategy of a fixed delay does not
        promise this (a player one round further behind may need to act
        differently); it is checked, once per loaded shield and age, before a run
        with lossy delivery relies on it (see :mod:`sumoshield.runtime.delay`).
        """
        found = self._loss_proof.get(age)
        if found is None:
            found = self._check_loss_proof(age)
            self._loss_proof[age] = found
        return found

    def _check_loss_proof(self, age: int) -> bool:
        now, older = self._allowed[age], self._allowed[age + 1]
        n_labels = len(self.labels)
        for b in range(n_labels):
            has = (now >> now.dtype.type(b)) & 1 != 0
            if self.info_model is InfoModel.FULL_STATE:
                # (s, idx(h)) -> (s, idx(h) * A + b): h1 stays the most significant digit.
                ok = older[:, b::n_labels] != 0
            else:
                ok = np.ones(now.shape, dtype=bool)
                for succ in self._ego[b].T:  # one column of ego successors at a time
                    valid = succ >= 0
                    ok &= ~valid[:, None] | (older[np.where(valid, succ, 0)] != 0)
            if np.any(has & ~ok):
                return False
        return True

    # -- lookups ----------------------------------------------------------------

    def allowed(self, delay: int, state: int, history: Sequence[int] = ()) -> int:
        """Bit mask of the allowed actions at a knowledge state (0: not winning)."""
        table = self._allowed[delay]
        if self.info_model is InfoModel.EGO_EXACT:
            return int(table.flat[state])
        idx = 0
        for a in history:
            idx = idx * len(self.labels) + a
        return int(table[state, idx])

    def scores(self, delay: int, state: int, history: Sequence[int] = ()) -> tuple[float, ...]:
        """Mean heuristic value over each action's forward set (computed once)."""
        key = (delay, state, tuple(history))
        cached = self._cache.get(key)
        if cached is None:
            if self.info_model is InfoModel.FULL_STATE:
                # The pending actions' part of the forward set is shared by all actions.
                now = forward_set(self._rounds, state, history)
                sets = [forward_from(self._rounds, now, a) for a in range(len(self.labels))]
            else:
                sets = [self.forward(delay, state, history, a) for a in range(len(self.labels))]
            cached = tuple(float(self._value[fs].mean()) if len(fs) else -np.inf for fs in sets)
            self._cache[key] = cached
        return cached

    def forward(
        self, delay: int, state: int, history: Sequence[int], action: int
    ) -> NDArray[np.int64]:
        """The states the game may be in one round after ``action`` is applied."""
        if self.info_model is InfoModel.FULL_STATE:
            return forward_set(self._rounds, state, [*history, action])
        e, o = divmod(state, self.n_other_states)
        es = self._ego[action][e]
        es = es[es >= 0]
        os_ = self._reach(o, delay + 1)
        states = es[:, None].astype(np.int64) * self.n_other_states + os_[None, :]
        return np.asarray(states.reshape(-1), dtype=np.int64)

    def _reach(self, o: int, rounds: int) -> NDArray[np.int64]:
        """The other's states ``rounds`` moves after ``o`` (cached)."""
        key = (o, rounds)
        found: NDArray[np.int64] | None = self._reach_cache.get(key)
        if found is None:
            found = np.array([o], dtype=np.int64)
            for _ in range(rounds):
                nxt = self._other[found].reshape(-1)
                found = np.unique(nxt[nxt >= 0]).astype(np.int64)
            self._reach_cache[key] = found
        return found

    def decide(self, delay: int, state: int, history: Sequence[int], proposed: int) -> Decision:
        """Keep the proposed action if allowed, else the best-scoring allowed one."""
        mask = self.allowed(delay, state, history)
        if mask >> proposed & 1:
            return Decision(proposed, proposed, mask)
        if mask == 0:
            return Decision(proposed, -1, 0)
        return Decision(proposed, best_action(mask, self.scores(delay, state, history)), mask)
