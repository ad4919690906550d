"""Delayed shields for the treasure experiment and their corrective actions.

:class:`DelayedShields` holds, from one synthesised artifact, the allowed-action
tables of delays ``0 … k`` and both heuristic vectors (robustness ``phi_r`` and
controllability ``phi_c``), so one synthesis serves every row of Table 2.

A proposed action outside the allowed set is replaced according to a
:class:`Correction`:

* ``ROBUSTNESS`` / ``CONTROLLABILITY``: the allowed action with the highest mean
  heuristic over its forward set, ties to the lowest label index
  (:func:`~sumoshield.games.heuristics.best_action`). The choice depends on the
  knowledge state only, so it is computed once per visited knowledge state and
  cached.
* ``RANDOM``: an allowed action uniformly at random (the issue's baseline).
* ``RESAMPLE``: the robot's own policy redrawn over the allowed actions, which is
  what the reference implementation's "trivial strategy" row of ``exp3.txt``
  does (``chaseGame.cpp``, ``move_with_preemptive_shield``).
"""

from __future__ import annotations

import enum
from collections.abc import Sequence

import numpy as np

from sumoshield.errors import ArtifactError
from sumoshield.games.game import Game, IntArray
from sumoshield.games.heuristics import best_action, forward_set
from sumoshield.games.solve import MaskArray, sorted_unique
from sumoshield.shield.artifact import ShieldArtifact


class Correction(enum.StrEnum):
    """How an unsafe proposal is replaced."""

    ROBUSTNESS = "robustness"
    CONTROLLABILITY = "controllability"
    RANDOM = "random"
    RESAMPLE = "resample"

    @property
    def heuristic(self) -> bool:
        """Whether the replacement is chosen by a heuristic (deterministically)."""
        return self in (Correction.ROBUSTNESS, Correction.CONTROLLABILITY)


def history_index(history: Sequence[int], n_labels: int) -> int:
    """``idx(h) = h1·A^(k-1) + … + hk`` (oldest action most significant)."""
    idx = 0
    for a in history:
        idx = idx * n_labels + a
    return idx


def history_of(idx: int, delay: int, n_labels: int) -> list[int]:
    """The pending actions, oldest first, of history index ``idx``."""
    out = []
    for _ in range(delay):
        idx, a = divmod(idx, n_labels)
        out.append(a)
    return out[::-1]


class DelayedShields:
    """Allowed tables per delay plus cached corrective actions (full-state model).

    Args:
        artifact: A full-state artifact of the gridworld (``synthesize``), with
            both heuristic vectors.
        game: The game the experiment plays; checked against the artifact's
            round structure, so that state numbers agree (fails closed).
    """

    def __init__(self, artifact: ShieldArtifact, game: Game) -> None:
        arrays = artifact.arrays
        self.n_labels = game.n_labels
        self.n_ctrl = game.n_ctrl
        try:
            self.allowed: list[MaskArray] = [arrays[f"allowed_{k}"] for k in artifact.delays]
            self.values = {
                Correction.ROBUSTNESS: arrays["robustness"].astype(np.float64),
                Correction.CONTROLLABILITY: arrays["controllability"].astype(np.float64),
            }
            self.round_succ: list[IntArray] = [
                arrays[f"round_succ_{a}"].astype(np.int64) for a in range(self.n_labels)
            ]
        except KeyError as exc:
            raise ArtifactError(f"Shield artifact lacks array {exc}.") from None
        if tuple(artifact.meta["labels"]) != game.labels or any(
            not np.array_equal(ours, theirs)
            for ours, theirs in zip(self.round_succ, game.rounds.succ, strict=True)
        ):
            raise ArtifactError("Shield artifact does not match the gridworld game.")
        self.max_delay = artifact.max_delay
        self.artifact = artifact
        self.fallback = game.labels.index("S")
        """Applied where a knowledge state allows nothing (fail closed): stay."""
        self._cache: dict[tuple[Correction, int, int, int], int] = {}
        self._ties: dict[tuple[Correction, int], list[int]] = {}

    def masks(self, delay: int, observed: IntArray, history: IntArray) -> IntArray:
        """Allowed-action masks at knowledge states ``(observed, history index)``."""
        return self.allowed[delay][observed, history].astype(np.int64)

    def scores(self, heuristic: Correction, delay: int, observed: int, history: int) -> list[float]:
        """Mean heuristic over each action's forward set (``-inf`` if empty)."""
        succ = self.round_succ
        prefix = forward_set(succ, observed, history_of(history, delay, self.n_labels))
        value = self.values[heuristic]
        out = [-np.inf] * self.n_labels
        for a in range(self.n_labels):
            nxt = succ[a][prefix].reshape(-1)
            nxt = sorted_unique(nxt[nxt < self.n_ctrl])
            if len(nxt):
                out[a] = float(value[nxt].mean())
        return out

    def corrective(self, heuristic: Correction, delay: int, observed: int, history: int) -> int:
        """The best allowed action at a knowledge state (cached); -1 if none is allowed."""
        key = (heuristic, delay, observed, history)
        action = self._cache.get(key)
        if action is None:
            mask = int(self.allowed[delay][observed, history])
            scores = self.scores(heuristic, delay, observed, history)
            action = best_action(mask, scores)
            self._cache[key] = action
            if action >= 0:
                tied = sum(1 for a, v in enumerate(scores) if mask >> a & 1 and v == scores[action])
                self._ties.setdefault((heuristic, delay), []).append(tied)
        return action

    def tie_fraction(self, heuristic: Correction, delay: int) -> float:
        """Share of the corrected knowledge states where several allowed actions share
        the best score (the label order then decides); nan if none was corrected."""
        tied = self._ties.get((heuristic, delay), [])
        return float(np.mean(np.array(tied) > 1)) if tied else float("nan")

    @property
    def cached(self) -> int:
        """Knowledge states whose corrective action has been computed."""
        return len(self._cache)
