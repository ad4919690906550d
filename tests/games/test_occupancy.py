"""The composed shield against the joint product game, solved by brute force.

Small random traffic games with two and three road users: the ego part and each
road user's part move independently (factored), a state is unsafe when the ego
and some road user occupy their zones at once. The product game over all of
them is solved by the plain greatest fixpoint; the composed shield
(:mod:`sumoshield.games.occupancy`: allow ``a`` iff a commitment ``a, X, X, …``
is safe against every road user's occupancy times) must

* never allow an action the product game does not (soundness), and
* never run empty after an action it allowed (the invariant that makes it a
  strategy: from a state where it allows something, every successor of an
  allowed action again allows something),

under delays 0..2 (ego-exact: the road users' cells are ``k`` rounds old).
The ego has inertia (it cannot stop at once); the road users may speed up,
keep their speed or slow down each round, down to a standstill.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import random
from dataclasses import dataclass

import numpy as np
import pytest

from sumoshield.games.game import Csr
from sumoshield.games.occupancy import (
    FULL,
    HORIZON,
    VehicleBounds,
    VehicleWindows,
    appearing,
    later,
    occupancy_times,
    passing_times,
    shift,
    speed_grid,
    upward,
)

A = 3  # actions


@dataclass(frozen=True)
class Part:
    """One part: cells ``0..n-1`` plus the passed state ``n``; moves per label."""

    n: int
    moves: tuple[tuple[frozenset[int], ...], ...]  # [label][cell] -> successors
    occupying: tuple[bool, ...]

    def csr(self, label: int) -> Csr:
        src = [c for c in range(self.n) for _ in self.moves[label][c]]
        dst = [t for c in range(self.n) for t in sorted(self.moves[label][c])]
        return Csr.from_pairs(self.n, src, dst)  # type: ignore[arg-type]

    def succ(self, label: int, c: int) -> frozenset[int]:
        return frozenset({self.n}) if c == self.n else self.moves[label][c]

    def occ(self, c: int) -> bool:
        return c < self.n and self.occupying[c]

    def reach(self, c: int, k: int) -> frozenset[int]:
        cells = frozenset({c})
        for _ in range(k):
            cells = frozenset(t for x in cells for t in self.succ(0, x))
        return cells


def random_part(rng: random.Random, n: int, labels: int) -> Part:
    """A random part; moves go forward mostly (towards the zone and past it)."""
    moves = []
    for _ in range(labels):
        per = []
        for c in range(n):
            k = rng.randint(1, 3)
            per.append(frozenset(min(c + rng.randint(0, 2), n) for _ in range(k)))
        moves.append(tuple(per))
    occ = [False] * n
    lo = rng.randint(1, n - 2)
    for c in range(lo, min(n, lo + rng.randint(1, 2))):
        occ[c] = True
    return Part(n, tuple(moves), tuple(occ))


def inertial_ego(rng: random.Random) -> Part:
    """An ego with position and speed: ``D``/``S``/``A`` change its speed (0..2) by
    -1/0/+1, then it moves by its new speed; it cannot stop at once."""
    length = rng.randint(4, 6)
    zone = rng.randint(2, length - 1)
    cells = [(p, v) for p in range(length) for v in range(3)]
    index = {c: i for i, c in enumerate(cells)}
    n = len(cells)
    moves = []
    for a in range(A):
        per = []
        for p, v in cells:
            v2 = min(max(v + a - 1, 0), 2)
            p2 = p + v2
            per.append(frozenset({index[(p2, v2)] if p2 < length else n}))
        moves.append(tuple(per))
    occ = tuple(zone <= p <= zone + 1 for p, _ in cells)
    return Part(n, tuple(moves), occ)


def inertial_other(rng: random.Random, top: int) -> Part:
    """A road user with position and speed (0..top) that may change its speed by
    -1, 0 or +1 each round (its choice), then moves by it."""
    length = rng.randint(3, 5)
    zone = rng.randint(1, length - 1)
    cells = [(p, v) for p in range(length) for v in range(top + 1)]
    index = {c: i for i, c in enumerate(cells)}
    n = len(cells)
    per = []
    for p, v in cells:
        outs = set()
        for dv in (-1, 0, 1):
            v2 = min(max(v + dv, 0), top)
            outs.add(index[(p + v2, v2)] if p + v2 < length else n)
        per.append(frozenset(outs))
    occ = tuple(p == zone for p, _ in cells)
    return Part(n, (tuple(per),), occ)


def solve_product(ego: Part, others: list[Part], k: int) -> dict[tuple[int, ...], frozenset[int]]:
    """Allowed actions of every winning state of the product game (brute force)."""
    states = list(itertools.product(range(ego.n + 1), *[range(o.n + 1) for o in others]))

    def unsafe(s: tuple[int, ...]) -> bool:
        e, obs = s[0], s[1:]
        return ego.occ(e) and any(
            o.occ(x) for o, c in zip(others, obs, strict=True) for x in o.reach(c, k)
        )

    def successors(s: tuple[int, ...], a: int) -> list[tuple[int, ...]]:
        outs = [ego.succ(a, s[0])] + [o.succ(0, c) for o, c in zip(others, s[1:], strict=True)]
        return list(itertools.product(*outs))

    win = {s for s in states if not unsafe(s)}
    while True:
        new = {s for s in win if any(all(t in win for t in successors(s, a)) for a in range(A))}
        if new == win:
            break
        win = new
    return {
        s: frozenset(a for a in range(A) if all(t in win for t in successors(s, a))) for s in win
    }


class Composed:
    """The composed shield over constant commitments ``a, X, X, …``."""

    def __init__(self, ego: Part, others: list[Part], k: int) -> None:
        self.ego, self.others, self.k = ego, others, k
        self.ego_times = [occupancy_times(ego.csr(x), list(ego.occupying)) for x in range(A)]
        self.other_times = [occupancy_times(o.csr(0), list(o.occupying)) for o in others]

    def plan(self, e: int, a: int, x: int) -> int:
        """Occupancy times of ``a`` now, then ``x`` forever, from ego cell ``e``."""
        rest = 0
        for nxt in self.ego.succ(a, e):
            rest |= self.ego_times[x][nxt]
        return (1 if self.ego.occ(e) else 0) | later(rest)

    def allowed(self, s: tuple[int, ...]) -> frozenset[int]:
        e, cells = s[0], s[1:]
        env = [shift(t[c], self.k) for t, c in zip(self.other_times, cells, strict=True)]
        return frozenset(
            a
            for a in range(A)
            if any(all(self.plan(e, a, x) & o == 0 for o in env) for x in range(A))
        )


def games(count: int, users: int, seed: int) -> list[tuple[Part, list[Part]]]:
    rng = random.Random(seed)
    out = []
    for _ in range(count):
        ego = inertial_ego(rng)
        others = [inertial_other(rng, rng.randint(1, 2)) for _ in range(users)]
        out.append((ego, others))
    return out


def check(ego: Part, others: list[Part], k: int, rule) -> tuple[int, int, int]:  # type: ignore[no-untyped-def]
    """Counterexamples to soundness, to non-emptiness, and states checked."""
    rule = functools.cache(rule)  # a pure function of the state, asked again per predecessor
    product = solve_product(ego, others, k)
    states = list(itertools.product(range(ego.n + 1), *[range(o.n + 1) for o in others]))
    unsound = blocking = 0
    for s in states:
        acts = rule(s)
        if not acts:
            continue
        if not acts <= product.get(s, frozenset()):
            unsound += 1
        for a in acts:
            outs = [ego.succ(a, s[0])] + [o.succ(0, c) for o, c in zip(others, s[1:], strict=True)]
            if any(not rule(t) for t in itertools.product(*outs)):
                blocking += 1
                break
    return unsound, blocking, len(states)


@pytest.mark.parametrize("users", [2, 3])
@pytest.mark.parametrize("k", [0, 1, 2])
def test_composed_shield_is_sound_and_never_runs_empty(users: int, k: int) -> None:
    count = 30 if users == 2 else 3
    checked = 0
    for ego, others in games(count, users, seed=100 * users + k):
        shield = Composed(ego, others, k)
        unsound, blocking, n = check(ego, others, k, shield.allowed)
        assert (unsound, blocking) == (0, 0), (ego, others)
        checked += n
    assert checked > 500


def test_composed_shield_lets_the_ego_move() -> None:
    """Not vacuous: it allows something in most of the product game's winning states."""
    winning = allowed = 0
    for ego, others in games(20, 2, seed=3):
        shield = Composed(ego, others, 1)
        for s in solve_product(ego, others, 1):
            winning += 1
            allowed += bool(shield.allowed(s))
    assert allowed > 0.5 * winning


