"""Shared test helpers (the shield-cache fixtures are in the repository's conftest.py)."""

from __future__ import annotations

import os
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


def another_writer_meanwhile(monkeypatch: pytest.MonkeyPatch, code: str) -> list[int]:
    """Run ``code`` in another process, to its end, just before this process's next
    ``os.replace``.

    So another writer's whole write of the same file falls between this process's
    write of its temporary file and the rename that publishes it: the interleaving
    of two writers at once (two test workers, two sweep workers) in which a
    temporary name they share loses or mixes a file. Returns the other process's
    exit status once it has run (the caller checks it ran, and succeeded).
    """
    real = os.replace
    done: list[int] = []

    def replace(src: str | os.PathLike[str], dst: str | os.PathLike[str]) -> None:
        if not done:
            other = subprocess.run(
                [sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, check=False
            )
            done.append(other.returncode)
            assert other.returncode == 0, other.stderr[-2000:]
        real(src, dst)

    monkeypatch.setattr(os, "replace", replace)
    return done
