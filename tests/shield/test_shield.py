"""The runtime query API: lookups, forward sets, corrective actions."""

from __future__ import annotations

import numpy as np
import pytest

from sumoshield.games.paper import TRAFFIC_LABELS, car_factored, car_game
from sumoshield.games.spec import load_spec
from sumoshield.shield.shield import Shield
from sumoshield.shield.synth import synthesize
from tests.conftest import REPO


@pytest.fixture(scope="module")
def car_full() -> Shield:
    artifact, _ = synthesize(load_spec(REPO / "shields" / "paper-intersection.toml"), 2)
    return Shield(artifact)


@pytest.fixture(scope="module")
def car_ego_exact() -> Shield:
    spec = load_spec(REPO / "shields" / "paper-intersection.toml")
    from sumoshield.games.solve import InfoModel

    artifact, _ = synthesize(spec, 3, InfoModel.EGO_EXACT)
    return Shield(artifact)


def test_allowed_matches_strategy_table(car_full: Shield) -> None:
    table = car_full.artifact.arrays["allowed_2"]
    rng = np.random.default_rng(1)
    for s, h in zip(rng.integers(0, table.shape[0], 50), rng.integers(0, 9, 50), strict=True):
        assert car_full.allowed(2, int(s), [int(h) // 3, int(h) % 3]) == table[s, h]


def test_decide_keeps_allowed_and_corrects_unallowed(car_full: Shield) -> None:
    table = car_full.artifact.arrays["allowed_1"]
    partial = np.flatnonzero((table != 0) & (table != 7))[:200]
    assert len(partial) > 0
    for flat in partial:
        s, h = divmod(int(flat), 3)
        mask = int(table[s, h])
        for proposed in range(3):
            d = car_full.decide(1, s, [h], proposed)
            assert d.allowed == mask
            assert mask >> d.action & 1
            assert d.intervened == (not mask >> proposed & 1)


def test_correction_maximises_mean_robustness(car_full: Shield) -> None:
    table = car_full.artifact.arrays["allowed_1"]
    s, h = divmod(int(np.flatnonzero(table == 0b011)[0]), 3)  # D and S allowed, not A
    scores = car_full.scores(1, s, [h])
    d = car_full.decide(1, s, [h], proposed=TRAFFIC_LABELS.index("A"))
    best = max((0, 1), key=lambda a: (scores[a], -a))
    assert d.action == best
    phi = car_full.artifact.arrays["robustness"]
    fs = car_full.forward(1, s, [h], best)
    assert scores[best] == pytest.approx(phi[fs].mean())


def test_empty_allowed_set_fails_closed(car_full: Shield) -> None:
    game = car_game()
    s = int(np.flatnonzero(game.unsafe_ctrl)[0])
    d = car_full.decide(0, s, [], 2)
    assert (d.action, d.allowed) == (-1, 0)


def test_ego_exact_forward_set_spans_other_reach(car_ego_exact: Shield) -> None:
    game = car_factored()
    n_o = game.n_other + 1
    e, o = game.initial
    fs = car_ego_exact.forward(2, e * n_o + o, [], 1)
    others = {int(x) % n_o for x in fs}
    # From standstill at 100 m the adversary can be at up to 3 speeds after 3 rounds.
    assert len(others) >= 3
    assert all(int(x) // n_o == int(game.ego[1].row(e)[0]) for x in fs)
