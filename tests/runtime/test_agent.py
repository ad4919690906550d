"""Any controller: the agent protocol, its checks, and ``run --agent`` from outside the package."""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from sumoshield.cli import main
from sumoshield.errors import AgentError
from sumoshield.runtime.agent import (
    ACCELERATE,
    BRAKE,
    KEEP,
    Agent,
    RecklessAgent,
    action_of,
    load_agent,
    nearest_action,
)
from sumoshield.runtime.loop import NullSink, RunConfig, drive
from sumoshield.sim.scenario import RoadUserKind, load_scenario
from sumoshield.sim.snapshot import RoadUser, Snapshot
from tests.conftest import REPO
from tests.sim.fakes import FakeSession, scripted_snapshots

CONTROLLER = textwrap.dedent(
    """
    import math


    class Cautious:
        '''Keeps 8 m/s: an acceleration in m/s², or an action index.'''

        def __init__(self, scenario, value=None):
            self.ego = scenario.ego
            self.value = value

        def propose(self, ego, view):
            if self.value == "raise":
                raise RuntimeError("sensor offline")
            if self.value is not None:
                return self.value
            return 1.5 if ego.speed_mps < 8.0 else -0.2


    def make(scenario):
        return Cautious(scenario)

    def as_index(scenario):
        class Index:
            def propose(self, ego, view):
                return 2 if ego.speed_mps < 8.0 else 1
        return Index()

    def nan(scenario):
        return Cautious(scenario, math.nan)

    def too_hard(scenario):
        return Cautious(scenario, 50.0)

    def index_7(scenario):
        return Cautious(scenario, 7)

    def a_word(scenario):
        return Cautious(scenario, "fast")

    def a_bool(scenario):
        return Cautious(scenario, True)

    def raising(scenario):
        return Cautious(scenario, "raise")

    def no_agent(scenario):
        return 42

    def broken_factory(scenario):
        raise KeyError("no config")
    """
)


@pytest.fixture
def controller_dir(tmp_path: Path) -> Path:
    """A controller module in a folder outside the package."""
    (tmp_path / "my_controller.py").write_text(CONTROLLER)
    return tmp_path


def _ego(speed: float) -> RoadUser:
    return RoadUser("ego", RoadUserKind.VEHICLE, "ego", 0.0, 0.0, 0.0, speed, 5.0, 50.0, 10.0)


def test_actions_and_accelerations_map_onto_the_games_actions() -> None:
    ego = load_scenario("intersection").ego  # decel 4.5, accel 3.0
    assert [action_of(v, ego) for v in (0, 1, 2)] == [BRAKE, KEEP, ACCELERATE]
    assert action_of(-4.5, ego) == BRAKE and action_of(3.0, ego) == ACCELERATE
    assert action_of(0.4, ego) == KEEP and action_of(2.0, ego) == ACCELERATE
    assert nearest_action(1.5, ego) == KEEP  # a tie goes to the slower action
    for bad, why in [
        (math.nan, "not a finite acceleration"),
        (math.inf, "not a finite acceleration"),
        (3.5, "outside the ego's acceleration bounds [-4.5, 3] m/s²"),
        (-5.0, "outside the ego's acceleration bounds"),
        (3, "not an action index (0 D, 1 S, 2 A)"),
        (-1, "not an action index"),
        (True, "a bool, not a number"),
        ("A", "a str, not a number"),
        (None, "a NoneType, not a number"),
    ]:
        with pytest.raises(ValueError, match=re.escape(why)):
            action_of(bad, ego)


def test_the_reckless_agent_is_an_agent() -> None:
    agent = RecklessAgent(13.9)
    assert isinstance(agent, Agent)
    assert [agent.propose(_ego(v), None) for v in (5.0, 13.9, 20.0)] == [ACCELERATE, KEEP, BRAKE]


