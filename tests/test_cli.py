"""The command line: JSON-only stdout, exit status 2 and one line on bad input."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from sumoshield.cli import main
from tests.conftest import REPO, run_cli


def test_synth_json_is_the_only_stdout(tmp_path: Path) -> None:
    out = tmp_path / "g.npz"
    proc = run_cli(
        "synth", "shields/paper-gridworld.toml", "--delay", "1", "--json", "--out", str(out)
    )
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout)
    assert result["game"] == "paper-gridworld"
    assert result["states"] == 10368
    assert [d["winning"] for d in result["delays"]] == [5100, 58300]
    assert result["artifact"] == str(out) and out.is_file()
    assert result["peak_rss_mb"] > 0


def test_bad_spec_is_one_line_and_exit_2(tmp_path: Path) -> None:
    spec = tmp_path / "bad.toml"
    spec.write_text('game = "paper-crosswalk"\n[parameters]\nzone_m = -1\n')
    proc = run_cli("synth", str(spec), "--delay", "1")
    assert proc.returncode == 2
    assert proc.stdout == ""
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "'zone_m'" in lines[0] and "bad.toml" in lines[0]


def test_memory_budget_refuses_before_allocating(capsys: pytest.CaptureFixture[str]) -> None:
    spec = str(REPO / "shields" / "paper-intersection.toml")
    code = main(["synth", spec, "--delay", "8", "--max-memory", "1"])
    assert code == 2
    err = capsys.readouterr().err
    assert "needs about" in err and "--max-memory allows 1.0 GiB" in err
