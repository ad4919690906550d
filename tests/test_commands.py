"""``run``'s human summary (issue 22: a first run that explains itself) and its comparison."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import pytest

from sumoshield.cli import main
from sumoshield.commands import ComparisonRun, describe
from sumoshield.runtime.loop import Comparison, RunResult
from sumoshield.sim.backend import DEFAULT_LAUNCH

SHIELDED = RunResult(
    scenario="intersection",
    delay=2,
    seed=0,
    shielded=True,
    info_model="ego-exact",
    others="sumo",
    ego_driver="reckless",
    shield_delay=2,
    unsound=False,
    assumptions=None,
    steps=72,
    collisions=0,
    interventions=3,
    empty_allowed_steps=0,
    stale_observation_steps=0,
    beyond_bound_steps=0,
    arrived=True,
    ego_travel_time_s=36.0,
    waited_s=0.0,
    min_distance_m=18.106,
    wall_s=0.68,
    shield_decide_us_mean=1431.0,
    road_users_mean=3.0,
)
RECKLESS = dataclasses.replace(
    SHIELDED,
    shielded=False,
    shield_delay=None,
    steps=40,
    collisions=1,
    interventions=0,
    arrived=False,
    ego_travel_time_s=None,
    min_distance_m=2.5,
    wall_s=0.05,
    shield_decide_us_mean=None,
    collision_records=((20.5, "ego", "W2E.3", "collision"),),
)
SUMO = dataclasses.replace(
    RECKLESS,
    ego_driver="sumo",
    steps=84,
    collisions=0,
    arrived=True,
    ego_travel_time_s=41.9,
    waited_s=2.5,
    min_distance_m=6.215,
    wall_s=0.07,
    collision_records=(),
)
NOTE = (
    "  min distance: from the ego's front to the nearest other road user's front (a walker's "
    "centre), each decision step"
)


def test_a_shielded_run_says_what_it_was_and_what_the_others_did() -> None:
    lines = describe(
        SHIELDED,
        0.5,
        "SUMO's drivers",
        [
            ComparisonRun(Comparison.SUMO_DRIVER, SUMO),
            ComparisonRun(Comparison.RECKLESS_UNSHIELDED, RECKLESS),
        ],
    )
    assert lines == [
        "intersection: shielded, seed 0, others: SUMO's drivers",
        "  delay 2 decision steps = 1.0 s (ego-exact: the shield sees the others that late, "
        "the ego at once)",
        "  72 decision steps, 3 interventions (the shield overrode the reckless ego),",
        "  0 empty allowed sets (no action safe: fail-safe), 0 stale steps (observations older "
        "than the delay)",
        "  in the same traffic (seed 0):",
        "    this run: reckless ego, shielded  0 collisions, arrived in 36.0 s, waited 0.0 s, "
        "min distance 18.106 m",
        "    SUMO's own driver                 0 collisions, arrived in 41.9 s, waited 2.5 s, "
        "min distance 6.215 m",
        "    reckless ego, unshielded          1 collision, collided with W2E.3 at t = 20.5 s, "
        "waited 0.0 s, min distance 2.500 m",
        NOTE,
        "  wall 0.68 s, shield decision 1431 us per step; the comparison 0.12 s more",
    ]


def test_an_unshielded_run_is_compared_with_the_shielded_one() -> None:
    refused = ComparisonRun(Comparison.RECKLESS_SHIELDED, None, "The shield cannot be bound.")
    hit = dataclasses.replace(RECKLESS, collision_records=((20.5, "N2S.1", "ego", "collision"),))
    lines = describe(
        hit, 0.25, "stress walkers", [ComparisonRun(Comparison.SUMO_DRIVER, SUMO), refused]
    )
    assert lines[:3] == [
        "intersection: UNSHIELDED, seed 0, others: stress walkers",
        "  delay 2 decision steps = 0.5 s (unused: the reckless ego looks at no one)",
        "  40 decision steps, no shield",
    ]
    assert lines[4] == (
        "    this run: reckless ego, unshielded  1 collision, collided with N2S.1 at t = 20.5 s, "
        "waited 0.0 s, min distance 2.500 m"
    )
    assert lines[5].startswith("    SUMO's own driver")
    assert lines[6] == (
        "    reckless ego, shielded              not run: The shield cannot be bound."
    )
    assert lines[-1] == "  wall 0.05 s; the comparison 0.07 s more"  # only what ran


def test_sumo_s_driver_has_no_delay_and_is_compared_with_both_reckless_runs() -> None:
    lines = describe(
        SUMO,
        0.5,
        "SUMO's drivers and walkers",
        [
            ComparisonRun(Comparison.RECKLESS_UNSHIELDED, RECKLESS),
            ComparisonRun(Comparison.RECKLESS_SHIELDED, SHIELDED),
        ],
    )
    assert lines[0] == (
        "intersection: SUMO's own driver (unshielded), seed 0, others: SUMO's drivers and walkers"
    )
    assert (
        lines[1] == "  perfect information: SUMO's driver sees every road user at once (no delay)"
    )
    labels = [line[4:].split("  ")[0] for line in lines[4:7]]
    assert labels == ["this run: SUMO's own driver", "reckless ego, unshielded",
                      "reckless ego, shielded"]  # fmt: skip
    assert "delay" not in " ".join(lines[2:])


def test_without_a_comparison_the_outcome_stands_alone() -> None:
    one_step = dataclasses.replace(SHIELDED, delay=1, beyond_bound_steps=4, shield_delay=3)
    lines = describe(one_step, 0.5, "SUMO's drivers")
    assert lines[1] == (
        "  delay 1 decision step = 0.5 s (ego-exact: the shield sees the others that late, "
        "the ego at once), shield solved for up to 3"
    )
    assert lines[3].endswith(", 4 steps beyond the loss bound (nothing known)")
    assert lines[4:] == [
        "  outcome:",
        "    this run: reckless ego, shielded  0 collisions, arrived in 36.0 s, waited 0.0 s, "
        "min distance 18.106 m",
        NOTE,
        "  wall 0.68 s, shield decision 1431 us per step",
    ]


def test_a_real_first_run_is_compared_unrecorded_in_libsumo(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """The CLI runs the two comparisons after the run, with no sink (no recording, no
    viewer) and nothing passed to SUMO (the run's output files are not overwritten)."""
    import sumoshield.runtime.loop as loop

    calls: list[tuple[Any, Any]] = []
    real_run = loop.run

    def spy(config: Any, sink: Any = None, **kwargs: Any) -> RunResult:
        calls.append((config, sink))
        return real_run(config, sink, **kwargs)

    monkeypatch.setattr(loop, "run", spy)
    rrd, fcd = tmp_path / "first.rrd", tmp_path / "fcd.xml"
    argv = ["run", "intersection", "--duration", "20", "--record", str(rrd)]
    code = main([*argv, "--sumo-args", f"--fcd-output {fcd}"])
    out = capsys.readouterr().out.splitlines()
    assert code == 0
    assert out[4] == "  in the same traffic (seed 0):"
    assert out[5].startswith("    this run: reckless ego, shielded  0 collisions")
    assert out[6].startswith("    SUMO's own driver")
    assert out[7].startswith("    reckless ego, unshielded")
    assert "; the comparison " in out[-1]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fcd.xml", "first.rrd"]
    (main_run, main_sink), *others = calls
    assert main_sink is not None and main_run.sumo.options
    assert [(c.ego_driver.value, c.shielded) for c, _ in others] == [
        ("sumo", False),
        ("reckless", False),
    ]
    for config, sink in others:
        assert sink is None and config.sumo == DEFAULT_LAUNCH
        assert config.scenario.sumo_options == () and config.agent is None


def test_json_is_unchanged_unless_a_comparison_is_asked_for(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["run", "intersection", "--duration", "20", "--json"]) == 0
    plain = json.loads(capsys.readouterr().out)
    assert "comparison" not in plain
    assert main(["run", "intersection", "--duration", "20", "--json", "--compare"]) == 0
    both = json.loads(capsys.readouterr().out)
    assert set(both) - set(plain) == {"comparison"}
    assert set(both["comparison"]) == {"sumo_driver", "reckless_unshielded"}
    assert both["comparison"]["sumo_driver"]["ego_driver"] == "sumo"
    assert both["comparison"]["reckless_unshielded"]["shielded"] is False
    assert set(both["comparison"]["sumo_driver"]) == set(plain)
