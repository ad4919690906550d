"""A run's kept ``run.sumocfg`` replays its traffic in the ``sumo`` binary."""

from __future__ import annotations

import dataclasses
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from sumoshield.runtime.loop import RunConfig, run
from sumoshield.sim.backend import SumoLaunch, sumo_binary
from sumoshield.sim.ids import EGO_ID
from sumoshield.sim.replay import CONFIG_NAME, ROUTES_NAME, sumocfg_xml
from sumoshield.sim.scenario import load_scenario


def departures(tripinfo: Path) -> dict[str, float]:
    """Departure time by road user; not departed yet (``-1``) left out."""
    root = ET.parse(tripinfo).getroot()
    found = {e.get("id", ""): float(e.get("depart", "-1")) for e in root}
    return {uid: t for uid, t in found.items() if t >= 0}


TRIPS = ("--tripinfo-output.write-unfinished", "true")


@pytest.mark.parametrize(("name", "seed"), [("intersection", 5), ("crosswalk", 6)])
def test_kept_sumocfg_replays_the_runs_departures(name: str, seed: int, tmp_path: Path) -> None:
    keep = tmp_path / "keep"
    harness_trips = tmp_path / "out" / "harness.xml"  # its folder is made for it
    config = RunConfig(load_scenario(name).with_overrides(seed=seed))
    launch = SumoLaunch(options=("--tripinfo-output", str(harness_trips), *TRIPS), keep_files=keep)
    result = run(dataclasses.replace(config, sumo=launch), quiet=True)
    # Output options change nothing in the run.
    plain = run(config, quiet=True)
    assert dataclasses.replace(result, wall_s=0.0, shield_decide_us_mean=None) == (
        dataclasses.replace(plain, wall_s=0.0, shield_decide_us_mean=None)
    )
    assert sorted(p.name for p in keep.iterdir()) == [ROUTES_NAME, CONFIG_NAME]  # no .tmp left

    replay_trips = tmp_path / "replay.xml"
    proc = subprocess.run(
        [str(sumo_binary("sumo")), "-c", str(keep / CONFIG_NAME),
         "--tripinfo-output", str(replay_trips), *TRIPS],
        capture_output=True, text=True, check=False, cwd=tmp_path,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    harness, replay = departures(harness_trips), departures(replay_trips)
    assert harness.pop(EGO_ID) == replay.pop(EGO_ID) == config.scenario.ego.depart_s
    # The harness stops at the ego's arrival (the replay at the scenario's end):
    # up to then the same road users departed at the same times.
    end = max(harness.values())
    assert len(harness) >= 5
    assert {u: t for u, t in replay.items() if t <= end} == harness


def test_sumocfg_holds_the_options_as_pairs() -> None:
    text = sumocfg_xml(["--step-length", "0.1", "--net-file", "a & b.net.xml"])
    root = ET.fromstring(text)
    assert [(e.tag, e.get("value")) for e in root] == [
        ("step-length", "0.1"),
        ("net-file", "a & b.net.xml"),
    ]
