"""Occupancy over time: how per-road-user games compose soundly.

The traffic shield faces many road users at once, each in a factored game of
its own kind against the ego (:mod:`sumoshield.games.factored`). Intersecting
the maximally permissive strategies of those games is not sound as a
composition: each game's strategy assumes the ego may do what that game needs
(slow down for one road user, hurry for another), and the intersection can run
empty. This module gives the composition that cannot (``docs/soundness.md``).

**Occupancy times.** Number the decision periods from now ``0, 1, 2, …``. For a
cell ``o`` of a road user's part, :func:`occupancy_times` gives the set of
periods in which a road user that is in ``o`` now *may* occupy its conflict zone
(some path of its moves reaches an occupying cell after exactly ``t`` moves).
Sets are Python ints used as bit sets over :data:`HORIZON` periods; the last
bit is a bucket "at period ``HORIZON - 1`` or later".

**Delay.** A road user observed ``k`` periods ago in cell ``o`` is now in one of
the cells its moves reach in ``k`` moves; its occupancy times from now are
those from ``o`` less ``k``: :func:`shift` ``(O[o], k)``.

**Commitment.** A *commitment* is an ego plan fixed from now on: a sequence of
actions that ends with the ego stopped outside every zone or past them. Its
occupancy times ``E`` (per conflict zone) are known exactly when the ego's own
state is (the ego-exact model). Against a road user with occupancy times ``O``
the plan is safe whatever the road user does iff ``E & O == 0``: the two can
only meet in a period both may occupy their zones in. For many road users the
plan is safe iff it is safe against each: the plan does not depend on what
they do, so the per-user arguments do not interfere.

**Keeping on.** A road user that may not stop (a ``keep-walking`` pedestrian
on a crossing) occupies its zone in one bounded run of periods
(:func:`passing_times`) instead of "from some period on".

**The composed shield** allows action ``a`` iff some commitment that starts with
``a`` is safe against every road user in view and every phantom. Non-emptiness
is an invariant: if the commitment ``c = (a, c')`` was safe at one step, then at
the next step ``c'`` (the rest of it) is safe, because every road user's new
observation lies in the cells its old one reaches in one move (its occupancy
times can only lose their first period) and a lost frame only ages an
observation (the same). A road user not seen yet is a phantom whose occupancy
times are *upward closed* (:func:`upward`): it may appear at any later time, so
anything it may do from a later start it may do from now on. So from a state
where a safe commitment exists, its first action is allowed, and taking any
allowed action leads to a state where a safe commitment exists again: the
allowed set is never empty while the assumptions hold.
"""

from __future__ import annotations

import bisect
import functools
import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from sumoshield.games.game import BoolArray, Csr

HORIZON = 160
"""Decision periods tracked exactly (80 s at 0.5 s); the last bit is "or later"."""

FULL = (1 << HORIZON) - 1
TAIL = 1 << (HORIZON - 1)


def occupancy_times(moves: Csr, occupying: BoolArray, horizon: int = HORIZON) -> list[int]:
    """Per cell, the periods (bit ``t``) in which a road user there now may occupy its zone.

    Args:
        moves: The part's moves; targets may include a passed state ``n`` (the
            number of cells), which is absorbing and never occupying.
        occupying: Per cell (``n`` entries), whether it occupies the zone.
        horizon: Bits; the last is the bucket "at ``horizon - 1`` or later".

    Returns:
        ``n + 1`` bit sets (the passed state's is 0).
    """
    n = len(occupying)
    succ = moves.padded(fill=-1) if moves.n else np.full((0, 1), -1, dtype=np.int64)
    valid = succ >= 0
    idx = np.where(valid, succ, n)  # column n: padding / passed, never occupying
    cur = np.concatenate([np.asarray(occupying, dtype=bool), [False]])
    rows = np.empty((horizon, n + 1), dtype=bool)

    def pre(x: BoolArray) -> BoolArray:
        out = np.zeros(n + 1, dtype=bool)
        out[:n] = (x[idx] & valid).any(axis=1)
        return out

    for t in range(horizon - 1):
        rows[t] = cur
        cur = pre(cur)
    # The bucket: some path reaches an occupying cell after horizon - 1 moves or more,
    # i.e. after horizon - 1 moves it is where occupancy is still reachable.
    ever = np.concatenate([np.asarray(occupying, dtype=bool), [False]])
    while True:
        grown = ever | pre(ever)
        if np.array_equal(grown, ever):
            break
        ever = grown
    bucket = ever
    for _ in range(horizon - 1):
        bucket = pre(bucket)
    rows[horizon - 1] = bucket
    packed = np.packbits(rows.T, axis=1, bitorder="little")
    return [int.from_bytes(row.tobytes(), "little") for row in packed]


