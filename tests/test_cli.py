"""The command line: JSON-only stdout, exit status 2 and one line on bad input."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import pytest

from sumoshield.cli import main
from sumoshield.data import DATA_DIR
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


def test_synth_of_a_paper_game_imports_nothing_of_sumo(tmp_path: Path) -> None:
    """A synthesis' start-up is part of its budget (issue 20): the paper's games are read
    without the SUMO abstraction, the scenario and geometry modules, libsumo or rerun."""
    out = tmp_path / "g.npz"
    code = (
        "import sys; from sumoshield.cli import main; "
        f"main(['synth', 'paper-gridworld', '--delay', '0', '--json', '--out', {str(out)!r}]); "
        "print(sorted(m for m in sys.modules if m.split('.')[0] in "
        "('libsumo', 'traci', 'rerun', 'pandas', 'matplotlib') or m.startswith("
        "('sumoshield.abstraction', 'sumoshield.sim.', 'sumoshield.runtime', "
        "'sumoshield.shield.verify')) and m not in ('sumoshield.sim.files', 'sumoshield.sim.ids')))"
    )  # sim.files: the bundled files' names, for the other commands' --help; sim.ids: EGO_ID
    proc = subprocess.run(
        [sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, check=True
    )
    assert proc.stdout.splitlines()[-1] == "[]", proc.stdout
    assert out.is_file()


def test_bad_spec_is_one_line_and_exit_2(tmp_path: Path) -> None:
    spec = tmp_path / "bad.toml"
    spec.write_text('game = "paper-crosswalk"\n[parameters]\nzone_m = -1\n')
    proc = run_cli("synth", str(spec), "--delay", "1")
    assert proc.returncode == 2
    assert proc.stdout == ""
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "'zone_m'" in lines[0] and "bad.toml" in lines[0]


def test_memory_budget_refuses_before_allocating(capsys: pytest.CaptureFixture[str]) -> None:
    spec = str(DATA_DIR / "shields" / "paper-intersection.toml")
    code = main(["synth", spec, "--delay", "8", "--max-memory", "1"])
    assert code == 2
    err = capsys.readouterr().err
    assert "needs about" in err and "--max-memory allows 1.0 GiB" in err


def _one_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1, err
    return err[0]


@pytest.mark.parametrize(
    ("argv", "line"),
    [
        (
            ["synth", "shields/paper-intersection.toml", "--max-memory", "inf"],
            "sumoshield synth: error: argument --max-memory: must be a number in (0, 1048576] "
            "GiB, got 'inf'",
        ),
        (
            ["synth", "shields/paper-intersection.toml", "--delay", "13"],
            "sumoshield synth: error: argument --delay: must be an int in [0, 12], got '13'",
        ),
        (
            ["run", "--density", "nan"],
            "sumoshield run: error: argument --density: must be a number",
        ),
        (["frobnicate"], "sumoshield: error: argument command: invalid choice: 'frobnicate'"),
        (
            ["synth", "shields/paper-gridworld.toml", "--out", "README.md/x.npz"],
            "sumoshield: error: The --out path README.md/x.npz needs README.md to be a folder, "
            "but it is a file; choose another path.",
        ),
        (
            ["sweep", "scenarios/sweep-smoke.toml", "--out", "README.md"],
            "sumoshield: error: The --out folder README.md needs README.md to be a folder",
        ),
        (  # found by the fuzzer: a null byte once crashed Path.resolve()
            ["run", "intersection", "--shield", "\x00"],
            "sumoshield: error: --shield must be a shield spec TOML file or a bundled spec",
        ),
    ],
)
def test_bad_values_are_one_line(
    argv: list[str], line: str, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(REPO)
    assert main(argv) == 2
    assert _one_line(capsys).startswith(line)


def test_cache_that_is_a_file_fails_before_synthesis(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("SUMOSHIELD_CACHE", str(REPO / "README.md"))

    def never(*args: object, **kwargs: object) -> None:
        raise AssertionError("synthesised although the result could not be stored")

    monkeypatch.setattr("sumoshield.cli.synthesize", never)
    assert main(["synth", str(DATA_DIR / "shields" / "paper-gridworld.toml"), "--delay", "0"]) == 2
    assert "shield cache folder (SUMOSHIELD_CACHE)" in _one_line(capsys)


def test_verify_passes_a_synthesised_and_refuses_a_forged_shield(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import numpy as np

    from sumoshield.shield.artifact import ShieldArtifact, load_artifact, save_artifact

    good = tmp_path / "g.npz"
    assert (
        main(
            [
                "synth",
                str(DATA_DIR / "shields/paper-gridworld.toml"),
                "--delay",
                "1",
                "--out",
                str(good),
            ]
        )
        == 0
    )
    capsys.readouterr()
    assert main(["verify", str(good), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert [d["winning"] for d in report["delays"]] == [5100, 58300]
    a = load_artifact(good)
    meta = {k: v for k, v in a.meta.items() if k not in ("arrays", "format", "format_version")}
    arrays = {**a.arrays, "allowed_1": np.full_like(a.arrays["allowed_1"], 31)}
    meta["winning"] = [5100, arrays["allowed_1"].size]
    forged = save_artifact(ShieldArtifact(meta, arrays), tmp_path / "f.npz")
    assert main(["verify", str(forged)]) == 2
    assert _one_line(capsys).startswith(
        f"sumoshield: error: Shield artifact {forged} is not a certificate: at delay 1, "
    )
    assert (
        main(["verify", str(good), "--spec", str(DATA_DIR / "shields/paper-crosswalk.toml")]) == 2
    )
    assert "is a shield for game 'paper-gridworld', but spec" in _one_line(capsys)


def test_synth_to_a_device_is_refused_before_any_work(capsys: pytest.CaptureFixture[str]) -> None:
    spec = str(DATA_DIR / "shields" / "paper-intersection.toml")
    assert main(["synth", spec, "--out", "/dev/full"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "/dev/full is not a regular file" in err[0]
    assert Path("/dev/full").is_char_device()


def test_a_sumocfg_given_as_scenario_says_how_to_write_one(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cfg = tmp_path / "city.cfg.xml"  # not named .sumocfg: read as a TOML scenario
    cfg.write_text(
        '<configuration><input><net-file value="city.net.xml"/>'
        '<route-files value="a.rou.xml,b.rou.xml"/></input></configuration>'
    )
    assert main(["run", str(cfg)]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "city.cfg.xml is a SUMO configuration, not a scenario" in line
    assert "`sumoshield scenario city.cfg.xml --ego-id VEHICLE --out scenario.toml`" in line


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    from sumoshield.cli import build_parser

    parser = build_parser()
    (sub,) = (a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


def test_every_option_has_help_text() -> None:
    """Issue 22: --seed, --info-model and --others had none."""
    missing = [
        f"{name} {a.option_strings or a.dest}"
        for name, p in _subparsers().items()
        for a in p._actions
        if not a.help and not isinstance(a, argparse._HelpAction)
    ]
    assert missing == []


def test_the_delay_is_in_decision_steps_with_its_seconds() -> None:
    """Issue 22: "decision steps" in run --help, "rounds" in synth --help; one name now."""
    for name in ("run", "synth"):
        (delay,) = (a for a in _subparsers()[name]._actions if "--delay" in a.option_strings)
        assert delay.help is not None
        assert "decision steps" in delay.help and "round" not in delay.help.replace("round_s", "")
        assert "0.5 s" in delay.help


def test_the_delay_help_holds_for_the_bundled_scenarios() -> None:
    """The help's "0.5 s, so 2 = 1 s" is each bundled scenario's decision period."""
    from sumoshield.sim.files import SCENARIO_NAMES
    from sumoshield.sim.scenario import load_scenario

    assert {load_scenario(n).decision_period_s for n in SCENARIO_NAMES} == {0.5}


def test_a_reader_that_goes_away_is_no_traceback() -> None:
    """``sumoshield ... | head -1``: stdout's reader closed before the output is written."""
    import os
    import subprocess
    import sys

    read, write = os.pipe()
    os.close(read)  # nobody will read: every write to it fails (EPIPE)
    try:
        done = subprocess.run(
            [sys.executable, "-m", "sumoshield.cli", "run", "intersection", "--duration", "12"],
            stdout=write, stderr=subprocess.PIPE, text=True, cwd=REPO, check=False,
        )  # fmt: skip
    finally:
        os.close(write)
    assert "Traceback" not in done.stderr and "Exception ignored" not in done.stderr, done.stderr
    assert done.returncode == 141
