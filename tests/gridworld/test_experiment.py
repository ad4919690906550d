"""The treasure experiment: safety, determinism, counting, the effect of delay."""

from __future__ import annotations

import numpy as np
import pytest

from sumoshield.gridworld.correction import Correction
from sumoshield.gridworld.experiment import (
    TreasureConfig,
    TreasureSetup,
    run_treasure,
    shield_moves,
)

SHORT = {"plays": 8, "half_moves": 300, "seed": 3}


@pytest.mark.parametrize("delay", [0, 1, 2])
@pytest.mark.parametrize("correction", list(Correction))
def test_no_collisions_and_only_allowed_actions(
    setup: TreasureSetup, delay: int, correction: Correction
) -> None:
    result = run_treasure(setup, TreasureConfig(delay, correction, **SHORT), record=True)
    assert result.collisions.sum() == 0
    assert result.fail_closed.sum() == 0
    rec = result.record
    assert rec is not None
    assert rec.proposed.shape == (150 - delay, SHORT["plays"])
    assert np.all((rec.mask >> rec.applied) & 1 == 1)
    # An intervention happens exactly when the proposal is not allowed.
    not_allowed = (rec.mask >> rec.proposed) & 1 == 0
    assert np.array_equal(rec.applied != rec.proposed, not_allowed)
    assert np.array_equal(result.interventions, not_allowed.sum(axis=0))


def test_same_seed_same_plays(setup: TreasureSetup) -> None:
    cfg = TreasureConfig(1, Correction.RANDOM, **SHORT)
    a, b = run_treasure(setup, cfg), run_treasure(setup, cfg)
    assert np.array_equal(a.score, b.score)
    assert np.array_equal(a.interventions, b.interventions)
    c = run_treasure(setup, TreasureConfig(1, Correction.RANDOM, 8, 300, seed=4))
    assert not np.array_equal(a.interventions, c.interventions)


def test_every_correction_intervenes_on_the_same_proposals(setup: TreasureSetup) -> None:
    result = run_treasure(setup, TreasureConfig(2, Correction.ROBUSTNESS, **SHORT), record=True)
    rec = result.record
    assert rec is not None
    weights = np.ones((rec.proposed.size, setup.shields.n_labels))
    u = np.random.default_rng(0).random(rec.proposed.size)
    changed = {}
    for corr in Correction:
        applied, empty = shield_moves(
            setup.shields,
            corr,
            2,
            rec.observed.ravel(),
            rec.history.ravel(),
            rec.mask.ravel(),
            rec.proposed.ravel(),
            weights,
            u,
        )
        assert not empty.any()
        changed[corr] = applied != rec.proposed.ravel()
    assert changed[Correction.ROBUSTNESS].any()
    for corr in Correction:
        assert np.array_equal(changed[corr], changed[Correction.ROBUSTNESS])


def test_half_moves_and_startup(setup: TreasureSetup) -> None:
    r = run_treasure(setup, TreasureConfig(2, Correction.ROBUSTNESS, 2, 7, 0), record=True)
    assert r.robot_moves == 4  # robot, kid, ... robot: 7 half-moves
    assert r.record is not None and r.record.proposed.shape == (2, 2)  # 2 start-up moves
    assert setup.startup_history(2) == [setup.shields.fallback] * 2


def test_delay_costs_score_and_adds_interventions(setup: TreasureSetup) -> None:
    """The paper's finding, on a run long enough to be far outside the noise."""
    res = {
        k: run_treasure(setup, TreasureConfig(k, Correction.ROBUSTNESS, 100, 1000, 5))
        for k in (0, 1, 2)
    }
    scores = [res[k].score.mean() for k in (0, 1, 2)]
    interventions = [res[k].interventions.mean() for k in (0, 1, 2)]
    assert scores[0] > scores[1] > scores[2]
    assert interventions[0] < interventions[1] < interventions[2]