def passing_times(
    to_enter_m: float, to_leave_m: float, v_min: float, v_max: float, period_s: float
) -> int:
    """Occupancy times of a road user that keeps moving on towards and over its zone.

    Its coordinate ``u`` (along its way) grows at a rate in ``[v_min, v_max]``;
    the zone is entered when ``u`` has grown by ``to_enter_m`` (0 or less: it may
    be in it now) and left for good when it has grown by more than ``to_leave_m``.
    Period ``t`` covers ``[t T, (t + 1) T]``: the road user may occupy the zone in
    it iff ``v_max (t + 1) T >= to_enter_m`` and ``v_min t T <= to_leave_m``.
    ``v_min = 0`` never leaves (every period from the first on).
    """
    if to_leave_m < 0:
        return 0
    step_hi = v_max * period_s
    first = 0 if to_enter_m <= 0 else max(0, math.ceil(to_enter_m / step_hi - 1 - 1e-9))
    last = math.inf if v_min <= 0 else math.floor(to_leave_m / (v_min * period_s) + 1e-9)
    if first > last:
        return 0
    if last >= HORIZON - 1:  # up to the bucket ("or later") at least
        return FULL ^ ((1 << min(first, HORIZON - 1)) - 1)
    assert isinstance(last, int)
    return ((1 << (last + 1)) - 1) ^ ((1 << first) - 1)


@dataclass(frozen=True, slots=True)
class VehicleBounds:
    """What a vehicle game assumes of a vehicle's motion (its
    :class:`~sumoshield.games.longitudinal.VehicleAxis` and moves), for
    :class:`VehicleWindows`.

    Attributes:
        accel_mps2: Largest acceleration per SUMO step.
        decel_mps2: Largest deceleration per SUMO step.
        top_mps: Top speed (every step's speed is clipped to ``[0, top]``).
        extent_m: The zone's extent: in it while ``-extent <= d <= 0``.
        drop_m: Largest drop of ``d`` per period besides driving.
        jump_m: Largest jump of ``d`` up per period.
        step_s: SUMO's step.
        steps: SUMO steps per decision period.
    """

    accel_mps2: float
    decel_mps2: float
    top_mps: float
    extent_m: float
    drop_m: float
    jump_m: float
    step_s: float
    steps: int


SPEED_GRID_MPS = 0.05
"""The coarsest speed grid of :class:`VehicleWindows`' tables. Each table's grid
divides what its speed changes by in a period (full acceleration for the first
period, full braking for the last) into whole steps of at most this: rounded to it
(up for the first period: a faster vehicle comes no later; down for the last: a
slower one brakes to a stop no farther on), a vehicle's speed a period later is
still on a row its old row reaches, so its window only loses periods (the
invariant). 0.05 m/s moves a vehicle by 2.5 cm a period at most."""


def speed_grid(change_mps: float) -> float:
    """The grid that divides a period's change of speed into steps of at most
    :data:`SPEED_GRID_MPS`."""
    if change_mps <= 0:
        return SPEED_GRID_MPS
    return change_mps / math.ceil(change_mps / SPEED_GRID_MPS - 1e-9)


