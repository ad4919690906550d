"""Scenario loading, validation errors and overrides."""

from __future__ import annotations

import dataclasses
import re
import tomllib
from pathlib import Path
from typing import Any

import pytest

from sumoshield.errors import ConfigError
from sumoshield.sim.files import scenario_path
from sumoshield.sim.scenario import DelayMode, RoadUserKind, load_scenario, parse_scenario


def _raw(name: str = "intersection") -> dict[str, Any]:
    return tomllib.loads(scenario_path(name).read_text(encoding="utf-8"))


def _parse(raw: dict[str, Any]) -> None:
    parse_scenario(raw, Path("intersection.toml"))


def test_bundled_scenarios_load() -> None:
    s = load_scenario("intersection")
    assert s.steps_per_decision == 5
    assert s.delay_mode is DelayMode.FIXED
    assert {f.kind for f in s.flows} == {RoadUserKind.VEHICLE}
    c = load_scenario("crosswalk")
    assert {f.kind for f in c.flows} == {RoadUserKind.PERSON}
    assert c.flows[0].top_speed_mps == pytest.approx(1.39 * 1.3)
    j = load_scenario("junction")
    assert {f.kind for f in j.flows} == {RoadUserKind.VEHICLE, RoadUserKind.PERSON}
    assert j.shield_auto


def test_delay_out_of_range() -> None:
    raw = _raw()
    raw["delay_steps"] = -1
    msg = (
        "The 'delay_steps' parameter of scenario intersection.toml must be an int in "
        "[0, 8]. Got -1 instead."
    )
    with pytest.raises(ConfigError, match=re.escape(msg)):
        _parse(raw)


def test_unknown_key() -> None:
    raw = _raw()
    raw["delay"] = 2
    with pytest.raises(ConfigError, match=re.escape("The 'delay' parameter of scenario")):
        _parse(raw)


def test_unknown_nested_key() -> None:
    raw = _raw()
    raw["flows"][1]["veh_per_hour"] = 3
    with pytest.raises(ConfigError, match=re.escape("'flows[1].veh_per_hour'")):
        _parse(raw)


def test_wrong_type() -> None:
    raw = _raw()
    raw["ego"]["length_m"] = "5"
    msg = (
        "The 'ego.length_m' parameter of scenario intersection.toml must be a float "
        "in (0, 30]. Got '5' instead."
    )
    with pytest.raises(ConfigError, match=re.escape(msg)):
        _parse(raw)


def test_bool_is_not_an_int() -> None:
    raw = _raw()
    raw["seed"] = True
    with pytest.raises(ConfigError, match=re.escape("'seed'")):
        _parse(raw)


def test_decision_period_not_multiple_of_step() -> None:
    raw = _raw()
    raw["decision_period_s"] = 0.25
    raw["step_length_s"] = 0.1
    msg = (
        "The 'decision_period_s' parameter of scenario intersection.toml must be a "
        "whole multiple of step_length_s=0.1. Got 0.25 instead."
    )
    with pytest.raises(ConfigError, match=re.escape(msg)):
        _parse(raw)


def test_loss_assumption_defaults_to_three_and_is_checked() -> None:
    assert load_scenario("intersection").max_consecutive_losses == 3
    raw = _raw()
    raw["max_consecutive_losses"] = 9
    msg = (
        "The 'max_consecutive_losses' parameter of scenario intersection.toml must be an int "
        "in [0, 8]. Got 9 instead."
    )
    with pytest.raises(ConfigError, match=re.escape(msg)):
        _parse(raw)


def test_drop_mode_history_fits_the_largest_shield_delay() -> None:
    """delay 8 + 5 losses in drop mode would ask for a K = 13 shield: refused up front."""
    raw = _raw()
    raw |= {"delay_mode": "drop", "delay_steps": 8, "max_consecutive_losses": 5}
    with pytest.raises(ConfigError, match=r"add up to 13 in drop mode; .* at most 12"):
        _parse(raw)
    source = load_scenario("intersection").source
    raw["max_consecutive_losses"] = 4
    assert parse_scenario(raw, source).max_consecutive_losses == 4
    raw |= {"delay_mode": "fixed", "max_consecutive_losses": 5}
    fixed = parse_scenario(raw, source)
    with pytest.raises(ConfigError, match="add up to 13"):
        fixed.with_overrides(delay_mode=DelayMode.DROP)


def test_missing_network() -> None:
    raw = _raw()
    raw["network"] = "nowhere"
    with pytest.raises(ConfigError, match=re.escape("'network' parameter of scenario")):
        _parse(raw)


def test_bad_enum() -> None:
    raw = _raw()
    raw["delay_mode"] = "sometimes"
    msg = "must be one of 'fixed', 'random', 'drop'. Got 'sometimes' instead."
    with pytest.raises(ConfigError, match=re.escape(msg)):
        _parse(raw)


def test_person_density_key_on_vehicle_flow() -> None:
    raw = _raw()
    raw["flows"][0]["persons_per_h"] = 10.0
    with pytest.raises(ConfigError, match=re.escape("'flows[0].persons_per_h'")):
        _parse(raw)


def test_missing_file() -> None:
    with pytest.raises(ConfigError, match="does not exist"):
        load_scenario(Path("/nonexistent/x.toml"))


def test_an_unknown_name_lists_the_bundled_scenarios() -> None:
    """Issue 22: an unknown scenario name did not say which ones there are."""
    with pytest.raises(ConfigError, match=re.escape(
        "Scenario file intersektion does not exist, and 'intersektion' is not a bundled "
        "scenario (intersection, crosswalk, junction, intersection-following)."
    )):  # fmt: skip
        load_scenario("intersektion")


