"""Exact, maximally permissive winning regions of delayed safety games.

Two information models (:class:`InfoModel`):

**Full state** (the paper's). The shield sees the controller state ``s`` from
``k`` rounds ago and the ``k`` ego actions ``h = (h1 … hk)`` taken since. The
knowledge state ``(s, h)`` moves under a new action ``a`` to ``(s', h2 … hk a)``
for every controller state ``s'`` that the round ``h1`` can lead to from ``s``.
``Wk`` is the greatest set of knowledge states in which ``s`` and every outcome
of ``h1`` are safe and some ``a`` keeps every successor in ``Wk``.

Histories are numbered with ``h1`` as the most significant base-``A`` digit,
``idx(h) = h1·A^(k-1) + … + hk``, so that both ``(b, g)`` (a history seen from
its first action) and ``(g, a)`` (the same actions shifted by one round) are
contiguous. The fixpoint keeps, per controller state and per ``g`` in
``A^(k-1)``, a bit mask over the last action: bit ``a`` of ``M[s, g]`` says
``(s, (g, a))`` is still a candidate. Then the actions still allowed at
``(s, (b, g))`` are the bitwise AND of ``M[s', g]`` over the round's successors
``s'`` — one gather per label, no loop over histories. The iteration starts from
the upper bound that delay ``k-1`` gives (a player who knows more cannot do
worse: ``(s, (b, g)) ∈ Wk`` implies ``(s', g) ∈ W(k-1)`` for every successor) and
only revisits controller states whose successors changed (semi-naive
evaluation), so the cost is one full pass plus the work the changes cause.

**Ego-exact.** The ego's own state is current; only the other road user's state
is ``k`` rounds old. For a factored game (the other's moves do not depend on the
ego) the shield's knowledge is ``(e_n, o_{n-k})``, and the set of states the other
may be in now is exactly ``R^k(o_{n-k})``, the states its moves reach in ``k``
rounds: every such path is possible, and none of the ego's actions so far could
depend on it. Extra history of the other does not help, since its moves depend
only on its current state. So the delayed game is the delay-0 game on
``(e, o_old)`` with the unsafe set inflated to
``U_k(e, o) = ∃ o' ∈ R^k(o): U(e, o')``, on controller and environment states
alike (``(e_{n+1}, o_n)`` after the ego's move has ``o_n ∈ R^k(o_{n-k})`` too). Its
cost does not grow with ``k`` beyond ``k`` sparse OR-passes for the inflation.
"""

from __future__ import annotations

import enum
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import TypeVar

import numpy as np
from numpy.typing import NDArray

from sumoshield.games.factored import FactoredGame
from sumoshield.games.game import BoolArray, Csr, Game, IntArray

SOLVER_VERSION = "1"

MaskArray = NDArray[np.unsignedinteger]
G = TypeVar("G", bound=np.generic)


class InfoModel(enum.StrEnum):
    """What the shield's observation is delayed by."""

    FULL_STATE = "full-state"
    EGO_EXACT = "ego-exact"


def mask_dtype(n_labels: int) -> np.dtype[np.unsignedinteger]:
    """The smallest unsigned integer type with one bit per label."""
    for dt in (np.uint8, np.uint16, np.uint32, np.uint64):
        if n_labels <= np.dtype(dt).itemsize * 8:
            return np.dtype(dt)
    raise ValueError(f"at most 64 labels are supported, got {n_labels}")


@dataclass(frozen=True, slots=True)
class DelayedStrategy:
    """The maximally permissive strategy for one delay.

    ``allowed[s, idx(h)]`` is the bit mask of allowed actions at knowledge state
    ``(s, h)`` (full state), or ``allowed[e, o]`` at ``(e, o_old)`` (ego-exact);
    zero means the knowledge state is not winning.
    """

    delay: int
    allowed: MaskArray
    seconds: float

    @property
    def winning(self) -> int:
        """The spec's winning count: knowledge states with a non-empty allowed set."""
        return int(np.count_nonzero(self.allowed))


