"""Factored traffic games: an ego part times an other-road-user part.

In the traffic games the ego's moves change only the ego's part of the state and
the other road user's moves change only its part, independently of the ego. The
state is a pair ``(e, o)``; both parts have an extra absorbing *passed* state
(index ``n_ego`` and ``n_other``) for "this road user has left the conflict".
Unsafe is a matrix over the non-passed pairs, the same on both kinds of state.

:meth:`FactoredGame.product` builds the flat :class:`~sumoshield.games.game.Game`,
either with one sink per part (the form the ego-exact solver reasons about) or
with the reference's single joint sink (any road user passing ends the game).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sumoshield.games.game import BoolArray, Csr, Game, IntArray


@dataclass(frozen=True, slots=True, eq=False)
class FactoredGame:
    """An ego part and an other part, composed synchronously.

    Attributes:
        name: Short name.
        labels: The ego's move labels.
        ego: Per label, the ego part's moves; targets in ``[0, n_ego]``, where
            ``n_ego`` is the ego's passed state. A move may have several outcomes.
        other: The other road user's moves; targets in ``[0, n_other]``.
        unsafe: ``(n_ego, n_other)``; the passed states are always safe.
        initial: Initial ``(e, o)``.
    """

    name: str
    labels: tuple[str, ...]
    ego: tuple[Csr, ...]
    other: Csr
    unsafe: BoolArray
    initial: tuple[int, int]

    @property
    def n_ego(self) -> int:
        return int(self.unsafe.shape[0])

    @property
    def n_other(self) -> int:
        return int(self.unsafe.shape[1])

    def ego_with_sink(self) -> tuple[Csr, ...]:
        """Ego moves over ``n_ego + 1`` states, the passed state absorbing."""
        return tuple(_with_sink(rel, self.n_ego) for rel in self.ego)

    def other_with_sink(self) -> Csr:
        return _with_sink(self.other, self.n_other)

    def unsafe_with_sinks(self) -> BoolArray:
        out = np.zeros((self.n_ego + 1, self.n_other + 1), dtype=bool)
        out[: self.n_ego, : self.n_other] = self.unsafe
        return out

    def product(self, joint_sink: bool = False) -> Game:
        """The flat game on pairs.

        With ``joint_sink=False`` the state ``(e, o)`` has index
        ``e * (n_other + 1) + o`` for both kinds. With ``joint_sink=True`` pairs
        of non-passed parts have index ``e * n_other + o`` and one more index,
        the last, is the sink that any passing leads to.
        """
        if joint_sink:
            return self._product_joint()
        n_e, n_o = self.n_ego + 1, self.n_other + 1
        ego_parts = self.ego_with_sink()
        other = self.other_with_sink()
        o_all = np.arange(n_o, dtype=np.int64)
        ego_rels = []
        for rel in ego_parts:
            e_src = np.repeat(np.arange(n_e, dtype=np.int64), rel.degree)
            src = (e_src[:, None] * n_o + o_all[None, :]).reshape(-1)
            dst = (rel.indices[:, None] * n_o + o_all[None, :]).reshape(-1)
            ego_rels.append(Csr.from_pairs(n_e * n_o, src, dst))
        o_src = np.repeat(o_all, other.degree)
        e_all = np.arange(n_e, dtype=np.int64)
        src = (e_all[:, None] * n_o + o_src[None, :]).reshape(-1)
        dst = (e_all[:, None] * n_o + other.indices[None, :]).reshape(-1)
        env = Csr.from_pairs(n_e * n_o, src, dst)
        unsafe = self.unsafe_with_sinks().reshape(-1)
        init = self.initial[0] * n_o + self.initial[1]
        return Game(self.name, self.labels, tuple(ego_rels), env, unsafe, unsafe.copy(), init)

    def _product_joint(self) -> Game:
        n_e, n_o = self.n_ego, self.n_other
        sink = n_e * n_o
        o_all = np.arange(n_o, dtype=np.int64)
        e_all = np.arange(n_e, dtype=np.int64)

        def compose(src: IntArray, dst: IntArray) -> Csr:
            """Edges from ``(rows, cols)`` index grids, the sink's loop appended."""
            src = np.concatenate([src.reshape(-1), [sink]])
            dst = np.concatenate([dst.reshape(-1), [sink]])
            return Csr.from_pairs(sink + 1, src, dst)

        # Each part's move is decided by its own edge, so passing (to the sink) is
        # decided per edge and the pairs' indices are one broadcast over the other part.
        ego_rels = []
        for rel in self.ego:
            e_src = np.repeat(e_all, rel.degree)
            e_dst = rel.indices
            src = e_src[:, None] * n_o + o_all[None, :]
            dst = np.where((e_dst >= n_e)[:, None], sink, e_dst[:, None] * n_o + o_all[None, :])
            ego_rels.append(compose(src, dst))
        o_src = np.repeat(o_all, self.other.degree)
        o_dst = self.other.indices
        src = e_all[:, None] * n_o + o_src[None, :]
        dst = np.where((o_dst >= n_o)[None, :], sink, e_all[:, None] * n_o + o_dst[None, :])
        env = compose(src, dst)
        unsafe = np.concatenate([self.unsafe.reshape(-1), [False]])
        init = self.initial[0] * n_o + self.initial[1]
        return Game(self.name, self.labels, tuple(ego_rels), env, unsafe, unsafe.copy(), init)


def _with_sink(rel: Csr, n: int) -> Csr:
    """Append the absorbing passed state ``n`` to a part's relation."""
    indptr = np.concatenate([rel.indptr, [rel.indptr[-1] + 1]])
    indices = np.concatenate([rel.indices, [n]])
    return Csr(indptr, indices)
