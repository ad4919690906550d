"""Only SUMO options that write something pass through; the harness's own are refused."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from sumoshield.errors import ConfigError
from sumoshield.sim.scenario import load_scenario
from sumoshield.sim.session import sumo_options
from sumoshield.sim.sumo_args import (
    HARNESS_OPTIONS,
    check_pass_through,
    output_paths,
    split_sumo_args,
)
from tests.conftest import run_cli


def test_outputs_devices_and_logs_pass_through(tmp_path: Path) -> None:
    fcd = str(tmp_path / "fcd.xml")
    tokens = split_sumo_args(
        f"--fcd-output {fcd} --fcd-output.geo --tripinfo-output=trips.xml "
        "--tripinfo-output.write-unfinished true --device.ssm.probability 1 "
        "--emission-output em.xml --netstate-dump edges.xml --precision 4",
        "--sumo-args",
    )
    assert tokens[:3] == ("--fcd-output", fcd, "--fcd-output.geo")
    assert output_paths(tokens) == [Path(fcd), Path("trips.xml"), Path("em.xml"), Path("edges.xml")]


def test_every_option_the_harness_sets_is_refused(tmp_path: Path) -> None:
    options = sumo_options(load_scenario("intersection"), tmp_path / "r.rou.xml")
    names = {t[2:] for t in options if t.startswith("--")}
    assert names <= HARNESS_OPTIONS  # derived once: sumo_options writes nothing unlisted
    for name in names:
        with pytest.raises(ConfigError, match=re.escape(f"--{name} in the --sumo-args is set by")):
            check_pass_through([f"--{name}", "1"], "--sumo-args")


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            "--step-length 0.2",
            "SUMO option --step-length in the --sumo-args is set by the harness (the shield is "
            "sound for its settings) and cannot be passed through; allowed are only output options",
        ),
        (
            "--collision.action=remove",
            "SUMO option --collision.action in the --sumo-args is set by",
        ),
        ("-e 10", "SUMO option -e in the --sumo-args is set by the harness"),
        (
            "--scale 2",
            "SUMO option --scale in the --sumo-args is not passed through (it may change",
        ),
        ("--additional-files a.add.xml", "--additional-files in the --sumo-args is set by"),
        ("--lateral-resolution 0.8", "--lateral-resolution in the --sumo-args is not passed"),
        ("fcd.xml", "must be SUMO options (--name value). Got 'fcd.xml' where an option belongs"),
        ("--fcd-output 'x", "cannot be split into options (No closing quotation)"),
        # Issue 22: an output option without its file ran and wrote a file named `true`.
        (
            "--fcd-output",
            "SUMO option --fcd-output in the --sumo-args needs a file name (e.g. --fcd-output "
            "fcd.xml); alone, SUMO would write a file named 'true'.",
        ),
        (
            "--tripinfo-output --fcd-output.geo",
            "SUMO option --tripinfo-output in the --sumo-args needs a file name",
        ),
        (
            "--device.ssm.probability",
            "SUMO option --device.ssm.probability in the --sumo-args needs a value (SUMO's "
            "type: FLOAT).",
        ),
        # Issue 22: an option SUMO does not have is not one "that may change the traffic".
        (
            "--bogus-opt 3",
            "SUMO has no option --bogus-opt (in the --sumo-args): `sumo --help` lists them",
        ),
        (
            "--fcd-outptu x.xml",
            "SUMO has no option --fcd-outptu (in the --sumo-args): `sumo "
            "--help` lists them; did you mean --fcd-output",
        ),
    ],
)
def test_refused_options_are_named(text: str, message: str) -> None:
    with pytest.raises(ConfigError, match=re.escape(message)):
        split_sumo_args(text, "--sumo-args")


def test_an_output_that_cannot_be_written_is_refused_up_front(tmp_path: Path) -> None:
    (tmp_path / "file").write_text("x", encoding="utf-8")
    with pytest.raises(ConfigError, match=re.escape("SUMO output --fcd-output ")):
        check_pass_through(["--fcd-output", str(tmp_path / "file" / "fcd.xml")], "--sumo-args")


def test_scenario_sumo_table(tmp_path: Path) -> None:
    text = load_scenario("crosswalk").source.read_text(encoding="utf-8")
    path = tmp_path / "mine.toml"
    network = load_scenario("crosswalk").network
    text = text.replace('network = "crosswalk"', f'network = "{network}"')
    path.write_text(text + '\n[sumo]\noptions = ["--fcd-output", "fcd.xml"]\n', encoding="utf-8")
    assert load_scenario(path).sumo_options == ("--fcd-output", "fcd.xml")
    path.write_text(text + '\n[sumo]\noptions = ["--seed", "3"]\n', encoding="utf-8")
    with pytest.raises(
        ConfigError, match=re.escape("--seed in the 'sumo.options' parameter of scenario mine.toml")
    ):
        load_scenario(path)
    path.write_text(text + '\n[sumo]\nopts = ["--fcd-output", "x"]\n', encoding="utf-8")
    with pytest.raises(ConfigError, match=re.escape("'sumo.opts' parameter of scenario mine.toml")):
        load_scenario(path)
    path.write_text(text + "\n[sumo]\noptions = 3\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=re.escape("must be a list of strings")):
        load_scenario(path)


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (("--sumo-args=--time-to-teleport 300",), "--time-to-teleport in the --sumo-args is set"),
        (("--gui-delay", "50"), "--gui-delay is sumo-gui's delay; it needs --gui"),
        (("--gui", "--backend", "traci"), "argument --backend: not allowed with argument --gui"),
        (("--keep-sumo-files", "README.md"), "--keep-sumo-files folder README.md needs"),
    ],
)
def test_bad_sumo_flags_are_one_line_and_exit_2(args: tuple[str, ...], needle: str) -> None:
    proc = run_cli("run", "crosswalk", *args)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], proc.stderr


def test_sweeps_refuse_scenarios_with_sumo_options(tmp_path: Path) -> None:
    from sumoshield.sweep.config import load_sweep

    base = load_scenario("crosswalk")
    text = base.source.read_text(encoding="utf-8")
    text = text.replace('network = "crosswalk"', f'network = "{base.network}"')
    (tmp_path / "mine.toml").write_text(
        text + '\n[sumo]\noptions = ["--fcd-output", "fcd.xml"]\n', encoding="utf-8"
    )
    sweep = tmp_path / "sweep.toml"
    sweep.write_text('scenarios = ["mine.toml"]\ndelay_steps = [0]\nseeds = 1\n', encoding="utf-8")
    with pytest.raises(
        ConfigError, match=re.escape("names 'mine.toml', whose [sumo] options would make every run")
    ):
        load_sweep(sweep)


def test_sumo_args_value_may_start_with_a_dash(tmp_path: Path) -> None:
    fcd = tmp_path / "out" / "fcd.xml"
    proc = run_cli("run", "crosswalk", "--no-shield", "--sumo-args", f"--fcd-output={fcd}")
    assert proc.returncode == 0, proc.stderr
    assert fcd.stat().st_size > 0


def test_the_option_table_is_sumos() -> None:
    """Names and types come from the sumo binary itself (``--save-template``)."""
    from sumoshield.sim.sumo_args import sumo_option_types

    types = sumo_option_types()
    assert types["fcd-output"] == "FILE" and types["fcd-output.geo"] == "BOOL"
    assert types["n"] == types["net-file"] == "FILE"  # synonyms too
    assert check_pass_through(["--fcd-output.geo", "--precision", "4"], "x") == (
        "--fcd-output.geo", "--precision", "4",
    )  # fmt: skip
    assert sumo_option_types("/nonexistent/sumo") == {}  # no binary: names go unchecked


def test_a_missing_sumo_output_folder_names_folder_and_file(tmp_path: Path) -> None:
    """Issue 22: "The folder of SUMO output /proc/nope/fcd.xml /proc/nope cannot be created"."""
    out = run_cli("run", "intersection", "--duration", "12", "--sumo-args",
                  "--fcd-output /proc/nope/fcd.xml")  # fmt: skip
    assert out.returncode == 2
    assert out.stderr == (
        "sumoshield: error: The SUMO output --fcd-output /proc/nope/fcd.xml cannot be "
        "written (in /proc: No such file or directory). (It is in the --sumo-args.)\n"
    )