def gather_rows(rel: Csr, rows: IntArray) -> IntArray:
    """All targets of the given rows of a relation, concatenated."""
    deg = rel.indptr[rows + 1] - rel.indptr[rows]  # not rel.degree: O(rows), not O(n)
    total = int(deg.sum())
    if total == 0:
        return np.zeros(0, dtype=np.int64)
    # Output position j of row r reads indices[indptr[r] + j - first position of r].
    shift = rel.indptr[rows] - (np.cumsum(deg) - deg)
    where = np.arange(total, dtype=np.int64)
    where += np.repeat(shift, deg)
    return np.asarray(np.take(rel.indices, where), dtype=np.int64)


def any_rows(x: NDArray[np.generic]) -> BoolArray:
    """``x.any(axis=1)`` of a 2-D array, column by column where rows are short (numpy's
    reduction over a short inner axis is several times slower)."""
    if x.shape[1] > 16 or x.shape[1] == 0:
        return np.asarray(x.any(axis=1))
    acc: BoolArray = np.asarray(x[:, 0] != 0)
    for j in range(1, x.shape[1]):
        np.logical_or(acc, x[:, j], out=acc)
    return acc


def sorted_unique(x: IntArray) -> IntArray:
    if len(x) == 0:
        return x
    x = np.sort(x)
    return x[np.concatenate(([True], x[1:] != x[:-1]))]


SCANS_BEFORE_PREDECESSORS = 4
"""Propagation steps that scan the successor matrices before the solver switches to the
game's predecessor lists. On the paper's games a scan takes a few milliseconds and the
lists 50-150 ms, but the robustness search of a game that is not factored builds them
anyway, so a game that keeps changing switches early (to delay 3: the pedestrian game 24
steps, the car 4)."""