def test_a_controllers_acceleration_drives_the_loop(controller_dir: Path) -> None:
    scenario = load_scenario("intersection")
    snaps = [Snapshot(round(0.5 * i, 6), _ego(5.0 + i), ()) for i in range(8)]
    sim = FakeSession(scripted_snapshots(snaps), arrive_at_s=3.0)
    agent = load_agent(f"{controller_dir / 'my_controller.py'}:make", scenario)
    drive(RunConfig(scenario, shielded=False, agent=agent), None, sim, NullSink())
    # 1.5 m/s² maps to S (a tie: the slower), -0.2 to S as well; an index is taken as is.
    assert [a for _, a in sim.accelerations] == [0.0] * 6
    sim = FakeSession(scripted_snapshots(snaps), arrive_at_s=3.0)
    agent = load_agent(f"{controller_dir / 'my_controller.py'}:as_index", scenario)
    drive(RunConfig(scenario, shielded=False, agent=agent), None, sim, NullSink())
    assert [a for _, a in sim.accelerations] == [3.0, 3.0, 3.0, 0.0, 0.0, 0.0]


def test_a_controller_from_a_folder_outside_the_package_runs(controller_dir: Path) -> None:
    """As a user runs it: ``uv run sumoshield run --agent`` with the folder on PYTHONPATH."""
    env = {**os.environ, "PYTHONPATH": str(controller_dir)}
    proc = subprocess.run(
        ["uv", "run", "--project", str(REPO), "sumoshield", "run", "intersection",
         "--delay", "0", "--duration", "40", "--agent", "my_controller:make", "--json"],
        capture_output=True, text=True, cwd=controller_dir, env=env, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout)
    assert result["collisions"] == 0 and result["steps"] > 0 and result["shielded"]
    assert result["agent"] == "my_controller:make"


BAD = [
    ("nan", "returned nan at t = 10.1 s: not a finite acceleration"),
    ("too_hard", "returned 50.0 at t = 10.1 s: outside the ego's acceleration bounds [-4.5, 3]"),
    ("index_7", "returned 7 at t = 10.1 s: not an action index (0 D, 1 S, 2 A)"),
    ("a_word", "returned 'fast' at t = 10.1 s: a str, not a number"),
    ("a_bool", "returned True at t = 10.1 s: a bool, not a number"),
    ("raising", "raised RuntimeError at t = 10.1 s: sensor offline"),
]


@pytest.mark.parametrize(("factory", "why"), BAD)
def test_a_bad_controller_ends_the_run_in_one_line(
    factory: str, why: str, controller_dir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = f"{controller_dir / 'my_controller.py'}:{factory}"
    code = main(["run", "intersection", "--delay", "0", "--duration", "20", "--agent", spec])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and err.startswith(f"sumoshield: error: Controller {spec} ")
    assert why in err


@pytest.mark.parametrize(
    ("spec", "why"),
    [
        ("my_controller", "--agent must be MODULE:FACTORY"),
        ("my_controller:missing", "my_controller has no callable 'missing'"),
        ("no_such_module_xyz:make", "importing no_such_module_xyz raised ModuleNotFoundError"),
        ("my_controller:no_agent", "returned 42, which has no propose(ego, view) method"),
        ("my_controller:broken_factory", "raised KeyError: 'no config'"),
    ],
)
def test_a_controller_that_cannot_be_loaded_is_one_line(
    spec: str,
    why: str,
    controller_dir: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    monkeypatch.syspath_prepend(str(controller_dir))
    monkeypatch.delitem(sys.modules, "my_controller", raising=False)
    assert main(["run", "intersection", "--agent", spec]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and why in err, err


def test_sumos_driver_takes_no_controller(controller_dir: Path) -> None:
    with pytest.raises(AgentError, match=re.escape("--agent x.py:y: no file x.py.")):
        load_agent("x.py:y", load_scenario("intersection"))  # no such file
    code = main(["run", "--ego", "sumo", "--agent", f"{controller_dir}/my_controller.py:make"])
    assert code == 2
