"""The stochastic robot and kid of the paper's treasure experiment, as lookup tables.

Both agents pick among their legal moves with a weight that grows as a distance
shrinks (``paper-games.md``, "The Table 2 experiment"). The exact weights follow
the paper's reference implementation (``chaseGame.cpp`` in its repository, read
for this reproduction; the numbers of ``exp3.txt`` come from it):

* **Robot.** ``d`` = the number of *robot moves* from the cell a move ends on to
  the treasure (a BFS over the robot's move graph on the free cells, the kid
  ignored). Weight ``1 / max(1, d)**3``. The ``max(1, ·)`` is the reference's:
  landing on the treasure weighs the same as ending one move away from it, which
  is what keeps the scores as low as the paper's (the robot dithers near the
  treasure). :attr:`RobotPolicy.strict` weighs ``1 / (1 + d)**3`` instead, which
  strictly prefers the treasure itself; it is offered for the analysis only.
* **Kid.** ``e`` = the squared Euclidean distance between the robot's *true* cell
  and the cell a kid move ends on. Weight ``1 / max(1, e)``.

Everything is precomputed per game state, so drawing a move for many plays at
once is a few gathers and one ``argmax`` (:func:`draw`).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sumoshield.games.game import IntArray
from sumoshield.games.paper import Gridworld, Layout

FloatArray = NDArray[np.float64]

ROBOT_DISTANCE_EXPONENT = 3
"""The reference robot weighs a move by ``1 / d**3`` (``chaseGame.cpp``)."""

_STEP = {"U": (0, 1), "D": (0, -1), "L": (-1, 0), "R": (1, 0), "S": (0, 0)}


def free_cells(layout: Layout) -> IntArray:
    """The layout's free cells as ``(x, y)`` rows, ``x`` major (the treasure's support)."""
    cells = [
        (x, y) for x in range(layout.width) for y in range(layout.height) if layout.free((x, y))
    ]
    return np.array(cells, dtype=np.int64).reshape(-1, 2)


def cell_index(layout: Layout, cells: IntArray) -> IntArray:
    """``(width, height)`` table from a cell to its row in ``cells``; -1 on obstacles."""
    table = np.full((layout.width, layout.height), -1, dtype=np.int64)
    table[cells[:, 0], cells[:, 1]] = np.arange(len(cells), dtype=np.int64)
    return table


def move_distances(layout: Layout) -> IntArray:
    """Robot moves needed between free cells: ``D[p, q]`` from cell ``p`` to ``q``.

    A robot move may be used if every cell it passes and ends on is free; the kid
    is ignored. Unreachable pairs get ``width * height`` (more than any path).
    """
    cells = free_cells(layout)
    index = cell_index(layout, cells)
    n = len(cells)
    adj: list[set[int]] = [set() for _ in range(n)]
    for p, (x0, y0) in enumerate(cells.tolist()):
        for move in layout.robot_moves:
            x, y, ok = x0, y0, True
            for ch in move:
                dx, dy = _STEP[ch]
                x, y = x + dx, y + dy
                if not layout.free((x, y)):
                    ok = False
                    break
            if ok:
                adj[p].add(int(index[x, y]))
    out = np.full((n, n), layout.width * layout.height, dtype=np.int64)
    for p in range(n):
        out[p, p] = 0
        queue = deque([p])
        while queue:
            q = queue.popleft()
            for r in adj[q]:
                if out[p, r] > out[p, q] + 1:
                    out[p, r] = out[p, q] + 1
                    queue.append(r)
    return out


@dataclass(frozen=True, slots=True, eq=False)
class RobotPolicy:
    """The treasure-seeking robot.

    Attributes:
        end_cell: ``(n_ctrl, A)``: the free-cell index the robot ends on after
            label ``a`` at controller state ``s``; -1 where the move is illegal.
        after: ``(n_ctrl, A)``: the environment state move ``a`` leads to; -1 if illegal.
        weight: ``(n_cells + 1, n_cells)``: the weight of ending on cell ``p``
            when the treasure is on cell ``c`` is ``weight[p, c]``; the extra row
            ``-1`` (illegal moves) is zero.
        strict: Whether the weights are ``1 / (1 + d)**3`` (else the reference's
            ``1 / max(1, d)**3``).
    """

    end_cell: IntArray
    after: IntArray
    weight: FloatArray
    strict: bool

    @staticmethod
    def of(world: Gridworld, strict: bool = False) -> RobotPolicy:
        game, layout = world.game, world.layout
        cells = free_cells(layout)
        index = cell_index(layout, cells)
        after = np.full((game.n_ctrl, game.n_labels), -1, dtype=np.int64)
        for a, rel in enumerate(game.ego):
            legal = rel.degree > 0
            # The gridworld's ego moves are deterministic: one outcome per legal move.
            after[legal, a] = rel.indices[rel.indptr[:-1][legal]]
        robot_xy = world.env_cells[np.maximum(after, 0), :2]
        end_cell = np.where(after >= 0, index[robot_xy[..., 0], robot_xy[..., 1]], -1)
        dist = move_distances(layout).astype(np.float64)
        base = 1.0 + dist if strict else np.maximum(dist, 1.0)
        weight = np.zeros((len(cells) + 1, len(cells)), dtype=np.float64)
        weight[:-1] = base ** (-ROBOT_DISTANCE_EXPONENT)
        return RobotPolicy(end_cell, after, weight, strict)

    def weights(self, state: IntArray, treasure: IntArray) -> FloatArray:
        """``(P, A)`` move weights at controller states ``state``, treasures on ``treasure``."""
        return self.weight[self.end_cell[state], treasure[:, None]]


@dataclass(frozen=True, slots=True, eq=False)
class KidPolicy:
    """The kid chasing the robot's true cell.

    Attributes:
        succ: ``(n_env, width)``: controller states the kid's moves lead to, padded
            by repeating the row's last successor (padding has zero probability).
        cum: ``(n_env, width)``: cumulative move probabilities per row (last = 1).
    """

    succ: IntArray
    cum: FloatArray

    @staticmethod
    def of(world: Gridworld) -> KidPolicy:
        game = world.game
        pad = game.env.padded(fill=-1)
        valid = pad >= 0
        succ = np.where(valid, pad, 0)
        robot = world.env_cells[:, None, :2]
        kid = world.ctrl_cells[succ, 2:]
        sq = ((robot - kid) ** 2).sum(axis=2).astype(np.float64)
        w = np.where(valid, 1.0 / np.maximum(sq, 1.0), 0.0)
        cum = np.cumsum(w, axis=1)
        cum /= cum[:, -1:]
        last = succ[np.arange(len(succ)), valid.sum(axis=1) - 1]
        succ = np.where(valid, succ, last[:, None])
        return KidPolicy(succ, cum)

    def move(self, env_state: IntArray, u: FloatArray) -> IntArray:
        """The kid's answers at ``env_state`` for uniform draws ``u`` in [0, 1)."""
        cum = self.cum[env_state]
        j = (cum <= u[:, None]).sum(axis=1)
        j = np.minimum(j, cum.shape[1] - 1)
        out: IntArray = self.succ[env_state, j]
        return out


def draw(weights: FloatArray, u: FloatArray) -> IntArray:
    """One index per row of ``weights`` (``(P, A)``, rows with a positive sum), with
    probability proportional to the weight, from uniform draws ``u`` in [0, 1)."""
    cum = np.cumsum(weights, axis=1)
    target = u * cum[:, -1]
    idx = (cum <= target[:, None]).sum(axis=1)
    # Float round-off could point past the last positive weight: clamp onto it.
    last = weights.shape[1] - 1 - np.argmax(weights[:, ::-1] > 0, axis=1)
    out: IntArray = np.minimum(idx, last).astype(np.int64)
    return out