def test_occupancy_times_match_the_paths() -> None:
    """Bit ``t`` is set iff some path of exactly ``t`` moves reaches an occupying cell."""
    rng = random.Random(11)
    for _ in range(30):
        part = random_part(rng, rng.randint(3, 7), 1)
        times = occupancy_times(part.csr(0), list(part.occupying), horizon=12)
        for c in range(part.n + 1):
            cells = {c}
            for t in range(11):
                expect = any(part.occ(x) for x in cells)
                assert bool(times[c] >> t & 1) == expect, (part, c, t)
                cells = {y for x in cells for y in part.succ(0, x)}


def test_phantoms_cover_every_appearance() -> None:
    """A phantom covers a road user appearing at any time from its frame on, and is
    upward closed (so a plan's remainder stays safe against it a period later)."""
    rng = random.Random(5)
    for _ in range(300):
        times = rng.getrandbits(HORIZON) >> rng.randint(0, HORIZON)
        age = rng.randint(0, 5)
        phantom = appearing(times, age)
        for j in range(age + 1):  # appeared j <= age periods ago
            assert shift(times, j) & ~phantom == 0
        future = times
        for _ in range(4):  # or appears 1, 2, ... periods from now
            future = later(future)
            assert future & ~phantom == 0
        assert later(phantom) & ~phantom == 0
        assert upward(phantom) == phantom
        assert shift(times, age + 1) == shift(shift(times, age), 1)
        assert shift(times, age) & ~FULL == 0


