"""Real shielded SUMO runs: no collisions, fail-closed events, bad input."""

from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path

import pytest

from sumoshield.errors import ConfigError
from sumoshield.games.solve import InfoModel
from sumoshield.runtime.loop import RunConfig, run
from sumoshield.sim.scenario import DelayMode, Scenario, load_scenario
from sumoshield.sim.session import OthersMode
from tests.conftest import REPO, run_cli


def short(name: str, duration_s: float = 60.0, **overrides: object) -> Scenario:
    scenario = load_scenario(name)
    return dataclasses.replace(scenario, duration_s=duration_s).with_overrides(**overrides)  # type: ignore[arg-type]


@pytest.mark.parametrize("others", [OthersMode.SUMO, OthersMode.STRESS])
@pytest.mark.parametrize("name", ["intersection", "crosswalk"])
def test_shielded_runs_never_collide(name: str, others: OthersMode) -> None:
    duration = 60.0 if name == "intersection" else 90.0
    results = [
        run(RunConfig(short(name, duration, seed=seed), others=others), quiet=True)
        for seed in range(4)
    ]
    assert [r.collisions for r in results] == [0, 0, 0, 0]
    assert [r.empty_allowed_steps for r in results] == [0, 0, 0, 0]
    assert sum(r.interventions for r in results) > 0
    assert all(r.shield_decide_us_mean is not None for r in results)
    # Waiting time: decision steps below 0.1 m/s, times the decision period.
    period = load_scenario(name).decision_period_s
    for r in results:
        steps_waited = r.waited_s / period
        assert steps_waited == pytest.approx(round(steps_waited))
        assert 0 <= steps_waited <= r.steps


def test_unshielded_reckless_ego_collides() -> None:
    results = [
        run(RunConfig(short("intersection", 45.0, seed=seed), shielded=False), quiet=True)
        for seed in range(10)
    ]
    assert sum(r.collisions > 0 for r in results) >= 2
    assert all(r.interventions == 0 for r in results)
    # Arrived: reached the end of the route without a collision.
    for r in results:
        assert r.arrived == (r.ego_travel_time_s is not None and r.collisions == 0)
        assert r.ego_driver == "reckless"
        assert r.waited_s == 0.0  # the reckless agent never stops of its own accord
    hit = next(r for r in results if r.collisions)
    assert hit.collision_records and "ego" in hit.collision_records[0][1:3]


def test_full_state_model_is_safe_too() -> None:
    for seed in range(2):
        r = run(
            RunConfig(short("crosswalk", 90.0, seed=seed), info_model=InfoModel.FULL_STATE),
            quiet=True,
        )
        assert (r.collisions, r.empty_allowed_steps) == (0, 0)


def test_lost_messages_are_counted_and_stay_safe() -> None:
    sc = dataclasses.replace(
        short("intersection", seed=3), delay_mode=DelayMode.DROP, drop_probability=0.3
    )
    r = run(RunConfig(sc), quiet=True)
    assert r.stale_observation_steps > 0
    assert r.collisions == 0


def test_delay_above_the_shields_bound_needs_allow_unsound() -> None:
    sc = short("intersection", delay=3)
    with pytest.raises(
        ConfigError, match=re.escape("above the shield's bound 1; pass --allow-unsound")
    ):
        run(RunConfig(sc, shield_delay=1), quiet=True)
    r = run(RunConfig(sc, shield_delay=1, allow_unsound=True), quiet=True)
    assert r.shield_delay == 1 and r.delay == 3


def test_shield_built_for_other_parameters_is_refused() -> None:
    sc = short("intersection")
    faster = tuple(dataclasses.replace(f, speed_factor_max=1.5) for f in sc.flows)
    with pytest.raises(
        ConfigError, match=re.escape("'vehicle.max_speed_mps' parameter of shield spec")
    ):
        run(RunConfig(dataclasses.replace(sc, flows=faster)), quiet=True)


def test_a_game_spec_that_is_not_a_sumo_shield_is_refused() -> None:
    spec = REPO / "shields" / "paper-gridworld.toml"
    with pytest.raises(ConfigError, match="not a SUMO shield"):
        run(RunConfig(short("intersection"), shield_spec=spec), quiet=True)


def test_run_json_is_the_only_stdout() -> None:
    proc = run_cli("run", "crosswalk", "--seed", "1", "--json")
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout)
    for key in (
        "scenario",
        "delay",
        "seed",
        "shielded",
        "info_model",
        "steps",
        "collisions",
        "interventions",
        "empty_allowed_steps",
        "stale_observation_steps",
        "ego_travel_time_s",
        "min_distance_m",
        "wall_s",
        "shield_decide_us_mean",
    ):
        assert key in result
    assert (result["scenario"], result["delay"], result["seed"]) == ("crosswalk", 2, 1)


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (("run", "nowhere.toml"), "nowhere.toml does not exist"),
        (("run", "--delay", "12"), "'delay_steps' parameter"),
        (("run", "--delay", "3", "--shield-delay", "1"), "--allow-unsound"),
    ],
)
def test_bad_run_input_is_one_line_and_exit_2(
    args: tuple[str, ...], needle: str, tmp_path: Path
) -> None:
    proc = run_cli(*args)
    assert proc.returncode == 2
    assert proc.stdout == ""
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], proc.stderr


def test_reference_shields_run_in_sumo_for_comparison() -> None:
    spec = REPO / "shields" / "paper-intersection.toml"
    with pytest.raises(ConfigError, match="full-state model only"):
        run(RunConfig(short("intersection"), shield_spec=spec), quiet=True)
    r = run(
        RunConfig(short("intersection", seed=1), shield_spec=spec, info_model=InfoModel.FULL_STATE),
        quiet=True,
    )
    assert r.shielded and r.steps > 0 and r.shield_decide_us_mean is not None
