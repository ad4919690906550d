"""Real shielded SUMO runs: no collisions, fail-closed events, bad input."""

from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path
from typing import Any

import pytest

from sumoshield.abstraction.binding import ShieldCache
from sumoshield.data import DATA_DIR
from sumoshield.errors import ConfigError
from sumoshield.games.solve import InfoModel
from sumoshield.runtime.agent import RecklessAgent
from sumoshield.runtime.loop import (
    Comparison,
    EgoDriver,
    RunConfig,
    RunResult,
    StepRecord,
    bind,
    comparisons,
    run,
)
from sumoshield.runtime.traffic import TrafficShield
from sumoshield.sim.backend import DEFAULT_LAUNCH, Backend, SumoLaunch
from sumoshield.sim.budget import DelayBudget
from sumoshield.sim.ids import EGO_ID
from sumoshield.sim.scenario import DelayMode, Scenario, load_scenario
from sumoshield.sim.session import OthersMode
from tests.conftest import run_cli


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
    assert hit.collision_records and EGO_ID in hit.collision_records[0][1:3]
    # SUMO's "warn" lets the collided ego drive on to the end of its route: no arrival.
    assert not hit.arrived and hit.ego_travel_time_s is None
    assert all(r.ego_driver == "reckless" and not r.unsound for r in results)


@pytest.mark.parametrize("name", ["intersection", "crosswalk"])
def test_sumo_driver_arrives_and_never_collides(name: str) -> None:
    sc = short(name, 120.0)
    sc = dataclasses.replace(sc, flows=tuple(dataclasses.replace(f, per_h=450.0) for f in sc.flows))
    results = [
        run(RunConfig(sc.with_overrides(seed=seed), ego_driver=EgoDriver.SUMO), quiet=True)
        for seed in range(3)
    ]
    assert [(r.collisions, r.arrived) for r in results] == [(0, True)] * 3
    for r in results:
        assert r.ego_driver == "sumo" and not r.shielded and r.interventions == 0
        assert r.shield_decide_us_mean is None and r.shield_delay is None
        assert (
            r.ego_travel_time_s is not None and round(r.ego_travel_time_s, 1) == r.ego_travel_time_s
        )
        assert 0.0 <= r.waited_s < r.ego_travel_time_s


def test_sumo_driver_runs_are_not_recorded() -> None:
    with pytest.raises(ConfigError, match=re.escape("run it without --record")):
        run(RunConfig(short("intersection"), ego_driver=EgoDriver.SUMO), Steps(), quiet=True)


def test_a_stopped_ego_is_counted_as_waiting() -> None:
    r = run(RunConfig(short("junction", 60.0, seed=1)), quiet=True)
    assert not r.arrived and r.ego_travel_time_s is None
    assert r.waited_s > 0 and r.waited_s == round(r.waited_s, 1)
    assert r.wall_s == round(r.wall_s, 2)


def test_full_state_model_is_safe_too() -> None:
    for seed in range(2):
        r = run(
            RunConfig(short("crosswalk", 90.0, seed=seed), info_model=InfoModel.FULL_STATE),
            quiet=True,
        )
        assert (r.collisions, r.empty_allowed_steps) == (0, 0)


def lossy(name: str, p: float, **overrides: object) -> Scenario:
    return dataclasses.replace(
        short(name, 90.0, **overrides), delay_mode=DelayMode.DROP, drop_probability=p
    )


def test_lost_messages_are_counted_and_stay_safe() -> None:
    sc = dataclasses.replace(lossy("intersection", 0.3, seed=3), duration_s=60.0)
    r = run(RunConfig(sc), quiet=True)
    assert r.stale_observation_steps > 0
    assert r.collisions == 0


@pytest.mark.parametrize("seed", [1, 3])
def test_lost_frames_at_the_crosswalk_never_empty_the_allowed_set(seed: int) -> None:
    r = run(RunConfig(lossy("crosswalk", 0.2, delay=3, seed=seed)), quiet=True)
    assert r.stale_observation_steps > 0
    assert (r.collisions, r.empty_allowed_steps, r.beyond_bound_steps) == (0, 0, 0)


