"""The stderr progress bar."""

from __future__ import annotations

import io

from sumoshield.sweep.progress import Progress


def test_counts_failures_and_eta() -> None:
    out = io.StringIO()
    bar = Progress(4, skipped=2, stream=out, interval_s=0.0)
    bar.update(failed=False)
    bar.update(failed=True)
    bar.close()
    lines = out.getvalue().splitlines()
    assert "2/4 runs, 1 failed, 2 skipped" in lines[-1]
    assert "ETA" in lines[-1]
    assert "#" * 14 in lines[-1]


def test_disabled_draws_nothing() -> None:
    out = io.StringIO()
    bar = Progress(1, stream=out, enabled=False)
    bar.update(failed=False)
    bar.close()
    assert out.getvalue() == ""
