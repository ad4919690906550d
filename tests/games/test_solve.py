"""The fast solver against the brute-force one, the spec's golden counts, soundness."""

from __future__ import annotations

from itertools import pairwise, product

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sumoshield.data import LAYOUTS_DIR
from sumoshield.games.factored import FactoredGame
from sumoshield.games.game import Game
from sumoshield.games.paper import Layout, car_factored, car_game, gridworld, pedestrian_game
from sumoshield.games.solve import DelayedStrategy, solve_ego_exact, solve_full_state
from tests.games import bruteforce
from tests.games.strategies import factored_games, games

LAYOUTS = LAYOUTS_DIR


def as_dict(
    game: Game, strategy: DelayedStrategy
) -> dict[tuple[int, tuple[int, ...]], frozenset[int]]:
    """The fast solver's allowed sets, keyed like the brute-force solver's."""
    A, k = game.n_labels, strategy.delay
    out = {}
    histories = list(product(range(A), repeat=k))
    for s in range(game.n_ctrl):
        for i, h in enumerate(histories):
            mask = int(strategy.allowed[s, i])
            if mask:
                out[(s, h)] = frozenset(a for a in range(A) if mask >> a & 1)
    return out


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(games(), st.integers(0, 3))
def test_full_state_equals_brute_force(game: Game, k: int) -> None:
    fast = solve_full_state(game, k)
    for d in range(k + 1):
        assert as_dict(game, fast[d]) == bruteforce.full_state(game, d)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(factored_games(), st.integers(0, 3))
def test_ego_exact_equals_brute_force(game: FactoredGame, k: int) -> None:
    fast = solve_ego_exact(game, k)
    for d in range(k + 1):
        got = {
            (int(e), int(o)): frozenset(a for a in range(len(game.labels)) if m >> a & 1)
            for (e, o), m in np.ndenumerate(fast[d].allowed)
            if m
        }
        assert got == bruteforce.ego_exact(game, d)


@settings(max_examples=60, deadline=None)
@given(factored_games())
def test_ego_exact_delay0_is_full_state_delay0(game: FactoredGame) -> None:
    flat = game.product()
    assert np.array_equal(
        solve_ego_exact(game, 0)[0].allowed.reshape(-1), solve_full_state(flat, 0)[0].allowed[:, 0]
    )


@pytest.mark.parametrize(
    ("build", "states", "unsafe", "winning0"),
    [(car_game, 1_144_442, 1_760, 568_713), (pedestrian_game, 612_062, 520, 305_056)],
)
def test_traffic_games_golden(build: object, states: int, unsafe: int, winning0: int) -> None:
    game = build()  # type: ignore[operator]
    assert (game.n_states, game.n_unsafe) == (states, unsafe)
    assert solve_full_state(game, 0)[0].winning == winning0


def test_gridworld_park2_golden() -> None:
    world = gridworld(Layout.load(LAYOUTS / "park2.txt"))
    assert world.game.n_states == 10_368
    assert (world.ctrl_cells[:, :2] != world.ctrl_cells[:, 2:]).any(axis=1).sum() == 72 * 71
    assert solve_full_state(world.game, 0)[0].winning == 5_100


# Reference strategy sizes from ../shared/reference/logs/exp1.txt, deltas 0, 2, 4
# (delays 0, 1, 2). Equal at delay 0; at least as large after, since the
# reference is not maximally permissive.
REFERENCE_SIZES = {
    "park1": (3074, 34980, 401883),
    "park2": (5100, 58280, 683760),
    "park3": (7638, 87468, 1039096),
    "park4": (10688, 122544, 1467904),
    "park5": (14250, 163508, 1970184),
    "park6": (18324, 210360, 2545936),
    "park7": (22910, 263100, 3195160),
}


@pytest.mark.parametrize("name", sorted(REFERENCE_SIZES))
def test_gridworld_layouts_against_reference(name: str) -> None:
    world = gridworld(Layout.load(LAYOUTS / f"{name}.txt"))
    ref = REFERENCE_SIZES[name]
    got = [s.winning for s in solve_full_state(world.game, len(ref) - 1)]
    assert got[0] == ref[0]
    assert all(g >= r for g, r in zip(got[1:], ref[1:], strict=True))
    assert got[1] < got[0] * world.game.n_labels  # delay costs something


def _round_successors(game: Game, s: int, b: int) -> set[int]:
    return {int(x) for t in game.ego[b].row(s) for x in game.env.row(t)}


@pytest.mark.parametrize("build", [car_game, pedestrian_game])
def test_allowed_actions_keep_the_play_winning(build: object) -> None:
    """From sampled winning knowledge states every allowed action stays winning."""
    game: Game = build()  # type: ignore[operator]
    k = 2
    strat = solve_full_state(game, k)[k]
    A = game.n_labels
    rng = np.random.default_rng(0)
    winning = np.argwhere(strat.allowed != 0)
    assert len(winning) > 1000
    for s, hi in winning[rng.choice(len(winning), 300, replace=False)]:
        h = np.unravel_index(hi, (A,) * k)
        mask = int(strat.allowed[s, hi])
        assert not game.unsafe_ctrl[s]
        for a in range(A):
            if not mask >> a & 1:
                continue
            new_h = np.ravel_multi_index((*h[1:], a), (A,) * k)
            for s2 in _round_successors(game, int(s), int(h[0])):
                assert strat.allowed[s2, new_h] != 0


def test_ego_exact_car_shrinks_with_delay() -> None:
    counts = [s.winning for s in solve_ego_exact(car_factored(), 4)]
    assert all(a > b for a, b in pairwise(counts))


@settings(max_examples=60, deadline=None)
@given(factored_games())
def test_factored_robustness_equals_flat(game: FactoredGame) -> None:
    from sumoshield.games.heuristics import robustness, robustness_factored

    win0 = solve_ego_exact(game, 0)[0].allowed.reshape(-1) != 0
    flat_c, flat_e = robustness(game.product(), win0)
    for dense in (0, 4, 1 << 30):  # sparse steps only, the default, dense steps only
        fac_c, fac_e = robustness_factored(game, win0, dense_frontier=dense)
        assert np.array_equal(flat_c, fac_c) and np.array_equal(flat_e, fac_e)


@settings(max_examples=60, deadline=None)
@given(factored_games())
def test_joint_robustness_equals_flat(game: FactoredGame) -> None:
    from sumoshield.games.heuristics import robustness, robustness_joint

    flat = game.product(joint_sink=True)
    win0 = solve_full_state(flat, 0)[0].allowed[:, 0] != 0
    flat_c, flat_e = robustness(flat, win0)
    joint_c, joint_e = robustness_joint(game, win0)
    assert np.array_equal(flat_c, joint_c) and np.array_equal(flat_e, joint_e)
