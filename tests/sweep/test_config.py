"""Sweep files: the grid they define and their validation errors."""

from __future__ import annotations

import dataclasses
import itertools
import re
from pathlib import Path

import pytest

from sumoshield.data import DATA_DIR
from sumoshield.errors import ConfigError
from sumoshield.games.solve import InfoModel
from sumoshield.runtime.loop import EgoDriver
from sumoshield.sim.session import OthersMode
from sumoshield.sweep.config import GridPoint, load_sweep, point_scenario


def _write(tmp_path: Path, text: str, name: str = "s.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_bundled_sweeps_load_and_sizes() -> None:
    smoke = load_sweep(DATA_DIR / "scenarios" / "sweep-smoke.toml")
    assert 1 <= len(smoke.points()) <= 16
    big = load_sweep(DATA_DIR / "scenarios" / "sweep-delay-density.toml")
    points = big.points()
    assert len(points) >= 1000
    assert {p.scenario for p in points} == {"intersection", "crosswalk"}
    assert len({p.key for p in points}) == len(points)


def test_grid_is_the_product_and_groups_shields(tmp_path: Path) -> None:
    path = _write(
        tmp_path,
        'scenarios = ["crosswalk"]\ndelay_steps = [0, 1]\ndensity_per_h = [300, 600]\n'
        'seeds = [4, 9]\ninfo_models = ["ego-exact", "full-state"]\n',
    )
    points = load_sweep(path).points()
    assert len(points) == 2 * 2 * 2 * 2 * 2  # delays x densities x seeds x shielded x models
    # Runs sharing a shield (model, delay) are adjacent: each changes 3 times in order.
    combos = [(p.info_model, p.delay) for p in points]
    changes = sum(a != b for a, b in itertools.pairwise(combos))
    assert changes == 3
    assert {p.seed for p in points} == {4, 9}
    assert points[0].key == "crosswalk_d0_rho300_s4_shielded_ego-exact_sumo"


def test_point_scenario_applies_delay_seed_density() -> None:
    sweep = load_sweep(DATA_DIR / "scenarios" / "sweep-smoke.toml")
    base = sweep.scenario("crosswalk")
    p = GridPoint("crosswalk", 2, 123.0, 7, True, InfoModel.EGO_EXACT, OthersMode.SUMO)
    sc = point_scenario(base, p)
    assert (sc.delay_steps, sc.seed) == (2, 7)
    assert {f.per_h for f in sc.flows} == {123.0}
    same = point_scenario(base, GridPoint("crosswalk", 0, None, 0, True, p.info_model, p.others))
    assert [f.per_h for f in same.flows] == [f.per_h for f in base.flows]


def test_density_table_per_scenario(tmp_path: Path) -> None:
    path = _write(
        tmp_path,
        'scenarios = ["intersection", "crosswalk"]\ndelay_steps = 0\nshielded = false\n'
        "[density_per_h]\nintersection = [900, 1800]\n",
    )
    sweep = load_sweep(path)
    assert sweep.density_per_h == {"intersection": (900.0, 1800.0), "crosswalk": (None,)}
    assert len(sweep.points()) == 3


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            'scenarios = ["crosswalk"]\ndelay_steps = [0]\ndelays = [1]\n',
            "The 'delays' parameter of sweep s.toml is unknown. Allowed parameters here: "
            "scenarios, delay_steps, density_per_h, seeds, shielded, info_models, others, "
            "ego_drivers.",
        ),
        (
            'scenarios = ["crosswalk"]\ndelay_steps = [0, 9]\n',
            "The 'delay_steps' parameter of sweep s.toml must be a list of ints in [0, 8]. "
            "Got [0, 9] instead.",
        ),
        (
            'scenarios = ["crosswalk"]\n',
            "The 'delay_steps' parameter of sweep s.toml is missing.",
        ),
        (
            'scenarios = ["crosswalk"]\ndelay_steps = 0\nseeds = 0\n',
            "The 'seeds' parameter of sweep s.toml must be a count in [1, 100000] or a list "
            "of seeds. Got 0 instead.",
        ),
        (
            'scenarios = ["crosswalk"]\ndelay_steps = 0\nseeds = [1, 1]\n',
            "The 'seeds' parameter of sweep s.toml must be a list without repeats. "
            "Got [1, 1] instead.",
        ),
        (
            'scenarios = ["crosswalk"]\ndelay_steps = 0\ninfo_models = ["psychic"]\n',
            "The 'info_models' parameter of sweep s.toml must be a list of full-state, "
            "ego-exact. Got ['psychic'] instead.",
        ),
        (
            'scenarios = ["crosswalk"]\ndelay_steps = 0\nshielded = "yes"\n',
            "The 'shielded' parameter of sweep s.toml must be true, false or a list of them. "
            "Got 'yes' instead.",
        ),
        (
            'scenarios = ["nowhere"]\ndelay_steps = 0\n',
            "The 'scenarios' parameter of sweep s.toml names 'nowhere', which is neither a "
            "bundled scenario (intersection, crosswalk, junction, intersection-following) "
            "nor a file.",
        ),
        (
            'scenarios = ["crosswalk"]\ndelay_steps = 0\n[density_per_h]\nroundabout = [1]\n',
            "The 'density_per_h.roundabout' parameter of sweep s.toml is unknown. "
            "Allowed parameters here: crosswalk.",
        ),
        (
            'scenarios = ["crosswalk"]\ndelay_steps = 0\ndensity_per_h = [-5]\n',
            "The 'density_per_h' parameter of sweep s.toml must be a list of numbers in "
            "[0, 20000] (road users per hour per direction), or a table of such lists keyed "
            "by scenario name. Got [-5] instead.",
        ),
        (
            'scenarios = ["crosswalk"]\ndelay_steps = 0\nego_drivers = ["idm"]\n',
            "The 'ego_drivers' parameter of sweep s.toml must be a list of reckless, sumo. "
            "Got ['idm'] instead.",
        ),
        ('scenarios = ["crosswalk"\n', "Sweep file s.toml is not valid TOML: "),
    ],
)
def test_errors_name_file_and_key(tmp_path: Path, text: str, message: str) -> None:
    path = _write(tmp_path, text)
    with pytest.raises(ConfigError, match=re.escape(message)):
        load_sweep(path)