class Steps:
    """A sink that keeps every step."""

    def __init__(self) -> None:
        self.steps: list[StepRecord] = []

    def start(
        self, config: RunConfig, meta: dict[str, Any], shield: Any = None, world: Any = None
    ) -> None:
        pass

    def record(self, step: StepRecord) -> None:
        self.steps.append(step)

    def close(self, result: RunResult) -> None:
        pass


def test_all_frames_lost_sees_nobody_and_fails_closed() -> None:
    sc = lossy("crosswalk", 1.0, delay=3, seed=1)
    horizon = 3 + sc.max_consecutive_losses  # drop mode: k + L
    sink = Steps()
    r = run(RunConfig(sc), sink, quiet=True)
    assert all(s.view is None for s in sink.steps)
    # Nothing known from the horizon on: counted apart from empty allowed sets.
    assert r.beyond_bound_steps == r.steps - horizon > 0
    assert (r.collisions, r.empty_allowed_steps, r.stale_observation_steps) == (0, 0, 0)
    # The shield braked as soon as the reckless ego's speed was no longer allowed.
    first = next(s for s in sink.steps if s.verdict is not None and s.verdict.intervened)
    assert first.applied == 0  # D
    assert sink.steps[-1].snapshot.ego.dist_to_zone_m > 0  # never entered the crossing


def test_a_shield_that_lost_frames_could_empty_is_refused_up_front() -> None:
    spec = DATA_DIR / "shields" / "paper-crosswalk.toml"
    config = RunConfig(
        lossy("crosswalk", 0.2, delay=1), shield_spec=spec, info_model=InfoModel.FULL_STATE
    )
    msg = "an action it allows at observation age 1 can leave none allowed at age 2"
    with pytest.raises(ConfigError, match=re.escape(msg)):
        run(config, quiet=True)


def traffic_shield(sc: Scenario, model: InfoModel, bound: int) -> TrafficShield:
    config = RunConfig(sc, info_model=model, shield_delay=bound)
    shield = bind(config, ShieldCache(), quiet=True, composed=False)
    assert shield is not None
    return TrafficShield(shield)


def test_the_loss_check_covers_the_ages_a_run_below_the_bound_brings() -> None:
    # The full-state crosswalk shield fails the check (at every age); the ego-exact one passes.
    sc = lossy("crosswalk", 0.2, delay=0)
    with pytest.raises(ConfigError, match=re.escape("the run needs ages 0..3 (delay 0 plus")):
        traffic_shield(sc, InfoModel.FULL_STATE, 2)
    shield = traffic_shield(lossy("crosswalk", 0.2, delay=1), InfoModel.EGO_EXACT, 2)
    assert list(shield.budget.ages) == [1, 2, 3, 4] and shield.budget.horizon == 5


def test_delay_above_the_shields_bound_needs_allow_unsound() -> None:
    sc = short("intersection", delay=3)
    with pytest.raises(
        ConfigError, match=re.escape("above the shield's bound 1; pass --allow-unsound")
    ):
        run(RunConfig(sc, shield_delay=1), quiet=True)
    r = run(RunConfig(sc, shield_delay=1, allow_unsound=True), quiet=True)
    assert r.shield_delay == 1 and r.delay == 3 and r.unsound
    assert r.as_json()["unsound"] is True


def test_unsound_runs_say_so_in_the_human_line() -> None:
    proc = run_cli("run", "--delay", "3", "--shield-delay", "1", "--allow-unsound", "--seed", "1")
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.strip().splitlines()
    assert "UNSOUND: injected delay 3 > shield bound 1" in lines[0]
    (row,) = (line for line in lines if "this run: reckless ego, shielded" in line)
    assert re.search(r"(arrived in \d+\.\d s|did not arrive|collided)", row), row
    assert re.search(r"waited \d+\.\d s", row) and re.search(r"wall \d+\.\d\d s", lines[-1])


def test_a_run_is_compared_with_the_two_ways_of_driving_it_is_not() -> None:
    config = RunConfig(short("intersection"))
    sumo, unshielded, shielded = (
        Comparison.SUMO_DRIVER,
        Comparison.RECKLESS_UNSHIELDED,
        Comparison.RECKLESS_SHIELDED,
    )
    assert comparisons(config) == (sumo, unshielded)
    assert comparisons(dataclasses.replace(config, shielded=False)) == (sumo, shielded)
    by_sumo = dataclasses.replace(config, ego_driver=EgoDriver.SUMO)
    assert comparisons(by_sumo) == (unshielded, shielded)
    own = dataclasses.replace(config, agent=RecklessAgent(5.0))  # a controller: no copy of it
    assert comparisons(own) == (sumo, unshielded)
    assert comparisons(dataclasses.replace(own, shielded=False)) == (sumo, unshielded)


