"""Fixtures for the whole test run, the doctests in ``sumoshield/`` included.

The test session gets its own shield cache, never the user's. The default run has
two pytest-xdist workers (``-n 2`` in pyproject.toml); each worker is a session of
its own, with its own temporary folder and so its own shield cache: no worker reads
a file another is writing, and a test sees only the shields its own worker built.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest


@pytest.fixture(scope="session", autouse=True)
def shield_cache(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """The session's shield cache, ``SUMOSHIELD_CACHE`` for the whole session.

    Set at session scope so that module- and session-scoped fixtures, which are set
    up before any function-scoped one, write here too and not to the user's cache.
    """
    folder = tmp_path_factory.mktemp("shield-cache")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("SUMOSHIELD_CACHE", str(folder))
        yield folder


@pytest.fixture(autouse=True)
def _isolated_cache(shield_cache: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Every test starts with the session's cache, whatever a test before it left."""
    monkeypatch.setenv("SUMOSHIELD_CACHE", str(shield_cache))
