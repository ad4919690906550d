"""One synthesis for every gridworld test (delays 0..2 keep it well under a second)."""

from __future__ import annotations

import pytest

from sumoshield.gridworld.experiment import TreasureSetup, paper_setup

MAX_DELAY = 2


@pytest.fixture(scope="session")
def setup() -> TreasureSetup:
    built, _ = paper_setup(MAX_DELAY)
    return built
