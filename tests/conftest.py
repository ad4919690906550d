"""Shared test helpers (the shield-cache fixtures are in the repository's conftest.py)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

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
