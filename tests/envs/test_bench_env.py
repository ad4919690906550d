"""tools/bench_env.py runs and prints its figures (a smoke test: tiny counts)."""

from __future__ import annotations

import subprocess
import sys

from tests.conftest import REPO


def test_the_benchmark_prints_single_vectorised_and_bare_figures() -> None:
    proc = subprocess.run(
        [sys.executable, "tools/bench_env.py", "--steps", "6", "--workers", "2", "--delay", "0"],
        capture_output=True, text=True, cwd=REPO, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    for figure in ("bare SUMO:", "environment:", "of which the shield", "vectorised, 2 processes"):
        assert figure in out, out
