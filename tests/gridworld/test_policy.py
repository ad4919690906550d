"""The stochastic robot and kid: distances, weights, draws."""

from __future__ import annotations

import numpy as np

from sumoshield.data import LAYOUTS_DIR
from sumoshield.games.paper import Layout
from sumoshield.gridworld.experiment import TreasureSetup
from sumoshield.gridworld.policy import cell_index, draw, free_cells, move_distances

PARK2 = Layout.load(LAYOUTS_DIR / "park2.txt")


def test_free_cells_of_park2() -> None:
    cells = free_cells(PARK2)
    assert len(cells) == 72  # paper-games.md: park2 has 72 free cells
    assert all(PARK2.free((int(x), int(y))) for x, y in cells)


def test_move_distances_count_robot_moves() -> None:
    d = move_distances(PARK2)
    idx = cell_index(PARK2, free_cells(PARK2))
    assert np.all(np.diag(d) == 0)
    assert d[idx[0, 0], idx[0, 1]] == 1  # U
    assert d[idx[0, 0], idx[1, 2]] == 1  # UUR
    assert d[idx[0, 0], idx[0, 3]] == 2  # three cells up: no single move does it
    assert d.max() < PARK2.width * PARK2.height  # park2 is connected


def test_draw_follows_weights() -> None:
    w = np.tile(np.array([0.0, 1.0, 0.0, 3.0]), (40_000, 1))
    u = np.random.default_rng(0).random(len(w))
    picks = draw(w, u)
    counts = np.bincount(picks, minlength=4) / len(w)
    assert counts[0] == counts[2] == 0
    assert abs(counts[3] - 0.75) < 0.01
    assert draw(w[:2], np.array([0.0, np.nextafter(1.0, 0.0)])).tolist() == [1, 3]


def test_robot_weights_only_on_legal_moves_and_prefer_the_treasure(setup: TreasureSetup) -> None:
    robot, game = setup.robot, setup.world.game
    states = np.arange(game.n_ctrl)
    legal = np.stack([rel.degree > 0 for rel in game.ego], axis=1)
    treasure = np.zeros(game.n_ctrl, dtype=np.int64)
    w = robot.weights(states, treasure)
    assert np.array_equal(w > 0, legal)
    # Weights fall with the move distance to the treasure.
    d = move_distances(setup.world.layout)[robot.end_cell[legal], 0]
    order = np.argsort(d)
    assert np.all(np.diff(w[legal][order]) <= 0)


def test_kid_moves_are_legal_and_chase(setup: TreasureSetup) -> None:
    kid, world = setup.kid, setup.world
    game = world.game
    assert np.allclose(kid.cum[:, -1], 1.0)
    for t in range(0, game.n_env, 97):
        assert set(kid.succ[t].tolist()) <= set(game.env.row(t).tolist())
    u = np.random.default_rng(1).random(20_000)
    t = np.flatnonzero(
        (world.env_cells[:, :2] == (0, 0)).all(axis=1)
        & (world.env_cells[:, 2:] == (2, 0)).all(axis=1)
    )
    moves = kid.move(np.repeat(t, len(u)), u)
    kid_x = world.ctrl_cells[moves, 2]
    assert np.mean(kid_x == 1) > 0.5  # towards the robot at (0, 0)