@dataclass(frozen=True, eq=False)
class VehicleWindows:
    """The periods in which a vehicle at ``(d, v)`` may occupy its zone, from the
    point itself rather than its cell (:meth:`window`).

    The same motion as the game's moves, without rounding ``d`` and ``v`` out to
    their cells, which every period of a cell's occupancy times rounds out again:

    * at the start of period ``t`` the vehicle is no nearer than
      ``d - D_max(t n) - t drop`` (``D_max``: driven at full acceleration, each SUMO
      step's speed clipped to ``[0, top]``: SUMO's update, and
      :meth:`~sumoshield.games.longitudinal.VehicleAxis.travel`'s), so it may reach
      the zone within period ``t`` iff ``d <= D_max((t + 1) n) + (t + 1) drop``
      (:meth:`~sumoshield.games.longitudinal.VehicleAxis.occupying`'s
      ``d_lo <= reach + drop`` for the point);
    * it is no farther than ``d - D_min(t n) + t jump`` (``D_min``: braking as hard
      as it may; ``jump``: up, every period); once that is below ``-extent - jump``
      it has passed the zone, for good (the game's passed state), even if the bound
      rises again later (a stopped vehicle that keeps jumping up).

    Both hold for every motion within the bounds, so the window is sound wherever
    the cell's times are, and the two may be intersected. The sums are tabulated
    per speed (:data:`SPEED_GRID_MPS`; bisected per vehicle: a few microseconds).
    """

    bounds: VehicleBounds
    _up: float  # the first period's speed grid
    _down: float  # the last period's
    _near: list[list[float]]  # per row of _up, near(T) for T = 1 .. HORIZON - 1
    _braked: list[list[float]]  # per row of _down, max over s <= t of D_min(s n) - s jump

    @staticmethod
    @functools.lru_cache(maxsize=16)
    def build(b: VehicleBounds) -> VehicleWindows:
        """The tables for ``b`` (kept per bounds: a sweep worker's runs of one
        scenario share them; about 10 ms to make)."""
        period = b.steps * b.step_s
        up, down = speed_grid(b.accel_mps2 * period), speed_grid(b.decel_mps2 * period)
        steps = np.arange(1, b.steps * (HORIZON - 1) + 1)[None, :]
        periods = np.arange(1, HORIZON)
        ends = b.steps * periods - 1  # the last step of each period

        def start(grid: float) -> np.ndarray:  # the rows' speeds, the top the last
            rows = math.ceil(b.top_mps / grid - 1e-9) + 1
            speeds: np.ndarray = np.minimum(np.arange(rows) * grid, b.top_mps)
            return speeds[:, None]

        fast = np.clip(start(up) + b.accel_mps2 * b.step_s * steps, 0.0, b.top_mps)
        near = np.cumsum(fast, axis=1)[:, ends] * b.step_s + periods * b.drop_m
        slow = np.clip(start(down) - b.decel_mps2 * b.step_s * steps, 0.0, b.top_mps)
        braked = np.zeros((len(slow), HORIZON))
        braked[:, 1:] = np.cumsum(slow, axis=1)[:, ends] * b.step_s
        braked -= np.arange(HORIZON) * b.jump_m
        # Passed once is passed for good: the running maximum, which bisects.
        np.maximum.accumulate(braked, axis=1, out=braked)
        return VehicleWindows(b, up, down, near.tolist(), braked.tolist())

    def window(self, d_m: float, v_mps: float) -> int:
        """Bits: :data:`HORIZON`, the bucket last."""
        b, eps = self.bounds, 1e-6
        up = min(max(math.ceil(v_mps / self._up - 1e-9), 0), len(self._near) - 1)
        first = bisect.bisect_left(self._near[up], d_m - eps)  # the least T - 1
        window = FULL ^ ((1 << min(first, HORIZON - 1)) - 1)
        down = min(max(math.floor(v_mps / self._down + 1e-9), 0), len(self._braked) - 1)
        # The first t with d - D_min(t n) + t jump < -extent - jump: passed from then on.
        gone = bisect.bisect_right(self._braked[down], d_m + b.extent_m + b.jump_m + eps)
        if gone >= HORIZON:
            return window  # it may stop in the zone (or reach it only later)
        return window & ((1 << gone) - 1)


def shift(times: int, k: int) -> int:
    """Occupancy times ``k`` periods later in the road user's life: ``times`` less ``k``.

    The bucket bit stands for every period from ``HORIZON - 1`` on; shifted, it
    covers ``HORIZON - 1 - k`` onwards.
    """
    if k <= 0:
        return times
    out = times >> k
    if times & TAIL:
        out |= FULL ^ ((1 << max(HORIZON - 1 - k, 0)) - 1)
    return out


def upward(times: int) -> int:
    """Every period from the first of ``times`` on (a road user that may start later)."""
    if times == 0:
        return 0
    low = times & -times
    return FULL ^ (low - 1)


def appearing(times: int, age: int) -> int:
    """A road user that may appear in a cell with occupancy times ``times`` at any
    moment from ``age`` periods ago on (a phantom): its occupancy times from now.

    Appeared ``j <= age`` periods ago: ``shift(times, j)``; appearing ``m`` periods
    from now: ``times`` ``m`` periods later. The union of the first, upward closed,
    covers the second; being upward closed, it also covers itself a period later
    (the invariant's step).
    """
    seen = 0
    for j in range(age + 1):
        seen |= shift(times, j)
    return upward(seen)


def later(times: int) -> int:
    """``times`` one period later (bit ``t`` moves to ``t + 1``; the bucket stays)."""
    return ((times << 1) & FULL) | (times & TAIL)


def safe_against(plan: int, others: Iterable[int]) -> bool:
    """A plan with occupancy times ``plan`` meets none of ``others``."""
    return all(plan & o == 0 for o in others)
