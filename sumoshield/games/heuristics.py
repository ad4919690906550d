"""State properties for choosing corrective actions, and forward sets.

* Robustness ``phi_r(s)``: the length of the shortest path, in half-moves and
  ignoring who owns a state, from ``s`` to ``L0`` (the states from which the
  environment can force an unsafe state). States that cannot reach ``L0`` get
  the largest finite distance plus one ("maximally robust"), so that means over
  forward sets stay finite.
* Controllability ``phi_c(s)``: the largest delay ``d <= d_max`` for which some
  knowledge state ``(s, h)`` is winning; ``-1`` if ``s`` is not winning at all.

Under delay the current state is unknown; the shield scores an action by the
*mean* of the property over the forward set (the states reachable from the last
observed state through the pending actions and then that action, under every
environment move) and picks the best, ties broken by label order.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from sumoshield.games.factored import FactoredGame
from sumoshield.games.game import BoolArray, Csr, Game, IntArray
from sumoshield.games.solve import DelayedStrategy, gather_rows, sorted_unique

Int32Array = NDArray[np.int32]

DENSE_FRONTIER = 4
"""The factored robustness search steps over all pairs at once when its frontier holds
more than one pair in this many (a dense step costs a pass over all pairs per successor
column of the parts, a sparse one about that per predecessor of the frontier)."""


def losing_region(game: Game, winning0: BoolArray) -> tuple[BoolArray, BoolArray]:
    """``L0`` on controller and environment states, given the delay-0 winning set.

    Safety games are determined: a controller state is in ``L0`` iff it is not
    winning, and an environment state iff it is unsafe or has a losing successor.
    """
    lose_ctrl = ~winning0
    env_rows = np.repeat(np.arange(game.n_env, dtype=np.int64), game.env.degree)
    bad = np.zeros(game.n_env, dtype=bool)
    bad[env_rows[lose_ctrl[game.env.indices]]] = True  # some successor loses
    return lose_ctrl, game.unsafe_env | bad


def robustness(game: Game, winning0: BoolArray) -> tuple[Int32Array, Int32Array]:
    """``phi_r`` on controller and environment states (multi-source backward BFS)."""
    lose_c, lose_e = losing_region(game, winning0)
    n_c = game.n_ctrl
    # One graph over both kinds: controller i is node i, environment t is n_c + t.
    n = n_c + game.n_env
    pred = game.predecessors
    dist = np.full(n, -1, dtype=np.int32)
    frontier = np.flatnonzero(np.concatenate([lose_c, lose_e]))
    dist[frontier] = 0
    level = 0
    while len(frontier):
        level += 1
        nxt = gather_rows(pred, frontier)
        nxt = sorted_unique(nxt[dist[nxt] < 0])
        dist[nxt] = level
        frontier = nxt
    dist[dist < 0] = level  # cannot reach L0: one more than the largest distance
    return dist[:n_c], dist[n_c:]


def robustness_factored(
    game: FactoredGame, winning0: BoolArray, dense_frontier: int = DENSE_FRONTIER
) -> tuple[Int32Array, Int32Array]:
    """``phi_r`` of the per-part-sink product of a factored game, without building it.

    Same result as :func:`robustness` on ``game.product()`` (``winning0`` over
    its controller states), but the backward search steps through the parts'
    own predecessor lists, so the product's edges are never stored. A level whose
    frontier holds more than one pair in ``dense_frontier`` is stepped over all pairs
    at once instead (0: never).
    """
    n_o = game.n_other + 1
    ego = game.ego_with_sink()
    other = game.other_with_sink()
    unsafe = game.unsafe_with_sinks().reshape(-1)
    lose_c = ~winning0
    n_e = len(lose_c) // n_o
    # The parts' successors as rows, padding pointing at an extra column/row (no state).
    o_pad = other.padded(fill=-1)
    o_cols = np.ascontiguousarray(np.where(o_pad >= 0, o_pad, n_o).T)
    e_rows: list[IntArray] = []
    for rel in ego:
        e_pad = rel.padded(fill=-1)
        e_rows.extend(np.ascontiguousarray(np.where(e_pad >= 0, e_pad, n_e).T))
    # Environment (e', o) loses if unsafe or some move of the other reaches a loss.
    lose_mat = np.hstack([lose_c.reshape(n_e, n_o), np.zeros((n_e, 1), dtype=bool)])
    lose_e = unsafe.copy()
    for col in o_cols:
        lose_e |= np.take(lose_mat, col, axis=1).reshape(-1)
    ego_src = np.concatenate([np.repeat(np.arange(r.n, dtype=np.int64), r.degree) for r in ego])
    ego_dst = np.concatenate([r.indices for r in ego])
    pre_ego = Csr.grouped(ego[0].n, ego_dst, ego_src)
    pre_other = other.transpose(n_o)
    n = len(lose_c)
    dist_c = np.full(n, -1, dtype=np.int32)
    dist_e = np.full(n, -1, dtype=np.int32)
    front_c, front_e = np.flatnonzero(lose_c), np.flatnonzero(lose_e)
    dist_c[front_c] = 0
    dist_e[front_e] = 0
    level = 0
    while len(front_c) or len(front_e):
        level += 1
        if (len(front_c) + len(front_e)) * dense_frontier > n:
            # A large frontier: one pass over all pairs beats sorting its predecessors.
            flag_c = np.zeros((n_e, n_o + 1), dtype=bool)
            flag_c.reshape(-1)[(front_c // n_o) * (n_o + 1) + front_c % n_o] = True
            hit_e = np.zeros((n_e, n_o), dtype=bool)
            for col in o_cols:
                hit_e |= np.take(flag_c, col, axis=1)
            flag_e = np.zeros(n + n_o, dtype=bool)  # one more row: padding
            flag_e[front_e] = True
            flag_e_mat = flag_e.reshape(n_e + 1, n_o)
            hit_c = np.zeros((n_e, n_o), dtype=bool)
            for row in e_rows:
                hit_c |= np.take(flag_e_mat, row, axis=0)
            front_e = np.flatnonzero(hit_e.reshape(-1) & (dist_e < 0))
            front_c = np.flatnonzero(hit_c.reshape(-1) & (dist_c < 0))
        else:
            e, o2 = np.divmod(front_c, n_o)
            cand_e = np.repeat(e, pre_other.degree[o2]) * n_o + gather_rows(pre_other, o2)
            e2, o = np.divmod(front_e, n_o)
            cand_c = gather_rows(pre_ego, e2) * n_o + np.repeat(o, pre_ego.degree[e2])
            front_e = _unreached(cand_e, dist_e)
            front_c = _unreached(cand_c, dist_c)
        dist_e[front_e] = level
        dist_c[front_c] = level
    dist_c[dist_c < 0] = level
    dist_e[dist_e < 0] = level
    return dist_c, dist_e


def _unreached(cand: IntArray, dist: Int32Array) -> IntArray:
    """The distinct states of ``cand`` not reached yet, ascending: by sorting the
    candidates, or by marking them in a bitmap of all states when they are many."""
    if len(cand) * 8 < len(dist):
        return sorted_unique(cand[dist[cand] < 0])
    mark = np.zeros(len(dist), dtype=bool)
    mark[cand] = True
    mark &= dist < 0
    return np.flatnonzero(mark)


def robustness_joint(game: FactoredGame, winning0: BoolArray) -> tuple[Int32Array, Int32Array]:
    """``phi_r`` of ``game.product(joint_sink=True)`` through :func:`robustness_factored`,
    without the product's predecessor lists (a sort of all its edges).

    The two products agree on the pairs where neither road user has passed. A state
    with a passed part, like the joint sink, is safe for ever: it is winning and no
    path to ``L0`` goes through it. So the distances agree on those pairs, and the
    passed states get the value of "cannot reach ``L0``" in both.

    Args:
        game: The factored game.
        winning0: Over the joint product's controller states (index ``e * n_other +
            o``, the sink last), as the delay-0 winning set: the sink winning.
    """
    n_e, n_o = game.n_ego, game.n_other
    if not winning0[-1]:
        raise ValueError("the joint sink is in every delay-0 winning set")
    win = np.ones((n_e + 1, n_o + 1), dtype=bool)
    win[:n_e, :n_o] = winning0[:-1].reshape(n_e, n_o)

    def joint(dist: Int32Array) -> Int32Array:
        pairs = dist.reshape(n_e + 1, n_o + 1)
        return np.concatenate([pairs[:n_e, :n_o].reshape(-1), pairs[n_e, n_o:]])

    dist_c, dist_e = robustness_factored(game, win.reshape(-1))
    return joint(dist_c), joint(dist_e)


def controllability(strategies: Sequence[DelayedStrategy], d_max: int = 3) -> Int32Array:
    """``phi_c`` per controller state from the strategies of delays ``0 … d_max``."""
    n = strategies[0].allowed.shape[0]
    out = np.full(n, -1, dtype=np.int32)
    for strat in strategies[: d_max + 1]:
        flat = strat.allowed.reshape(n, -1)
        out[(flat != 0).any(axis=1)] = strat.delay
    return out


def forward_set(round_succ: Sequence[IntArray], state: int, actions: Sequence[int]) -> IntArray:
    """Controller states reachable from ``state`` by the rounds of ``actions``.

    ``round_succ`` are the padded round matrices of
    :class:`~sumoshield.games.game.Rounds` (padding index ``n_ctrl``).
    """
    current = np.array([state], dtype=np.int64)
    for a in actions:
        current = forward_from(round_succ, current, a)
    return current


def forward_from(round_succ: Sequence[IntArray], states: IntArray, action: int) -> IntArray:
    """Controller states one round of ``action`` after any of ``states``."""
    n = round_succ[0].shape[0]
    nxt = round_succ[action][states].reshape(-1)
    return sorted_unique(nxt[nxt < n])


def best_action(allowed: int, scores: Sequence[float]) -> int:
    """The allowed action of highest score; ties go to the lowest label index."""
    best, best_score = -1, -np.inf
    for a, score in enumerate(scores):
        if allowed >> a & 1 and score > best_score:
            best, best_score = a, score
    return best
