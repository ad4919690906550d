"""A finite turn-based safety game, stored as flat numpy arrays.

Controller states (the ego is to move) alternate with environment states (the
other party is to move). An ego move carries a label and may have several
possible outcomes, which the environment resolves; an environment move is
unlabelled. A set of states of either kind is unsafe.

Adjacency is kept in CSR form (:class:`Csr`): ``indptr`` of length ``n + 1`` and
``indices``, so that the successors of state ``i`` are
``indices[indptr[i]:indptr[i + 1]]``.

The solver works on *rounds* (:class:`Rounds`): an ego move with label ``a`` and
the environment's answer, from controller state to controller state. For each
label it keeps a padded successor matrix whose padding points at a dummy index
``n_ctrl``, so that "every successor is winning" is one gather and one ``all``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]


@dataclass(frozen=True, slots=True)
class Csr:
    """A sparse relation from ``n`` source states to target indices."""

    indptr: IntArray
    indices: IntArray

    @property
    def n(self) -> int:
        return len(self.indptr) - 1

    @property
    def degree(self) -> IntArray:
        return np.diff(self.indptr)

    def row(self, i: int) -> IntArray:
        return self.indices[self.indptr[i] : self.indptr[i + 1]]

    @staticmethod
    def from_pairs(n: int, sources: IntArray, targets: IntArray) -> Csr:
        """Build from edge lists; duplicate edges are merged, rows are sorted."""
        sources = np.asarray(sources, dtype=np.int64)
        targets = np.asarray(targets, dtype=np.int64)
        if len(sources):
            width = int(targets.max()) + 1
            key = np.sort(sources * width + targets, kind="stable")  # fast on sorted runs
            key = key[np.concatenate(([True], key[1:] != key[:-1]))]
            sources, targets = key // width, key % width
        counts = np.bincount(sources, minlength=n)
        indptr = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(counts, out=indptr[1:])
        return Csr(indptr, targets.astype(np.int64))

    @staticmethod
    def grouped(n: int, sources: IntArray, targets: IntArray) -> Csr:
        """Like :meth:`from_pairs` but keeps duplicates and row order (a stable sort)."""
        order = np.argsort(sources, kind="stable")
        counts = np.bincount(sources, minlength=n)
        indptr = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(counts, out=indptr[1:])
        return Csr(indptr, np.asarray(targets, dtype=np.int64)[order])

    @staticmethod
    def from_padded(targets: IntArray) -> Csr:
        """Build from a ``(n, width)`` matrix where ``-1`` marks no edge."""
        n = targets.shape[0]
        rows = np.repeat(np.arange(n, dtype=np.int64), targets.shape[1])
        flat = targets.reshape(-1)
        keep = flat >= 0
        return Csr.from_pairs(n, rows[keep], flat[keep])

    def padded(self, fill: int) -> IntArray:
        """The relation as a ``(n, max degree)`` matrix, short rows filled."""
        deg = self.degree
        width = max(int(deg.max()) if self.n else 0, 1)
        out = np.full((self.n, width), fill, dtype=np.int64)
        # Entry j of row i goes to flat position i * width + (j - indptr[i]).
        shift = np.arange(self.n, dtype=np.int64) * width - self.indptr[:-1]
        flat = np.arange(len(self.indices), dtype=np.int64) + np.repeat(shift, deg)
        out.reshape(-1)[flat] = self.indices
        return out

    def transpose(self, n_targets: int) -> Csr:
        rows = np.repeat(np.arange(self.n, dtype=np.int64), self.degree)
        return Csr.from_pairs(n_targets, self.indices, rows)


@dataclass(frozen=True, slots=True)
class GameSize:
    """How large a game is, known from its parameters before anything is built.

    Synthesis checks its memory budget against these counts first, so that a
    request too large for the machine is refused before it allocates anything.

    Attributes:
        labels: Number of ego move labels.
        n_ctrl: Controller states of the flat game (an upper bound where the
            builder prunes unreachable states).
        n_env: Environment states of the flat game (likewise).
        parts: ``(n_ego, n_other)`` of a factored game, without the passed states;
            None for a game that is not factored.
    """

    labels: int
    n_ctrl: int
    n_env: int
    parts: tuple[int, int] | None = None

    @staticmethod
    def factored(labels: int, n_ego: int, n_other: int) -> GameSize:
        """A factored game: the product has a passed state per part."""
        pairs = (n_ego + 1) * (n_other + 1)
        return GameSize(labels, pairs, pairs, (n_ego, n_other))

    @property
    def pairs(self) -> int:
        """``(n_ego + 1) * (n_other + 1)``: the ego-exact model's knowledge states."""
        if self.parts is None:
            raise ValueError("only a factored game has ego-exact knowledge states")
        return (self.parts[0] + 1) * (self.parts[1] + 1)


