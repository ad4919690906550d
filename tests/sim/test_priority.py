"""Right of way at junctions without a light (``right_of_way = "priority"``).

On a generated priority grid the ego drives straight on the major road through
B1; cars cross on the minor road both ways and oncoming cars turn left across the
ego's lane, all of them SUMO's drivers that keep right of way. Without the
assumption the shielded ego waits for cars that wait for it.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pytest

from sumoshield.runtime.loop import RunConfig, run
from sumoshield.sim.geometry import conflict_geometry
from sumoshield.sim.scenario import RightOfWay, load_scenario
from sumoshield.sim.session import OthersMode
from tests.sim.generated import PRIORITY_GRID, grid_scenario, netgenerate, vehicle_flow


@pytest.fixture(scope="module")
def minor_roads(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("priority")
    netgenerate(root / "g.net.xml", *PRIORITY_GRID)
    text = grid_scenario("g.net.xml", 110.0, 20.0)
    text += vehicle_flow("west_east", ["A1B1", "B1C1"], 600.0, ignore_foe_prob=0.0)
    text += vehicle_flow("east_west", ["C1B1", "B1A1"], 600.0, ignore_foe_prob=0.0)
    text += vehicle_flow("left", ["B2B1", "B1C1"], 400.0, ignore_foe_prob=0.0)
    (root / "minor.toml").write_text(text, encoding="utf-8")
    return root / "minor.toml"


def test_the_geometry_reads_who_yields(minor_roads: Path) -> None:
    """The right-of-way table of B1: the minor road and the oncoming left turn yield
    to the ego on the major road; a left turner waits at SUMO's internal waiting
    position, which is no farther than 4 m into its zone (here just before it:
    bodies on centre lines, assumption 19); from the minor road the ego yields."""
    g = conflict_geometry(load_scenario(minor_roads))
    got = {c.stream_id: (c.yields_to_ego, c.wait_d_m) for c in g.vehicles}
    assert got["west_east"] == (True, 0.0) and got["east_west"] == (True, 0.0)
    assert got["left"][0] and -4.0 < got["left"][1] <= 0.0
    text = minor_roads.read_text().replace('route = ["B0B1", "B1B2"]', 'route = ["A1B1", "B1C1"]')
    text = text.split("\n[[flows]]")[0] + vehicle_flow("major", ["B0B1", "B1B2"], 600.0)
    swapped = minor_roads.with_name("swapped.toml")
    swapped.write_text(text, encoding="utf-8")
    (c,) = conflict_geometry(load_scenario(swapped)).vehicles
    assert not c.yields_to_ego


def _runs(
    path: Path, others: OthersMode, rw: RightOfWay, seeds: tuple[int, ...], **kw: Any
) -> list[Any]:
    out = []
    for seed in seeds:
        sc = load_scenario(path).with_overrides(seed=seed, delay=2, right_of_way=rw)
        out.append(run(RunConfig(sc, others=others, **kw), quiet=True))
    return out


@pytest.mark.parametrize("others", [OthersMode.SUMO, OthersMode.STRESS])
def test_minor_road_traffic_yields_to_the_ego(minor_roads: Path, others: OthersMode) -> None:
    """Under ``priority`` the ego crosses at delay 2 while minor-road cars and left
    turners wait (SUMO's drivers; stress drivers at the rule's edge: as fast as
    still lets them stop where SUMO's drivers wait, inside the zone for the left
    turners), with no collision and no empty set."""
    held = _runs(minor_roads, others, RightOfWay.PRIORITY, (0, 2, 3))
    assert [(r.collisions, r.empty_allowed_steps) for r in held] == [(0, 0)] * 3
    assert all(r.arrived for r in held)
    if others is OthersMode.SUMO:  # without it, the ego waits for them, and they for it
        plain = _runs(minor_roads, others, RightOfWay.NONE, (0, 2, 3))
        assert sum(r.arrived for r in plain) == 0


def test_drivers_that_do_not_yield_are_a_danger(minor_roads: Path) -> None:
    """Past the assumption (stress drivers that ignore right of way) the same shield
    collides with minor-road cars: their yielding is what it rests on."""
    runs = _runs(
        minor_roads, OthersMode.STRESS, RightOfWay.PRIORITY, (3, 9), stress_breaks_assumptions=True
    )  # seeds whose traffic meets the ego (the flows' own streams since issue 22)
    assert all(r.collision_records for r in runs), [r.collision_records for r in runs]
    assert all(c[1].split(".")[0] in ("west_east", "east_west", "left")
               for r in runs for c in r.collision_records)  # fmt: skip


def test_a_yield_for_good_is_read_from_the_table() -> None:
    """Only ``priority`` reads the junction's table; at a light the rule is
    minor-green's (phase by phase)."""
    from sumoshield.sim.geometry import Interval, LanePath, VehicleConflict
    from sumoshield.sim.signals import yield_until

    path = LanePath(("a_0",), (0.0,), (10.0,), (3.2,), (((0.0, 0.0), (10.0, 0.0)),))
    c = VehicleConflict("s", path, Interval(0.0, 1.0), Interval(0.0, 1.0), yields_to_ego=True)
    assert yield_until(RightOfWay.PRIORITY, {}, c, None, 5.0) == math.inf
    assert yield_until(RightOfWay.MINOR_GREEN, {}, c, None, 5.0) == -math.inf
    assert yield_until(RightOfWay.NONE, {}, c, None, 5.0) == -math.inf


def test_a_table_without_the_link_is_no_yield() -> None:
    """Where sumolib's right-of-way table has no request for a link (it raised a
    KeyError on the guide's grid, whose junctions have crossings), nobody is taken
    to yield."""
    from sumoshield.sim.geometry import _forbids

    class Node:
        def forbids(self, a: object, b: object) -> bool:
            raise KeyError(16)

    assert _forbids(Node(), object(), object()) is None


def test_right_of_way_is_refused_for_drivers_who_ignore_it(minor_roads: Path) -> None:
    """Drivers who may ignore foes (here a flow's ignore_foe_prob = 1; a vType's
    jmIgnoreFoeProb, jmIgnoreJunctionFoeProb or impatience likewise) would not give
    way to the ego either: the assumption is refused in one line, not relied on
    (on the guide's grid, whose drivers ignore foes, 6 of 8 runs with it collided)."""
    from tests.conftest import run_cli

    text = minor_roads.read_text().replace("ignore_foe_prob = 0.0", "ignore_foe_prob = 1.0", 1)
    reckless = minor_roads.with_name("reckless.toml")
    reckless.write_text(text, encoding="utf-8")
    out = run_cli("run", str(reckless), "--right-of-way", "priority")
    assert out.returncode == 2
    assert out.stderr.strip().splitlines() == [
        'sumoshield: error: right_of_way = "priority" assumes that vehicles give way as '
        "SUMO's right of way says, but the drivers of flow 'west_east' may ignore foes "
        "(ignore_foe_prob, jmIgnoreFoeProb, jmIgnoreJunctionFoeProb or impatience above 0; "
        'scenario reckless.toml). Use right_of_way = "none".'
    ]
    assert run_cli("run", str(reckless), "--json").returncode == 0  # without it: fine
