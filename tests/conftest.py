"""Shared fixtures: the test session gets its own shield cache (never the user's)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def run_cli(*args: str) -> subprocess.CompletedProcess[str]:
    """The ``sumoshield`` command in a fresh process, from the repository root."""
    return subprocess.run(
        [sys.executable, "-m", "sumoshield.cli", *args],
        capture_output=True,
        text=True,
        cwd=REPO,
        check=False,
    )


@pytest.fixture(scope="session")
def shield_cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("shield-cache")


@pytest.fixture(autouse=True)
def _isolated_cache(shield_cache: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("SUMOSHIELD_CACHE", str(shield_cache))