def test_overrides() -> None:
    s = load_scenario("intersection")
    t = s.with_overrides(delay=3, seed=7, density_scale=0.5)
    assert (t.delay_steps, t.seed) == (3, 7)
    assert t.flows[0].per_h == pytest.approx(s.flows[0].per_h / 2)
    assert s.delay_steps == 2  # the original is untouched
    with pytest.raises(ConfigError, match=re.escape("must be an int in [0, 8]. Got 9")):
        s.with_overrides(delay=9)
    u = s.with_overrides(density_per_h=123.0, density_scale=2.0)  # set, then scaled
    assert {f.per_h for f in u.flows} == {246.0}
    with pytest.raises(ConfigError, match=re.escape(
        "The 'density_per_h' parameter of scenario intersection.toml (override) must be a float "
        "in [0, 20000]. Got 20001.0 instead."
    )):  # fmt: skip
        s.with_overrides(density_per_h=20001.0)


def _write(tmp_path: Path, name: str, old: str, new: str) -> Path:
    text = scenario_path(name).read_text(encoding="utf-8")
    assert old in text
    path = tmp_path / f"{name}-x.toml"
    path.write_text(text.replace(old, new, 1))
    return path


def test_ego_must_depart_within_the_duration() -> None:
    raw = _raw()
    raw["duration_s"] = 120.0
    raw["ego"]["depart_s"] = 500.0
    msg = (
        "The 'ego.depart_s' parameter of scenario intersection.toml must be a float in [0, 120) "
        "(from begin_s, before begin_s + duration_s, or the ego never drives). Got 500.0 instead."
    )
    with pytest.raises(ConfigError, match=re.escape(msg)):
        _parse(raw)
    raw["begin_s"] = 450.0  # 450 + 120 s: it departs within the run
    assert parse_scenario(raw, Path("intersection.toml")).end_s == 570.0
    raw["begin_s"] = 501.0
    with pytest.raises(ConfigError, match=re.escape("must be a float in [501, 621)")):
        _parse(raw)


def test_begin_time_is_sumos(tmp_path: Path) -> None:
    """SUMO starts at begin_s: the ego departs then, not 500 s of empty road later."""
    from sumoshield.runtime.loop import EgoDriver, RunConfig, run

    sc = load_scenario("intersection")
    late = dataclasses.replace(
        sc, begin_s=500.0, duration_s=120.0,
        ego=dataclasses.replace(sc.ego, depart_s=sc.ego.depart_s + 500.0),
    )  # fmt: skip
    from sumoshield.sim.session import SumoSession

    with SumoSession(late) as sim:
        sim.step()
        assert 500.0 < sim.time_s <= 500.2
    r = run(RunConfig(late, shielded=False, ego_driver=EgoDriver.SUMO), quiet=True)
    assert r.arrived and r.steps > 0 and r.road_users_mean > 0


def test_flow_must_begin_within_the_duration() -> None:
    raw = _raw()
    raw["flows"][1]["begin_s"] = 1e4
    with pytest.raises(ConfigError, match=re.escape("The 'flows[1].begin_s' parameter")):
        _parse(raw)


def test_depart_position_within_the_edge(tmp_path: Path) -> None:
    path = _write(tmp_path, "crosswalk", "depart_pos_m = 205.0", "depart_pos_m = 9999.0")
    msg = (
        "The 'flows[0].depart_pos_m' parameter of scenario crosswalk-x.toml must be a float in "
        "[0, 248] (the length of edge 'W2X'). Got 9999.0 instead."
    )
    with pytest.raises(ConfigError, match=re.escape(msg)):
        load_scenario(path)


def test_ego_route_must_be_connected(tmp_path: Path) -> None:
    path = _write(tmp_path, "intersection", 'route = ["S2C", "C2N"]', 'route = ["S2C", "C2E"]')
    msg = (
        "The 'ego.route' parameter of scenario intersection-x.toml must be a connected route in "
        "network intersection.net.xml (edge 'S2C' does not lead to 'C2E'). "
        "Got ['S2C', 'C2E'] instead."
    )
    with pytest.raises(ConfigError, match=re.escape(msg)):
        load_scenario(path)


def test_route_edges_must_exist(tmp_path: Path) -> None:
    path = _write(tmp_path, "intersection", 'route = ["W2C", "C2E"]', 'route = ["W2C", "Q"]')
    with pytest.raises(
        ConfigError, match=re.escape("'flows[0].route' parameter of scenario intersection-x.toml")
    ):
        load_scenario(path)


def test_network_that_is_not_a_network(tmp_path: Path) -> None:
    (tmp_path / "bogus.net.xml").write_text("<notanetwork/>", encoding="utf-8")
    path = _write(tmp_path, "intersection", 'network = "intersection"', 'network = "bogus.net.xml"')
    msg = "Network file (the 'network' of scenario intersection-x.toml) "
    with pytest.raises(ConfigError, match=re.escape(msg) + ".*must be a SUMO .net.xml network"):
        load_scenario(path)


def test_scenario_directory_and_non_utf8(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=re.escape("is a directory; a file is required.")):
        load_scenario(tmp_path)
    bad = tmp_path / "b.toml"
    bad.write_bytes(b"\xff")
    with pytest.raises(ConfigError, match=re.escape(f"Scenario file {bad} is not UTF-8 text")):
        load_scenario(bad)