def test_missing_file(tmp_path: Path) -> None:
    message = f"Sweep file {tmp_path / 'x.toml'} does not exist."
    with pytest.raises(ConfigError, match=re.escape(message)):
        load_sweep(tmp_path / "x.toml")


def test_scenario_path_relative_to_sweep_file(tmp_path: Path) -> None:
    (tmp_path / "mine.toml").write_text(
        (DATA_DIR / "scenarios" / "crosswalk.toml").read_text(encoding="utf-8"), encoding="utf-8"
    )
    sweep = load_sweep(_write(tmp_path, 'scenarios = ["mine.toml"]\ndelay_steps = 1\n'))
    assert [s.name for s in sweep.scenarios] == ["mine"]


def test_near_equal_densities_get_distinct_keys(tmp_path: Path) -> None:
    path = _write(
        tmp_path,
        'scenarios = ["crosswalk"]\ndelay_steps = 0\nshielded = false\n'
        "density_per_h = [450, 450.0000001, 100]\n",
    )
    keys = [p.key for p in load_sweep(path).points()]
    assert len(set(keys)) == 3
    # Round numbers keep their short form (keys of existing sweeps do not change).
    assert "crosswalk_d0_rho450_s0_unshielded_ego-exact_sumo" in keys
    assert "crosswalk_d0_rho450.0000001_s0_unshielded_ego-exact_sumo" in keys


def test_sumo_driver_runs_once_per_traffic(tmp_path: Path) -> None:
    path = _write(
        tmp_path,
        'scenarios = ["crosswalk"]\ndelay_steps = [0, 1, 2]\ndensity_per_h = [150, 450]\n'
        'seeds = 3\ninfo_models = ["ego-exact", "full-state"]\n'
        'ego_drivers = ["reckless", "sumo"]\n',
    )
    sweep = load_sweep(path)
    points = sweep.points()
    sumo = [p for p in points if p.ego_driver is EgoDriver.SUMO]
    assert len(points) - len(sumo) == 3 * 2 * 3 * 2 * 2  # delays x densities x seeds x ...
    assert len(sumo) == 2 * 3  # densities x seeds: not per delay or information model
    assert not any(p.shielded for p in sumo)
    assert sumo[0].key == "crosswalk_rho150_s0_sumo-driver_sumo"
    coords = sumo[0].coordinates()
    assert (coords["delay"], coords["info_model"], coords["ego_driver"]) == (None, None, "sumo")
    assert load_sweep(_write(tmp_path, 'scenarios = ["crosswalk"]\ndelay_steps = 0\n', "d.toml"))
    default = load_sweep(tmp_path / "d.toml")
    assert default.ego_drivers == (EgoDriver.RECKLESS,)


@pytest.mark.parametrize("path", sorted((DATA_DIR / "scenarios").glob("sweep-*.toml")))
def test_run_count_is_the_number_of_points(path: Path) -> None:
    sweep = load_sweep(path)
    assert sweep.run_count() == len(sweep.points())
    both = dataclasses.replace(sweep, ego_drivers=(EgoDriver.RECKLESS, EgoDriver.SUMO))
    assert both.run_count() == len(both.points())
    sumo = dataclasses.replace(sweep, ego_drivers=(EgoDriver.SUMO,))
    assert sumo.run_count() == len(sumo.points())


def test_a_grid_too_large_to_run_is_refused_at_load(tmp_path: Path) -> None:
    """Issue 22: grids too large to run: one line, not memory spent listing them."""
    path = tmp_path / "huge.toml"
    path.write_text(
        'scenarios = ["crosswalk", "intersection"]\ndelay_steps = [0, 1, 2, 3, 4, 5, 6, 7]\n'
        "seeds = 100000\n",
        encoding="utf-8",
    )
    with pytest.raises(ConfigError, match=re.escape(
        "The grid of sweep huge.toml has 3,200,000 runs; at most 1,000,000 are run"
    )):  # fmt: skip
        load_sweep(path)
