"""Phantoms cover road users wherever SUMO can insert them, and the sensing range."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import pytest

from sumoshield.abstraction.binding import ShieldCache
from sumoshield.abstraction.derive import SumoShieldParams, bind
from sumoshield.errors import ConfigError
from sumoshield.runtime.loop import RunConfig, run
from sumoshield.sim.scenario import Scenario, load_scenario
from sumoshield.sim.session import OthersMode


def with_depart_pos(name: str, pos: float | None) -> Scenario:
    sc = load_scenario(name)
    flows = tuple(dataclasses.replace(f, depart_pos_m=pos) for f in sc.flows)
    return dataclasses.replace(sc, flows=flows)


def vehicle_game(sc: Scenario):  # type: ignore[no-untyped-def]
    cache = ShieldCache()
    return cache, bind("sumo-intersection", SumoShieldParams(), sc, cache.geometry(sc))


def test_vehicles_inserted_near_the_zone_get_phantoms_there() -> None:
    cache, game = vehicle_game(with_depart_pos("intersection", 225.0))
    axis = game.params.vehicle
    assert axis is not None
    phantoms = cache.phantoms(game)
    top = (axis.n_d - 1) * axis.n_v
    assert phantoms.edge == tuple(range(top, top + axis.n_v))
    # 225 m along a 250 m approach: the fronts are ~25 m before the zone, any speed.
    conflict = game.geometry.vehicles[0]
    d = conflict.dist_to_zone(f"{game.scenario.flows[0].route[0]}_0", 225.0)
    assert d is not None and 15.0 < d < 30.0
    row = int(axis.cell_of(d, 0.0)) // axis.n_v
    assert set(range(row * axis.n_v, (row + 1) * axis.n_v)) <= set(phantoms.inserted)


def test_default_insertion_is_where_sumo_puts_the_front() -> None:
    cache, game = vehicle_game(load_scenario("intersection"))
    axis = game.params.vehicle
    assert axis is not None
    d_lo, _, _, _ = axis.bounds()
    inserted = cache.phantoms(game).inserted
    # departPos "base": fronts 5 m into a 250 m approach, inside the tracked 250 m.
    assert inserted and all(235.0 < d_lo[c] < 250.0 for c in inserted)


def test_insertion_inside_the_zone_is_refused() -> None:
    sc = with_depart_pos("intersection", 249.0)
    cache, game = vehicle_game(sc)
    with pytest.raises(ConfigError, match=re.escape("inside its conflict zone")):
        cache.phantoms(game)


def test_tracked_distance_beyond_the_sensing_range_is_refused() -> None:
    sc = dataclasses.replace(load_scenario("intersection"), sensing_range_m=100.0)
    with pytest.raises(
        ConfigError,
        match=re.escape(
            "The 'other_max_distance_m' parameter of the shield spec for scenario "
            "intersection.toml must be at most its sensing_range_m=100. Got 250 instead."
        ),
    ):
        vehicle_game(sc)


def test_sensing_range_hides_far_road_users(tmp_path: Path) -> None:
    sc = dataclasses.replace(load_scenario("intersection"), duration_s=30.0)
    near = dataclasses.replace(sc, sensing_range_m=40.0)
    a = run(RunConfig(sc, shielded=False), quiet=True)
    b = run(RunConfig(near, shielded=False), quiet=True)
    assert b.road_users_mean < a.road_users_mean


@pytest.mark.parametrize("others", [OthersMode.SUMO, OthersMode.STRESS])
def test_insertion_near_the_zone_is_safe(others: OthersMode) -> None:
    """The issue's case: vehicles entering 25 m before the junction collided."""
    sc = with_depart_pos("intersection", 225.0)
    results = [
        run(
            RunConfig(sc.with_overrides(delay=1, seed=seed, density_scale=0.5), others=others),
            quiet=True,
        )
        for seed in (20951, 3, 4)
    ]
    assert [(r.collisions, r.empty_allowed_steps) for r in results] == [(0, 0)] * 3
