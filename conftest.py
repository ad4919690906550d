"""Fixtures for the whole test run, the doctests in ``sumoshield/`` included.

The test session gets its own shield cache, never the user's.
"""

from __future__ import annotations

from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def shield_cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("shield-cache")


@pytest.fixture(autouse=True)
def _isolated_cache(shield_cache: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("SUMOSHIELD_CACHE", str(shield_cache))
