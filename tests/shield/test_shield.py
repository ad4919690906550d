"""The runtime query API: lookups, forward sets, corrective actions."""

from __future__ import annotations

import numpy as np
import pytest

from sumoshield.data import DATA_DIR
from sumoshield.games.longitudinal import TRAFFIC_LABELS
from sumoshield.games.paper import car_factored, car_game
from sumoshield.games.spec import load_spec
from sumoshield.shield.shield import Shield
from sumoshield.shield.synth import synthesize


@pytest.fixture(scope="module")
def car_full() -> Shield:
    artifact, _ = synthesize(load_spec(DATA_DIR / "shields" / "paper-intersection.toml"), 2)
    return Shield(artifact)


@pytest.fixture(scope="module")
def car_ego_exact() -> Shield:
    spec = load_spec(DATA_DIR / "shields" / "paper-intersection.toml")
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


def test_loss_proof_shields_keep_an_allowed_action_one_loss_later(
    car_full: Shield, car_ego_exact: Shield
) -> None:
    assert [car_full.loss_proof(a) for a in range(2)] == [True, True]
    assert [car_ego_exact.loss_proof(a) for a in range(3)] == [True, True, True]
    # The paper's crosswalk is not: an action allowed at age 0 can leave none at age 1.
    artifact, _ = synthesize(load_spec(DATA_DIR / "shields" / "paper-crosswalk.toml"), 1)
    assert not Shield(artifact).loss_proof(0)


def test_loss_proof_follows_the_ego_successors() -> None:
    from sumoshield.shield.artifact import ShieldArtifact

    # Two ego cells (the second the passed state) and two other cells; "D" moves
    # cell 0 to cell 1, "S" keeps it. Age 1 allows nothing at ego cell 1.
    arrays = {
        "allowed_0": np.array([[1, 1], [3, 3]], dtype=np.uint8),
        "allowed_1": np.array([[3, 3], [0, 0]], dtype=np.uint8),
        "robustness": np.zeros(4),
        "ego_succ_0": np.array([[1], [1]], dtype=np.int32),
        "ego_succ_1": np.array([[0], [1]], dtype=np.int32),
        "other_succ": np.array([[0], [1]], dtype=np.int32),
    }
    meta = {"labels": ["D", "S"], "info_model": "ego-exact", "heuristic": "robustness"}
    shield = Shield(ShieldArtifact({**meta, "delays": [0, 1]}, arrays))
    assert not shield.loss_proof(0)
    arrays["allowed_0"] = np.array([[2, 2], [0, 0]], dtype=np.uint8)  # only "S", staying at 0
    assert Shield(ShieldArtifact({**meta, "delays": [0, 1]}, arrays)).loss_proof(0)