@pytest.mark.parametrize("seed", range(5))
def test_passing_times_cover_every_walk_and_no_more(seed: int) -> None:
    """Every walk at speeds in [v_min, v_max] occupies the zone only in the periods
    ``passing_times`` holds; the fastest walk enters in its first period and the
    slowest leaves in its last (the times are tight)."""
    rng = np.random.default_rng(seed)
    period, sub = 0.5, 50
    for _ in range(40):
        v_min = float(rng.uniform(0.2, 1.0))
        v_max = v_min + float(rng.uniform(0.0, 1.5))
        to_enter = float(rng.uniform(-3.0, 20.0))
        to_leave = to_enter + float(rng.uniform(0.0, 8.0))
        times = passing_times(to_enter, to_leave, v_min, v_max, period)
        walks = [np.full(HORIZON * sub, v) for v in (v_min, v_max)]
        walks += [rng.uniform(v_min, v_max, HORIZON * sub) for _ in range(5)]
        walks += [np.repeat(rng.choice([v_min, v_max], HORIZON), sub) for _ in range(5)]
        seen = 0
        for speeds in walks:
            u = np.concatenate([[0.0], np.cumsum(speeds) * period / sub])
            inside = (u >= to_enter) & (u <= to_leave)
            for i in np.flatnonzero(inside):
                # A sample at t T lies in period t and in period t - 1.
                periods = {int(i) // sub} | ({int(i) // sub - 1} if i % sub == 0 and i else set())
                for t in periods:
                    t = min(t, HORIZON - 1)
                    assert times >> t & 1, (to_enter, to_leave, v_min, v_max, i)
                    seen |= 1 << t
        if times and to_leave < v_min * period * (HORIZON - 2):
            first, last = (times & -times).bit_length() - 1, times.bit_length() - 1
            assert seen >> first & 1 and seen >> last & 1


def test_passing_times_edges() -> None:
    assert passing_times(1.0, -0.1, 0.5, 1.0, 0.5) == 0  # already past
    assert passing_times(-1.0, 0.1, 0.5, 1.0, 0.5) == 1  # in it now, out within a period
    never_leaves = passing_times(5.0, 6.0, 0.0, 1.0, 0.5)
    assert never_leaves == upward(never_leaves) and never_leaves & 1 << 9
    assert not never_leaves & 1 << 8


def _drive(b: VehicleBounds, d: float, v: float, accels: np.ndarray, drops: np.ndarray) -> int:
    """The periods in which one motion occupies the zone: per SUMO step an
    acceleration (clipped speeds, SUMO's update), per period a change of ``d`` at
    its start (a drop, or a jump up if negative); a position at a period's boundary
    lies in both periods. Past the zone is past for good (the game's passed state)."""
    seen = 0
    drops = drops.copy()
    for t in range(HORIZON - 1):
        for _ in range(2):  # before the drop and after it
            if d < -b.extent_m:
                return seen
            if d <= 0:
                seen |= 1 << t
            d -= drops[t]
            drops[t] = 0.0
        for i in range(b.steps):
            v = min(max(v + accels[t * b.steps + i] * b.step_s, 0.0), b.top_mps)
            d -= v * b.step_s
            if d < -b.extent_m:
                return seen
            if d <= 0:
                seen |= 1 << t | (1 << t + 1 if i == b.steps - 1 else 0)
    return seen


def _random_bounds(rng: np.random.Generator) -> VehicleBounds:
    """Bounds of a vehicle game, drops and jumps up included half the time."""
    return VehicleBounds(
        accel_mps2=float(rng.uniform(1.0, 4.0)),
        decel_mps2=float(rng.uniform(3.0, 9.0)),
        top_mps=float(rng.uniform(8.0, 20.0)),
        extent_m=float(rng.uniform(4.0, 15.0)),
        drop_m=float(rng.choice([0.0, rng.uniform(0.0, 3.0)])),
        jump_m=float(rng.choice([0.0, rng.uniform(0.0, 2.0)])),
        step_s=0.1,
        steps=5,
    )


@pytest.mark.parametrize("seed", range(4))
def test_vehicle_window_covers_every_motion_within_the_bounds(seed: int) -> None:
    """Every motion within the bounds (accelerations in ``[-decel, accel]``, drops up
    to ``drop`` and jumps up to ``jump`` a period) occupies the zone only in the
    window's periods; from a speed on the first period's grid, full acceleration
    with every drop enters in the window's first period (it is tight there)."""
    rng = np.random.default_rng(seed)
    steps = HORIZON * 5
    for _ in range(25):
        b = _random_bounds(rng)
        v = float(rng.uniform(0.0, b.top_mps))
        grid = speed_grid(b.accel_mps2 * b.steps * b.step_s)
        if rng.random() < 0.5:  # on the first period's grid: there it is tight
            v = min(round(v / grid) * grid, b.top_mps)
        # Half of them near enough that they cannot stop before the zone's end.
        stop = v * v / (2 * b.decel_mps2) - b.extent_m
        d = float(rng.uniform(-b.extent_m, 120.0 if rng.random() < 0.5 else max(stop, 0.0)))
        window = VehicleWindows.build(b).window(d, v)
        fastest = _drive(b, d, v, np.full(steps, b.accel_mps2), np.full(HORIZON, b.drop_m))
        slowest = _drive(b, d, v, np.full(steps, -b.decel_mps2), np.full(HORIZON, -b.jump_m))
        for motion in [fastest, slowest] + [
            _drive(b, d, v, rng.uniform(-b.decel_mps2, b.accel_mps2, steps),
                   rng.uniform(-b.jump_m, b.drop_m, HORIZON))
            for _ in range(6)
        ]:  # fmt: skip
            assert motion & ~window == 0, (b, d, v, bin(motion), bin(window))
        on_grid = abs(v / grid - round(v / grid)) < 1e-9 or v == b.top_mps
        if on_grid and window:
            first = (window & -window).bit_length() - 1
            assert fastest >> first & 1, (b, d, v)


@pytest.mark.parametrize("seed", range(3))
def test_vehicle_window_only_loses_periods(seed: int) -> None:
    """The invariant: a period of any motion within the bounds later, the window
    from the new point is within the old one less a period (speeds rounded to the
    tables' grids included: each grid divides a period's change of speed)."""
    rng = np.random.default_rng(100 + seed)
    for _ in range(40):
        b = _random_bounds(rng)
        windows = VehicleWindows.build(b)
        for _ in range(10):
            d, v = float(rng.uniform(-b.extent_m, 120.0)), float(rng.uniform(0.0, b.top_mps))
            old = windows.window(d, v)
            extremes = [np.full(b.steps, b.accel_mps2), np.full(b.steps, -b.decel_mps2)]
            for accels in [*extremes, rng.uniform(-b.decel_mps2, b.accel_mps2, b.steps)]:
                d2, v2 = d - float(rng.uniform(-b.jump_m, b.drop_m)), v
                for a in accels:
                    v2 = min(max(v2 + a * b.step_s, 0.0), b.top_mps)
                    d2 -= v2 * b.step_s
                new = windows.window(d2, v2)
                assert new & ~shift(old, 1) == 0, (b, d, v, d2, v2)


def test_vehicle_window_edges() -> None:
    b = VehicleBounds(2.6, 9.0, 16.7, 10.0, 0.0, 0.0, 0.1, 5)

    def vehicle_window(b: VehicleBounds, d: float, v: float) -> int:
        return VehicleWindows.build(b).window(d, v)

    assert vehicle_window(b, -10.5, 5.0) == 0  # passed
    assert vehicle_window(b, 0.0, 0.0) == FULL  # in it, stopped: it may stay
    far = vehicle_window(b, 60.0, 13.3)  # 60 m off at 13.3 m/s: not within 3 s
    assert far & 0b111111 == 0 and far == upward(far)
    short = dataclasses.replace(b, extent_m=5.0)  # cannot stop in 5 m: gone within a period
    assert vehicle_window(short, 0.0, 13.3) == 0b1
    # Off the tables' speed grid, a vehicle that reaches the zone just as a period
    # ends: the speed is rounded up for the first period, never down.
    v, dt = 13.33, b.step_s
    d = sum(min(v + b.accel_mps2 * dt * i, b.top_mps) * dt for i in range(1, 21)) - 1e-4
    fastest = _drive(b, d, v, np.full(HORIZON * 5, b.accel_mps2), np.zeros(HORIZON))
    assert fastest & 1 << 3 and fastest & ~vehicle_window(b, d, v) == 0
    jumping = dataclasses.replace(b, jump_m=2.0)  # d may go up: no last period
    assert vehicle_window(jumping, 0.0, 13.3) == FULL
