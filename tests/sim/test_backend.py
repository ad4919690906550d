"""The TraCI path (the ``sumo`` binary as a subprocess) gives libsumo's results.

Both backends drive the same :class:`SumoSession` code; for the same seed they
must make the same run: the same decisions at every step, the same collisions,
interventions and travel time. sumo-gui is the TraCI path with a window; it is
checked only where it fails (no display), so the default tests need no X server.
"""

from __future__ import annotations

import dataclasses
import os
import re
from pathlib import Path
from typing import Any

import pytest

from sumoshield.errors import SimulationError
from sumoshield.runtime.loop import DecisionLog, RunConfig, RunResult, run
from sumoshield.sim.backend import Backend, SumoLaunch, sumo_binary
from sumoshield.sim.geometry import conflict_geometry
from sumoshield.sim.scenario import load_scenario
from sumoshield.sim.session import OthersMode, SumoSession
from tests.conftest import run_cli

TRACI = SumoLaunch(backend=Backend.TRACI)


def _compare(config: RunConfig) -> tuple[RunResult, RunResult]:
    logs = DecisionLog(), DecisionLog()
    a = run(config, logs[0], quiet=True)
    b = run(dataclasses.replace(config, sumo=TRACI), logs[1], quiet=True)
    assert logs[0].steps == logs[1].steps  # every decision, every observation
    return a, b


def _outcome(r: RunResult) -> tuple[Any, ...]:
    return (r.collisions, r.interventions, r.ego_travel_time_s, r.steps, r.empty_allowed_steps,
            r.min_distance_m, r.collision_records)  # fmt: skip


@pytest.mark.parametrize(
    ("name", "seed", "others"),
    [
        ("intersection", 1, OthersMode.SUMO),
        ("crosswalk", 2, OthersMode.SUMO),
        ("intersection", 3, OthersMode.STRESS),
        ("crosswalk", 4, OthersMode.STRESS),
    ],
)
def test_traci_run_equals_libsumo_run(name: str, seed: int, others: OthersMode) -> None:
    config = RunConfig(load_scenario(name).with_overrides(seed=seed), others=others)
    a, b = _compare(config)
    assert _outcome(a) == _outcome(b)
    assert a.steps > 20 and (a.interventions > 0 or a.ego_travel_time_s is not None)


def test_traci_equals_libsumo_when_the_reckless_ego_collides() -> None:
    scenario = load_scenario("intersection").with_overrides(density_scale=3.0)
    for seed in range(10):  # some seed makes the unshielded ego collide (see test_session)
        config = RunConfig(scenario.with_overrides(seed=seed), shielded=False)
        a, b = _compare(config)
        assert _outcome(a) == _outcome(b)
        if a.collisions:
            return
    pytest.fail("no seed in 0..9 made the reckless ego collide")


def test_sumo_driver_through_traci_equals_libsumo() -> None:
    from sumoshield.runtime.loop import EgoDriver

    config = RunConfig(load_scenario("crosswalk"), ego_driver=EgoDriver.SUMO)
    a = run(config, quiet=True)
    b = run(dataclasses.replace(config, sumo=TRACI), quiet=True)
    assert _outcome(a) == _outcome(b) and a.arrived


def test_traci_session_exposes_the_same_api_and_closes_its_sumo() -> None:
    scenario = load_scenario("crosswalk")
    with SumoSession(scenario, launch=TRACI) as sim:
        process = sim.connection.process
        assert process is not None and process.poll() is None
        for _ in range(5):
            sim.step()
        assert sim.api.simulation.getTime() == pytest.approx(0.5)
    assert process.wait(timeout=10) == 0


def test_sumo_that_cannot_start_is_one_error() -> None:
    good = load_scenario("crosswalk")
    bad = dataclasses.replace(good, network=Path("/nonexistent.net.xml"))
    geometry = conflict_geometry(good)
    session = SumoSession(bad, geometry=geometry, launch=TRACI)
    with pytest.raises(SimulationError, match=r"SUMO failed to start: Error: .*nonexistent"):
        session.__enter__()


def test_sumo_gui_without_a_display_is_one_line_and_exit_2(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    if os.environ.get("WAYLAND_DISPLAY"):
        pytest.skip("a display is available")
    proc = run_cli("run", "crosswalk", "--no-shield", "--gui")
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert "SUMO failed to start" in lines[0] and "needs a display" in lines[0]


def test_the_binaries_are_the_ones_next_to_python() -> None:
    assert sumo_binary("sumo").is_file() and sumo_binary("sumo-gui").is_file()
    with pytest.raises(SimulationError, match="neither in eclipse-sumo nor on PATH"):
        sumo_binary("sumo-nonexistent")


def test_sumo_gone_mid_run_is_one_error() -> None:
    with SumoSession(load_scenario("crosswalk"), launch=TRACI) as sim:
        sim.step()
        process = sim.connection.process
        assert process is not None
        process.kill()  # what closing sumo-gui's window does to the connection
        process.wait()
        with pytest.raises(SimulationError, match=re.escape("SUMO stopped at 0.1 s")):
            for _ in range(10):
                sim.step()


@pytest.mark.parametrize("backend", ["libsumo", "traci"])
def test_a_value_sumo_refuses_is_one_line_and_exit_2(backend: str) -> None:
    proc = run_cli(
        "run", "crosswalk", "--no-shield", "--backend", backend, "--sumo-args=--precision abc"
    )
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert lines == [
        "sumoshield: error: SUMO failed to start: Error: While processing option 'precision': "
        "'abc' is not a valid integer."
    ], proc.stderr