@dataclass(frozen=True, eq=False)
class Game:
    """A turn-based safety game.

    Attributes:
        name: Short name used in artifacts and messages.
        labels: The ego's move labels; label ``a`` is ``labels[a]``.
        ego: One relation per label, from controller states to the environment
            states it may lead to. An empty row means the move is illegal there.
        env: From environment states to controller states.
        unsafe_ctrl: Unsafe controller states.
        unsafe_env: Unsafe environment states.
        initial: The initial controller state.
    """

    name: str
    labels: tuple[str, ...]
    ego: tuple[Csr, ...]
    env: Csr
    unsafe_ctrl: BoolArray
    unsafe_env: BoolArray
    initial: int

    def __post_init__(self) -> None:
        if len(self.ego) != len(self.labels):
            raise ValueError("one ego relation per label")
        if any(rel.n != self.n_ctrl for rel in self.ego):
            raise ValueError("every ego relation must cover all controller states")
        if self.env.n != self.n_env:
            raise ValueError("the environment relation must cover all environment states")
        if np.any(self.env.degree == 0):
            raise ValueError("every environment state needs a successor")

    @property
    def n_ctrl(self) -> int:
        return len(self.unsafe_ctrl)

    @property
    def n_env(self) -> int:
        return len(self.unsafe_env)

    @property
    def n_states(self) -> int:
        return self.n_ctrl + self.n_env

    @property
    def n_unsafe(self) -> int:
        return int(self.unsafe_ctrl.sum() + self.unsafe_env.sum())

    @property
    def n_labels(self) -> int:
        return len(self.labels)

    @cached_property
    def rounds(self) -> Rounds:
        return Rounds.of(self)

    @cached_property
    def predecessors(self) -> Csr:
        """The predecessors of every state over single moves, on one index: controller
        state ``i`` is ``i``, environment state ``t`` is ``n_ctrl + t`` (built once, for
        the solver's change propagation and the robustness search)."""
        n_c = self.n_ctrl
        src = [np.repeat(np.arange(n_c, dtype=np.int64), rel.degree) for rel in self.ego]
        dst = [rel.indices + n_c for rel in self.ego]
        src.append(np.repeat(np.arange(self.n_env, dtype=np.int64), self.env.degree) + n_c)
        dst.append(self.env.indices)
        return Csr.grouped(n_c + self.n_env, np.concatenate(dst), np.concatenate(src))


@dataclass(frozen=True, slots=True)
class Rounds:
    """One round per label: ego move ``a``, then any environment answer.

    Attributes:
        succ: Per label, a ``(n_ctrl, width)`` matrix of successor controller
            states, padded with the dummy index ``n_ctrl``.
        safe_move: Per label, the controller states where the move is legal and
            neither the state nor any outcome of the move is unsafe.
    """

    succ: tuple[IntArray, ...]
    safe_move: tuple[BoolArray, ...]

    @staticmethod
    def of(game: Game) -> Rounds:
        succ: list[IntArray] = []
        safe: list[BoolArray] = []
        n = game.n_ctrl
        env_pad: IntArray | None = None
        for rel in game.ego:
            deg = rel.degree
            src = np.repeat(np.arange(n, dtype=np.int64), deg)
            outcome = rel.indices
            bad = np.zeros(n, dtype=bool)
            bad[src[game.unsafe_env[outcome]]] = True  # some outcome is unsafe
            safe.append((deg > 0) & ~bad & ~game.unsafe_ctrl)
            if deg.max(initial=0) <= 1:
                # Deterministic ego move: the round's successors are one environment row.
                if env_pad is None:
                    env_pad = game.env.padded(fill=n)
                rows = np.full((n, env_pad.shape[1]), n, dtype=np.int64)
                rows[src] = np.take(env_pad, outcome, axis=0)
                succ.append(rows)
                continue
            env_deg = game.env.degree[outcome]
            pair_src = np.repeat(src, env_deg)
            starts = np.repeat(game.env.indptr[outcome], env_deg)
            offs = np.arange(len(pair_src), dtype=np.int64) - np.repeat(
                np.cumsum(env_deg) - env_deg, env_deg
            )
            pair_dst = game.env.indices[starts + offs]
            succ.append(Csr.from_pairs(n, pair_src, pair_dst).padded(fill=n))
        return Rounds(tuple(succ), tuple(safe))

    def predecessors(self, label: int, n_ctrl: int) -> Csr:
        """Controller states with a round under ``label`` into each state."""
        mat = self.succ[label]
        rows = np.repeat(np.arange(mat.shape[0], dtype=np.int64), mat.shape[1])
        flat = mat.reshape(-1)
        keep = flat < n_ctrl
        return Csr.grouped(n_ctrl, flat[keep], rows[keep])