class FullStateSolver:
    """Solves delays ``0, 1, 2, …`` of a game in the full-state model, in order."""

    def __init__(self, game: Game, chunk_entries: int = 1 << 24) -> None:
        self.game = game
        self.chunk_entries = chunk_entries
        self.rounds = game.rounds
        self.n = game.n_ctrl
        self.A = game.n_labels
        self.dtype = mask_dtype(self.A)
        self.bits = (np.ones(1, dtype=self.dtype) << np.arange(self.A, dtype=self.dtype)).astype(
            self.dtype
        )
        # Per label, the round's successor columns as contiguous rows, ``(width, n)``:
        # gathers with ``np.take`` over contiguous indices are several times faster
        # than fancy indexing of short rows (numpy's take copies whole rows at once).
        self.cols = [np.ascontiguousarray(s.T) for s in self.rounds.succ]
        self.safe_masks = [m.astype(self.dtype) for m in self.rounds.safe_move]
        self._dirty_calls = 0
        self.strategies: list[DelayedStrategy] = []

    def solve(self, max_delay: int) -> Iterator[DelayedStrategy]:
        """Yield the strategy of each delay up to ``max_delay`` as it is found."""
        for k in range(len(self.strategies), max_delay + 1):
            start = time.perf_counter()
            allowed = self._delay0() if k == 0 else self._delay(k)
            strategy = DelayedStrategy(k, allowed, time.perf_counter() - start)
            self.strategies.append(strategy)
            yield strategy

    # -- delay 0 ---------------------------------------------------------------

    def _delay0(self) -> MaskArray:
        r = self.rounds
        win = np.ones(self.n + 1, dtype=bool)
        win[: self.n] = ~self.game.unsafe_ctrl

        def allowed_masks(rows: IntArray | None) -> MaskArray:
            out = np.zeros(self.n if rows is None else len(rows), dtype=self.dtype)
            for a in range(self.A):
                cols = self.cols[a] if rows is None else np.take(self.cols[a], rows, axis=1)
                ok = r.safe_move[a] if rows is None else np.take(r.safe_move[a], rows)
                for col in cols:
                    ok = ok & np.take(win, col)
                out |= ok.astype(self.dtype) << self.dtype.type(a)
            return out

        dirty = np.flatnonzero(win[: self.n])
        while len(dirty):
            new = allowed_masks(dirty) != 0
            changed = dirty[~new]
            win[changed] = False
            dirty = self._dirty(changed, lambda rows: win[rows])
        return (allowed_masks(None) * win[: self.n].astype(self.dtype))[:, None]

    # -- delay k >= 1 ----------------------------------------------------------

    def _delay(self, k: int) -> MaskArray:
        A, n = self.A, self.n
        H1 = A ** (k - 1)
        # The upper bound from delay k-1 is its allowed table itself. The bound holds
        # (s, (h, a)) iff h1 is safe at s and every outcome s' of the round h1 has
        # (s', (h2 … h(k-1), a)) in W(k-1); bit a of allowed_(k-1)[s, h] says exactly
        # that, and is zero only where no action does (W(k-1) is a fixpoint, so an
        # (s, h) with such an action is in it). So the masks start as a copy of it,
        # with no gather over the successors.
        masks = np.empty((n + 1, H1), dtype=self.dtype)
        masks[n] = self.bits.sum(dtype=self.dtype)  # the dummy row allows everything
        masks[:n] = self.strategies[k - 1].allowed

        # Evaluate in chunks of rows; updating in place (Gauss-Seidel) is sound since
        # every row only ever shrinks and changed rows re-mark their predecessors.
        chunk = max(1, self.chunk_entries // (A * H1))
        # A row's allowed masks are exact from its last evaluation on: had a
        # successor changed after it, the row would have been dirty again.
        allowed = np.zeros((n, A * H1), dtype=self.dtype)
        # The first pass takes every row, in slices (no gathers of rows): a row with no
        # candidate left evaluates to nothing allowed and no change, as if skipped.
        changed = []
        for lo in range(0, n, chunk):
            part = slice(lo, min(lo + chunk, n))
            alive, acts = self._evaluate(k, masks, part)
            m = part.stop - lo
            allowed[part] = acts.reshape(m, A * H1)  # zero where not alive
            new = self._pack(alive.reshape(m, A * H1))
            changed.append(lo + np.flatnonzero(any_rows(new != masks[part])))
            masks[part] = new
        dirty = self._dirty(
            np.concatenate(changed), lambda rows: any_rows(np.take(masks, rows, axis=0))
        )
        while len(dirty):
            changed = []
            for lo in range(0, len(dirty), chunk):
                rows = dirty[lo : lo + chunk]
                alive, acts = self._evaluate(k, masks, rows)
                allowed[rows] = acts.reshape(len(rows), A * H1)  # zero where not alive
                new = self._pack(alive.reshape(len(rows), A * H1))
                changed.append(rows[any_rows(new != np.take(masks, rows, axis=0))])
                masks[rows] = new
            dirty = self._dirty(
                np.concatenate(changed), lambda rows: any_rows(np.take(masks, rows, axis=0))
            )
        return allowed

    def _evaluate(
        self, k: int, masks: MaskArray, rows: IntArray | slice
    ) -> tuple[BoolArray, MaskArray]:
        """Per ``(row, b, g)``: still winning, and the mask of actions allowed there."""
        A = self.A
        H1 = A ** (k - 1)

        def pick(a: NDArray[G], axis: int = 0) -> NDArray[G]:
            if isinstance(rows, slice):
                return a[rows] if axis == 0 else a[:, rows]
            return np.take(a, rows, axis=axis)

        m = rows.stop - rows.start if isinstance(rows, slice) else len(rows)
        acts = np.empty((m, A, H1), dtype=self.dtype)
        for b in range(A):
            cols = pick(self.cols[b], axis=1)
            acc = np.take(masks, cols[0], axis=0)
            for col in cols[1:]:
                acc &= np.take(masks, col, axis=0)
            np.multiply(acc, pick(self.safe_masks[b])[:, None], out=acts[:, b, :])
        # Still winning: some action is allowed. The candidate bit X[s, (b, g)] is
        # implied, so it is not read: on a row's first evaluation acts != 0 needs every
        # successor's (s', g) in W(k-1) (their masks started non-zero exactly there and
        # only shrink), which is the bound's condition on (s, (b, g)); on a later one
        # acts only shrink, and the row's masks are its last non-zero acts.
        return acts != 0, acts

    # -- helpers ---------------------------------------------------------------

    def _pack(self, x: BoolArray) -> MaskArray:
        """Booleans over ``idx(h)`` to masks over the last action: (m, A^k) -> (m, A^(k-1))."""
        m = x.shape[0]
        y = x.reshape(m, -1, self.A).view(np.uint8)
        out = y[:, :, 0].astype(self.dtype)
        for a in range(1, self.A):
            out |= y[:, :, a].astype(self.dtype) << self.dtype.type(a)
        return out

    def _dirty(self, changed: IntArray, alive: Callable[[IntArray], BoolArray]) -> IntArray:
        """Rows with a round into a changed row that can still change."""
        if len(changed) == 0:
            return changed
        self._dirty_calls += 1
        if self._dirty_calls <= SCANS_BEFORE_PREDECESSORS:
            # Few iterations are the rule (the bound from delay k-1 is tight), and
            # one scan of the successor matrix is cheaper than building predecessors.
            flag = np.zeros(self.n + 1, dtype=bool)
            flag[changed] = True
            hit = np.zeros(self.n, dtype=bool)
            for cols in self.cols:
                for col in cols:
                    hit |= np.take(flag, col)
            rows = np.flatnonzero(hit)
        else:
            # Two half-moves back: the environment states leading to a changed row,
            # then the controller states with a move to one of them (the game's
            # predecessor lists, which robustness reuses).
            pred = self.game.predecessors
            env = sorted_unique(gather_rows(pred, changed))
            rows = sorted_unique(gather_rows(pred, env))
        return rows[alive(rows)]


def solve_full_state(game: Game, max_delay: int) -> list[DelayedStrategy]:
    """Strategies for delays ``0 … max_delay`` in the full-state model."""
    return list(FullStateSolver(game).solve(max_delay))


# -- ego-exact ---------------------------------------------------------------------


def inflate_unsafe(game: FactoredGame, delay: int) -> BoolArray:
    """``U_k(e, o) = ∃ o' ∈ R^k(o): U(e, o')`` over the parts with their passed states."""
    unsafe = game.unsafe_with_sinks()
    cols = _other_columns(game, unsafe.shape[1])
    for _ in range(delay):
        unsafe = _inflate_once(unsafe, cols)
    return unsafe


def _other_columns(game: FactoredGame, n_o: int) -> IntArray:
    """The other's successors as rows ``(width, n_o)``, padding pointing at column ``n_o``."""
    other = game.other_with_sink().padded(fill=-1)
    return np.ascontiguousarray(np.where(other >= 0, other, n_o).T)


def _inflate_once(unsafe: BoolArray, cols: IntArray) -> BoolArray:
    """``U'(e, o) = ∃ o' ∈ R(o): U(e, o')``; column ``n_o`` (padding) is never unsafe."""
    ext = np.hstack([unsafe, np.zeros((unsafe.shape[0], 1), dtype=bool)])
    out: BoolArray = np.take(ext, cols[0], axis=1)
    for col in cols[1:]:
        out |= np.take(ext, col, axis=1)
    return out


def _factored_delay0(game: FactoredGame, unsafe: BoolArray) -> MaskArray:
    """Delay-0 allowed masks on ``(e, o)`` of a factored game with the given unsafe set.

    One full pass from ``win = ~unsafe``, then a worklist: a controller state that
    leaves the winning set re-checks only the environment states with a move of the
    other into it, and an environment state that loses re-checks only the controller
    states with an ego move into it. A state leaves only when it fails against a
    superset of the final winning set, and every state whose successors changed is
    checked again, so this ends at the same greatest fixpoint as full sweeps.
    """
    n_e, n_o = unsafe.shape
    dtype = mask_dtype(len(game.labels))
    o_cols = _other_columns(game, n_o)  # column n_o: padding, always winning
    # Per label, the ego's successors as rows (width, n_e), padding pointing at row n_e
    # (always winning), and the states where the move is legal.
    ego = game.ego_with_sink()
    e_rows, legal = [], []
    for rel in ego:
        succ = rel.padded(fill=-1)
        e_rows.append(np.ascontiguousarray(np.where(succ >= 0, succ, n_e).T))
        legal.append(np.asarray((succ >= 0).any(axis=1)))
    pre_other = game.other_with_sink().transpose(n_o)
    ego_src = np.concatenate([np.repeat(np.arange(r.n, dtype=np.int64), r.degree) for r in ego])
    pre_ego = Csr.grouped(n_e, np.concatenate([r.indices for r in ego]), ego_src)
    safe = ~unsafe

    win = np.ones((n_e, n_o + 1), dtype=bool)  # controller states; column n_o: padding
    win[:, :n_o] = safe
    env = np.ones((n_e + 1, n_o), dtype=bool)  # environment states; row n_e: padding
    # Environment state (e', o): safe, and every move of the other stays winning.
    env[:n_e] = safe
    for col in o_cols:
        env[:n_e] &= np.take(win, col, axis=1)
    masks = np.zeros((n_e, n_o), dtype=dtype)
    for a, rows in enumerate(e_rows):
        ok = np.take(env, rows[0], axis=0)
        for row in rows[1:]:
            ok &= np.take(env, row, axis=0)
        ok &= legal[a][:, None]
        masks |= ok.astype(dtype) << dtype.type(a)
    masks *= safe.astype(dtype)
    lost = np.flatnonzero((safe & (masks == 0)).reshape(-1))

    win_flat, env_flat, masks_flat, safe_flat = (
        win.reshape(-1),
        env.reshape(-1),
        masks.reshape(-1),
        safe.reshape(-1),
    )
    while len(lost):
        e, o = np.divmod(lost, n_o)
        win_flat[e * (n_o + 1) + o] = False
        # Environment states with a move of the other into a lost state.
        deg = pre_other.indptr[o + 1] - pre_other.indptr[o]
        cand = sorted_unique(np.repeat(e, deg) * n_o + gather_rows(pre_other, o))
        cand = cand[env_flat[cand]]
        ce, co = np.divmod(cand, n_o)
        ok = safe_flat[cand]
        for col in o_cols:
            ok &= win_flat[ce * (n_o + 1) + col[co]]
        lost_env = cand[~ok]
        env_flat[lost_env] = False
        # Controller states with an ego move into a lost environment state.
        e2, o2 = np.divmod(lost_env, n_o)
        deg = pre_ego.indptr[e2 + 1] - pre_ego.indptr[e2]
        cand = sorted_unique(gather_rows(pre_ego, e2) * n_o + np.repeat(o2, deg))
        ce, co = np.divmod(cand, n_o)
        still = win_flat[ce * (n_o + 1) + co]
        cand, ce, co = cand[still], ce[still], co[still]
        new = np.zeros(len(cand), dtype=dtype)
        for a, rows in enumerate(e_rows):
            ok = legal[a][ce]
            for row in rows:
                ok &= env_flat[row[ce] * n_o + co]
            new |= ok.astype(dtype) << dtype.type(a)
        masks_flat[cand] = new
        lost = cand[new == 0]
    return masks


def solve_ego_exact(game: FactoredGame, max_delay: int) -> list[DelayedStrategy]:
    """Strategies for delays ``0 … max_delay`` in the ego-exact model.

    ``allowed[e, o]`` is indexed by the parts with their passed states
    (``(n_ego + 1, n_other + 1)``), ``o`` being the other's delayed state.
    """
    out = []
    unsafe = game.unsafe_with_sinks()
    cols = _other_columns(game, unsafe.shape[1])
    for k in range(max_delay + 1):
        start = time.perf_counter()
        if k:
            unsafe = _inflate_once(unsafe, cols)  # U_k from U_(k-1): one pass a delay
        allowed = _factored_delay0(game, unsafe)
        out.append(DelayedStrategy(k, allowed, time.perf_counter() - start))
    return out