def test_a_comparison_runs_in_the_same_traffic_and_writes_nothing(tmp_path: Path) -> None:
    launch = SumoLaunch(Backend.TRACI, options=("--fcd-output", "f.xml"), keep_files=tmp_path)
    sc = dataclasses.replace(short("intersection", seed=4), sumo_options=("--fcd-output", "g"))
    config = RunConfig(sc, info_model=InfoModel.FULL_STATE, shield_delay=3, sumo=launch)
    config = dataclasses.replace(config, shielded=False, agent=RecklessAgent(5.0))
    c = Comparison.RECKLESS_SHIELDED.config(config)
    assert c.shielded and c.ego_driver is EgoDriver.RECKLESS and c.agent is None
    assert c.sumo == DEFAULT_LAUNCH and c.scenario.sumo_options == ()
    assert c.scenario == dataclasses.replace(sc, sumo_options=())  # seed, delay, flows kept
    assert (c.info_model, c.shield_delay) == (InfoModel.FULL_STATE, 3)
    s = Comparison.SUMO_DRIVER.config(config)
    assert s.ego_driver is EgoDriver.SUMO and not s.shielded


def test_shield_built_for_other_parameters_is_refused() -> None:
    sc = short("intersection")
    faster = tuple(dataclasses.replace(f, speed_factor_max=1.5) for f in sc.flows)
    with pytest.raises(
        ConfigError, match=re.escape("'vehicle.max_speed_mps' parameter of shield spec")
    ):
        run(RunConfig(dataclasses.replace(sc, flows=faster)), quiet=True)


def test_a_game_spec_that_is_not_a_sumo_shield_is_refused() -> None:
    spec = DATA_DIR / "shields" / "paper-gridworld.toml"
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
        "ego_driver",
        "arrived",
        "waited_s",
        "unsound",
        "shield_delay",
        "beyond_bound_steps",
    ):
        assert key in result
    assert (result["scenario"], result["delay"], result["seed"]) == ("crosswalk", 2, 1)


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (("run", "nowhere.toml"), "nowhere.toml does not exist"),
        (("run", "--delay", "12"), "'delay_steps' parameter"),
        (("run", "--delay", "3", "--shield-delay", "1"), "--allow-unsound"),
        (("run", "--shield-delay", "99"), "argument --shield-delay: must be an int in [0, 8]"),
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
    spec = DATA_DIR / "shields" / "paper-intersection.toml"
    with pytest.raises(ConfigError, match="full-state model only"):
        run(RunConfig(short("intersection"), shield_spec=spec), quiet=True)
    r = run(
        RunConfig(short("intersection", seed=1), shield_spec=spec, info_model=InfoModel.FULL_STATE),
        quiet=True,
    )
    assert r.shielded and r.steps > 0 and r.shield_decide_us_mean is not None


def test_the_synthesis_horizon_is_worked_out_in_one_place() -> None:
    from sumoshield.sweep.config import GridPoint
    from sumoshield.sweep.driver import prepare_shields
    from sumoshield.sweep.task import RunTask

    sc = dataclasses.replace(lossy("crosswalk", 0.2, delay=2), max_consecutive_losses=2)
    horizon = 2 + 2  # drop mode: k + L
    shield = traffic_shield(sc, InfoModel.EGO_EXACT, 2)
    assert shield.budget is shield.bound.budget and shield.budget.horizon == horizon
    assert shield.budget == RunConfig(sc, shield_delay=2).budget == DelayBudget(2, 2, 2)
    assert all(ks.shield.max_delay >= horizon for ks in shield.kinds.values())
    point = GridPoint("crosswalk", 2, None, 0, True, InfoModel.EGO_EXACT, OthersMode.SUMO)
    [(_, _, solved)] = prepare_shields([RunTask(point, RunConfig(sc))], quiet=True)
    assert solved == horizon
