"""Mapping road users to cells: what the mapping relies on holds for the solved tables."""

from __future__ import annotations

import itertools

import numpy as np

from sumoshield.abstraction.binding import ShieldCache
from sumoshield.abstraction.cells import KindShield
from sumoshield.abstraction.occupancy import KindOccupancy
from sumoshield.runtime.loop import RunConfig, bind
from sumoshield.sim.scenario import load_scenario


def test_pedestrian_tables_are_monotone_in_distance() -> None:
    """A pedestrian is mapped to the nearest cell of ``[q - J, q + J]``; that stands for
    all of them only if a farther pedestrian never allows less."""
    sc = load_scenario("crosswalk").with_overrides(delay=2)
    shield = bind(RunConfig(sc), ShieldCache(), quiet=True, composed=False)
    assert shield is not None
    ks = shield.kinds[0]
    assert isinstance(ks, KindShield)
    for k in range(3):
        table = ks.shield.artifact.arrays[f"allowed_{k}"][:, : ks.passed]
        nearer, farther = table[:, :-1], table[:, 1:]
        assert np.all(nearer & ~farther == 0), k
    # ...and that is not vacuous: the nearest cells do allow less somewhere.
    assert np.any(table[:, 0] != table[:, -1])


def test_a_displaced_observation_maps_to_the_nearest_cell() -> None:
    sc = load_scenario("crosswalk")
    shield = bind(RunConfig(sc), ShieldCache(), quiet=True)
    assert shield is not None
    axis = shield.kinds[0].params.pedestrian
    assert axis is not None
    j, step = axis.displacement_m, axis.distance_step_m
    cells = axis.cells_of(5.0)
    assert cells[0] == int((5.0 - j) // step) and cells[-1] == int((5.0 + j) // step)
    assert axis.cells_of(0.2)[0] == 0


def test_pedestrian_occupancy_is_monotone_in_distance() -> None:
    """The composed shield maps a pedestrian to the nearest cell of ``[q - J, q + J]``
    too: a nearer pedestrian may occupy the region whenever a farther one may."""
    shield = bind(RunConfig(load_scenario("crosswalk")), ShieldCache(), quiet=True)
    assert shield is not None and shield.composed
    ko = shield.kinds[0]
    assert isinstance(ko, KindOccupancy)
    times = ko.times[:-1]  # without the passed state
    for near, far in itertools.pairwise(times):
        assert far & ~near == 0
    assert times[0] != times[-1]  # not vacuous
