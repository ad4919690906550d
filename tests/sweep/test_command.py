"""``sumoshield sweep``: exit status, interruption and resume, recordings."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from sumoshield.cli import main
from sumoshield.data import DATA_DIR
from sumoshield.sweep.driver import SweepOutcome
from sumoshield.sweep.store import ResultStore
from tests.conftest import REPO
from tests.sweep.conftest import SMOKE, comparable


def test_config_error_is_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text('scenarios = ["crosswalk"]\ndelay_steps = [0]\nseed = 3\n', encoding="utf-8")
    assert main(["sweep", str(bad), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err == (
        "sumoshield: error: The 'seed' parameter of sweep bad.toml is unknown. Allowed "
        "parameters here: scenarios, delay_steps, density_per_h, seeds, shielded, "
        "info_models, others, ego_drivers.\n"
    )


def test_failed_run_exit_1(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    text = (DATA_DIR / "scenarios" / "crosswalk.toml").read_text(encoding="utf-8")
    (tmp_path / "fast-ego.toml").write_text(
        text.replace("max_speed_mps = 1.39", "max_speed_mps = 1.6"), encoding="utf-8"
    )
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(
        'scenarios = ["fast-ego.toml"]\ndelay_steps = 0\nshielded = true\n', encoding="utf-8"
    )
    code = main(
        ["sweep", str(sweep), "--workers", "1", "--out", str(tmp_path / "o"), "--no-progress"]
    )
    assert code == 1
    captured = capsys.readouterr()
    assert "1 failed" in captured.out
    assert re.search(r"run fast-ego_d0_\S+ failed: ConfigError: ", captured.err)


def test_interrupt_then_rerun_finishes_the_rest(
    smoke_one_worker: tuple[Path, SweepOutcome], tmp_path: Path, shield_cache: Path
) -> None:
    out = tmp_path / "out"
    cmd = [
        sys.executable,
        "-m",
        "sumoshield.cli",
        "sweep",
        str(SMOKE),
        "--workers",
        "1",
        "--out",
        str(out),
    ]
    env = {**os.environ, "SUMOSHIELD_CACHE": str(shield_cache)}
    proc = subprocess.Popen(
        cmd,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=REPO,
        # A suite started as a background job (no job control) inherits SIGINT ignored,
        # and so would the sweep, which then never sees the Ctrl-C below.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    store = ResultStore(out)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None:
        if store.runs_dir.is_dir() and any(store.runs_dir.glob("*.parquet")):
            break  # interrupt at the first finished run (on a busy machine the rest
            # may finish before the signal is delivered if it waits longer)
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)  # Ctrl-C
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "run the same command again" in err
    first = store.read().num_rows
    assert 1 <= first < 8
    assert not list(store.runs_dir.glob(".*"))

    rerun = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=REPO, timeout=120)
    assert rerun.returncode == 0, rerun.stderr
    assert f"8 runs in the sweep: {8 - first} ran in " in rerun.stdout
    assert f"{first} were already done" in rerun.stdout
    rows = store.read().to_pandas()
    assert len(rows) == 8
    pd.testing.assert_frame_equal(comparable(rows), comparable(smoke_one_worker[1].rows))
    # A third time: nothing left to do.
    again = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=REPO, timeout=120)
    assert again.returncode == 0
    assert "8 runs in the sweep: 0 ran in " in again.stdout


def test_record_interventions_keeps_recordings_by_coordinates(tmp_path: Path) -> None:
    pytest.importorskip("sumoshield.record")
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(
        'scenarios = ["crosswalk"]\ndelay_steps = 1\ndensity_per_h = [900]\n', encoding="utf-8"
    )
    out = tmp_path / "out"
    code = main(
        [
            "sweep",
            str(sweep),
            "--workers",
            "2",
            "--out",
            str(out),
            "--no-progress",
            "--record-interventions",
        ]
    )
    assert code == 0
    rows = ResultStore(out).read().to_pandas().set_index("key")
    kept = {p.stem for p in (out / "recordings").glob("*.rrd")}
    wanted = {k for k, r in rows.iterrows() if r["interventions"] > 0 or r["collisions"] > 0}
    assert kept == wanted
    assert "crosswalk_d1_rho900_s0_shielded_ego-exact_sumo" in kept
    for key in kept:
        assert rows.loc[key, "recording"] == str((out / "recordings" / f"{key}.rrd").resolve())
    assert not list((out / "recordings" / ".partial").glob("*"))


def test_sweep_with_sumo_driver_then_plot(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # SUMO's driver model itself lands with the permissiveness issue; here its runs
    # go through the sweep's plumbing (one per seed, used as the reference).
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(
        'scenarios = ["crosswalk"]\ndelay_steps = [0, 1]\ndensity_per_h = [150, 150.0000001]\n'
        'seeds = 2\nshielded = [true]\nego_drivers = ["reckless", "sumo"]\n',
        encoding="utf-8",
    )
    out = tmp_path / "o"
    assert main(["sweep", str(sweep), "--workers", "1", "--out", str(out), "--no-progress"]) == 0
    rows = ResultStore(out).read().to_pandas()
    assert len(rows) == 2 * 2 * 2 + 2 * 2  # every run stored: near-equal densities kept apart
    assert sorted(rows["ego_driver"].unique()) == ["reckless", "sumo"]
    assert rows["arrived"].notna().all() and (rows["waited_s"] >= 0).all()
    summary = pd.read_csv(out / "summary.csv")
    shielded = summary[summary["ego_driver"] == "reckless"]
    assert shielded["sumo_arrived_rate"].notna().all()
    assert not (out / "summary.rrd").exists()
    figures = sorted(p.name for p in (out / "figures").iterdir())
    assert figures == ["crosswalk-ego-exact.png", "crosswalk-ego-exact.svg"]
    capsys.readouterr()

    # A junk part: reported, set aside, its absence not fatal; plot rewrites the outputs.
    (out / "runs" / "junk.parquet").write_bytes(b"12345")
    (out / "summary.csv").unlink()
    assert main(["plot", str(out)]) == 0
    captured = capsys.readouterr()
    assert "unreadable result part junk.parquet moved to" in captured.err
    assert (out / "unreadable" / "junk.parquet").is_file()
    assert (out / "summary.csv").is_file()
    # The time is plot's own, said so; the runs are read, not rerun (issue 22).
    assert re.fullmatch(
        rf"read the 12 stored runs of {re.escape(str(out))} \(nothing rerun\); wrote "
        rf"{re.escape(str(out))}/summary.csv \(\d+ rows\) and 2 figures in "
        rf"{re.escape(str(out))}/figures; plotting took \d+\.\d s",
        captured.out.splitlines()[0],
    )


def test_plot_of_a_folder_without_runs_is_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["plot", str(tmp_path)]) == 2
    assert capsys.readouterr().err == (
        f"sumoshield: error: {tmp_path} is not a sweep output folder (no {tmp_path}/runs).\n"
    )
