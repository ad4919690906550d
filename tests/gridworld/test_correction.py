"""Delayed shields and corrective actions."""

from __future__ import annotations

import re

import numpy as np
import pytest

from sumoshield.data import LAYOUTS_DIR
from sumoshield.errors import ArtifactError
from sumoshield.games.paper import Layout, gridworld
from sumoshield.gridworld.correction import Correction, DelayedShields, history_index, history_of
from sumoshield.gridworld.experiment import TreasureSetup
from sumoshield.shield.artifact import ShieldArtifact
from sumoshield.shield.shield import Shield


def test_history_index_round_trip() -> None:
    for h in ([], [3], [0, 24], [7, 1, 12]):
        assert history_of(history_index(h, 25), len(h), 25) == h
    assert history_index([1, 2], 25) == 27  # oldest action most significant


@pytest.mark.parametrize("heuristic", [Correction.ROBUSTNESS, Correction.CONTROLLABILITY])
def test_corrective_matches_the_shield_api(setup: TreasureSetup, heuristic: Correction) -> None:
    shields = setup.shields
    meta = {**shields.artifact.meta, "heuristic": heuristic.value}
    shield = Shield(ShieldArtifact(meta, shields.artifact.arrays))
    rng = np.random.default_rng(2)
    for k in (0, 1, 2):
        table = shields.allowed[k]
        s, h = np.nonzero(table)
        for i in rng.choice(len(s), 30, replace=False):
            obs, hidx = int(s[i]), int(h[i])
            mask = int(table[obs, hidx])
            hist = history_of(hidx, k, shields.n_labels)
            blocked = [a for a in range(shields.n_labels) if not mask >> a & 1]
            if not blocked:
                continue
            action = shields.corrective(heuristic, k, obs, hidx)
            assert mask >> action & 1
            assert shield.decide(k, obs, hist, blocked[0]).action == action


def test_artifact_for_another_game_fails_closed(setup: TreasureSetup) -> None:
    other = gridworld(Layout.load(LAYOUTS_DIR / "park1.txt")).game
    with pytest.raises(ArtifactError, match=re.escape("does not match the gridworld game")):
        DelayedShields(setup.shields.artifact, other)
