"""A run's delay budget: one value for the injected delay, the bound and the horizon."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import pytest

from sumoshield.errors import ConfigError
from sumoshield.shield.artifact import MAX_HORIZON
from sumoshield.sim.budget import MAX_DELAY_STEPS, DelayBudget
from sumoshield.sim.scenario import DelayMode, Scenario, load_scenario
from tests.conftest import run_cli


def drop(losses: int, delay: int = 2) -> Scenario:
    sc = load_scenario("intersection").with_overrides(delay=delay, delay_mode=DelayMode.DROP)
    return dataclasses.replace(sc, max_consecutive_losses=losses)


def test_the_derived_facts() -> None:
    sound = DelayBudget(injected=1, bound=3, losses=2)
    assert (sound.horizon, sound.unsound, list(sound.ages)) == (5, False, [1, 2, 3])
    assert [sound.read_age(a) for a in (1, 4, 6)] == [1, 4, 6]
    unsound = DelayBudget(injected=3, bound=1, losses=0)
    assert (unsound.horizon, unsound.unsound, list(unsound.ages)) == (1, True, [1])
    # An unsound shield reads older observations at its bound.
    assert [unsound.read_age(a) for a in (0, 1, 3)] == [0, 1, 1]


def test_losses_count_in_drop_mode_only() -> None:
    assert [m.counted_losses(3) for m in DelayMode] == [0, 0, 3]
    fixed = load_scenario("intersection").with_overrides(delay=2)
    assert DelayBudget.of(fixed) == DelayBudget(2, 2, 0)
    assert DelayBudget.of(drop(3)) == DelayBudget(2, 2, 3)
    assert DelayBudget.of(drop(3), 4) == DelayBudget(2, 4, 3)


def test_the_bound_has_the_delays_range() -> None:
    msg = (
        f"The 'shield_delay' parameter of the run (--shield-delay) must be an int in "
        f"[0, {MAX_DELAY_STEPS}]. Got 9 instead."
    )
    with pytest.raises(ConfigError, match=re.escape(msg)):
        DelayBudget.of(drop(0), 9)
    with pytest.raises(ConfigError, match=re.escape("Got True instead")):
        DelayBudget.of(drop(0), True)


def test_an_unsound_run_needs_allow_unsound() -> None:
    sc = load_scenario("intersection").with_overrides(delay=3)
    msg = (
        "The 'delay_steps' parameter of scenario intersection.toml is 3, above the shield's "
        "bound 1; pass --allow-unsound to run it anyway."
    )
    with pytest.raises(ConfigError, match=re.escape(msg)):
        DelayBudget.of(sc, 1, allow_unsound=False)
    assert DelayBudget.of(sc, 1, allow_unsound=True).unsound


def test_a_bound_whose_horizon_exceeds_the_largest_shield_is_refused() -> None:
    """--shield-delay 8 with 5 losses in drop mode would ask for a K = 13 shield."""
    assert DelayBudget.of(drop(5), MAX_HORIZON - 5).horizon == MAX_HORIZON
    msg = (
        "The 'shield_delay' (8) and 'max_consecutive_losses' (5) parameters of the run "
        "(--shield-delay) and scenario intersection.toml add up to 13 in drop mode; they "
        f"must add up to at most {MAX_HORIZON}, the largest delay a shield is solved for."
    )
    with pytest.raises(ConfigError, match=re.escape(msg)):
        DelayBudget.of(drop(5), 8)


def test_the_cli_refuses_it_in_one_line_before_any_synthesis(tmp_path: Path) -> None:
    source = load_scenario("intersection").source.read_text(encoding="utf-8")
    text = source.replace('delay_mode = "fixed"', 'delay_mode = "drop"\nmax_consecutive_losses = 5')
    assert text != source
    path = tmp_path / "drop5.toml"
    path.write_text(text, encoding="utf-8")
    for model in ("ego-exact", "full-state"):
        proc = run_cli(
            "run", str(path), "--shield-delay", "8", "--info-model", model, "--no-compare"
        )
        assert proc.returncode == 2, proc.stderr
        assert proc.stderr.count("\n") == 1 and "synthesising" not in proc.stderr
        assert "add up to 13 in drop mode" in proc.stderr
