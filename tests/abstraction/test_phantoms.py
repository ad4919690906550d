"""Phantoms cover road users wherever SUMO can insert them, and the sensing range."""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path

import pytest

from sumoshield.abstraction.binding import ShieldCache
from sumoshield.abstraction.derive import SumoShieldParams, bind
from sumoshield.errors import ConfigError
from sumoshield.games.occupancy import later
from sumoshield.runtime.commitment import CommitmentShield
from sumoshield.runtime.loop import RunConfig, run
from sumoshield.runtime.loop import bind as bind_run
from sumoshield.sim.scenario import RightOfWay, RoadUserKind, Scenario, load_scenario
from sumoshield.sim.session import OthersMode, SumoSession
from tests.sim.generated import PRIORITY_GRID, grid_scenario, netgenerate, vehicle_flow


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


# -- per stream: each zone gets only its own stream's phantoms --------------------

STREAMS = {
    # inserted 50 m before the junction, inside the sensing range: insertion only
    "near": (["A1B1", "B1C1"], 100.0),
    # from 300 m away, beyond the 250 m range: it comes in through the range's edge
    "far": (["A0A1", "A1B1", "B1C1"], None),
    # inserted at the start of its 150 m approach (default): insertion only
    "other_way": (["C1B1", "B1A1"], None),
}


@pytest.fixture(scope="module")
def two_streams(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("streams")
    netgenerate(root / "g.net.xml", *PRIORITY_GRID)
    text = grid_scenario("g.net.xml", 300.0, 1.0)
    for fid, (route, pos) in STREAMS.items():
        text += vehicle_flow(fid, route, 600.0, ignore_foe_prob=0.0)
        if pos is not None:
            text += f"depart_pos_m = {pos}\n"
    (root / "s.toml").write_text(text)
    return root / "s.toml"


def test_each_stream_has_its_own_phantoms(two_streams: Path) -> None:
    sc = load_scenario(two_streams)
    bound = bind_run(RunConfig(sc), ShieldCache(), quiet=True)
    assert bound is not None
    kind = CommitmentShield(bound).kinds[RoadUserKind.VEHICLE]
    edge = set(kind.phantoms.edge)
    streams = {sid: set(cells) for sid, cells in kind.phantoms.streams.items()}
    assert edge <= streams["far"]
    for sid in ("near", "other_way"):
        assert streams[sid] and not edge & streams[sid]  # its insertion only
    assert kind.phantom(0, "near") != kind.phantom(0, "other_way")


@pytest.mark.parametrize("others", [OthersMode.SUMO, OthersMode.STRESS])
def test_every_vehicle_appears_inside_its_streams_phantoms(
    two_streams: Path, others: OthersMode
) -> None:
    """Each vehicle's first observation (no delay, a decision period after the last
    view without it) has occupancy times its own stream's phantom covers then."""
    sc = load_scenario(two_streams).with_overrides(delay=0, seed=3)
    bound = bind_run(RunConfig(sc, others=others), ShieldCache(), quiet=True)
    assert bound is not None
    kind = CommitmentShield(bound).kinds[RoadUserKind.VEHICLE]
    axis = kind.game.params.vehicle
    assert axis is not None
    seen: set[str] = set()
    appeared: dict[str, int] = {}
    with SumoSession(sc, others, geometry=bound.geometry) as sim:
        while sim.time_s < sc.duration_s:
            sim.set_ego_speed_profile(-4.5)  # it waits before the junction
            snap = sim.observe()
            for u in () if snap is None else snap.others:
                if u.id in seen or u.dist_to_zone_m == math.inf:
                    continue
                seen.add(u.id)
                times = later(kind.times[axis.cell_of(u.dist_to_zone_m, u.speed_mps)])
                assert times & ~kind.phantom(0, u.stream_id) == 0, (u.id, u.dist_to_zone_m)
                appeared[u.stream_id] = appeared.get(u.stream_id, 0) + 1
            for _ in range(sc.steps_per_decision):
                sim.step()
    assert all(appeared.get(s, 0) >= 10 for s in STREAMS), appeared


# -- the demand's schedule: explicit vehicles appear no earlier than their depart ----

SCHEDULED = {"near": (["A1B1", "B1C1"], 100.0), "other_way": (["C1B1", "B1A1"], 0.0)}
"""Two streams of a route file, inserted in view: insertion phantoms only."""

IN_ZONE = {"in_zone": (["B1C1"], 0.0), "other_way": (["C1B1", "B1A1"], 0.0)}
"""The same on a grid whose junctions are of radius 0.1 m: the first starts at B1,
1.7 m from the ego's centre line, inside its zone with the ego."""

TIGHT = ["--junctions.corner-detail", "0", "--default.junctions.radius", "0.1"]
"""netgenerate options (after the priority grid's) for junctions of radius 0.1 m."""


def _route_file(
    root: Path,
    streams: dict[str, tuple[list[str], float]],
    options: tuple[str, ...] = (),
    ego_depart_s: float = 1.0,
    bursts: bool = False,
) -> Path:
    """``bursts``: every fourth departure is three vehicles at once, which SUMO
    inserts one after the other as the first ones make room (later than their
    ``depart``)."""
    netgenerate(root / "g.net.xml", *PRIORITY_GRID, *options)
    rows = []
    for k in range(14):  # irregular gaps, some long (the phantoms are then gone)
        for i, (sid, (route, pos)) in enumerate(streams.items()):
            depart = 3.0 + 9.0 * k + (7.0 if k % 3 == 0 else 0.0) + (4.0 if i else 0.0)
            edges = " ".join(route)
            for j in range(3 if bursts and k % 4 == 0 else 1):
                rows.append((
                    depart,
                    f'<vehicle id="{sid}{k}_{j}" type="car" depart="{depart:.1f}" '
                    f'departPos="{pos}" departSpeed="max"><route edges="{edges}"/></vehicle>',
                ))  # fmt: skip
    rows.sort()
    (root / "d.rou.xml").write_text(
        '<routes>\n<vType id="car" accel="2.6" decel="4.5" emergencyDecel="9" '
        'maxSpeed="13.89" length="5" sigma="0.5"/>\n'
        + "\n".join(xml for _, xml in rows) + "\n</routes>\n"
    )  # fmt: skip
    text = grid_scenario("g.net.xml", 150.0, ego_depart_s, 'demand = ["d.rou.xml"]\n')
    (root / "s.toml").write_text(text)
    return root / "s.toml"


@pytest.fixture(scope="module")
def scheduled(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _route_file(tmp_path_factory.mktemp("scheduled"), SCHEDULED)


@pytest.fixture(scope="module")
def in_zone(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _route_file(tmp_path_factory.mktemp("in_zone"), IN_ZONE, tuple(TIGHT))


@pytest.fixture(scope="module")
def late(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """SCHEDULED in bursts, the ego departing after a third of them have come and
    gone: the shield never sees those."""
    root = tmp_path_factory.mktemp("late")
    return _route_file(root, SCHEDULED, ego_depart_s=45.0, bursts=True)


def _first_sightings(
    path: Path, others: OthersMode, insertions: bool = False
) -> tuple[int, int, int]:
    """Each vehicle's first observation is inside its stream's phantoms of the
    decision before (asserted); returns (streams scheduled, checked, decisions at
    which a stream's phantoms were gone). ``insertions``: the shield reads SUMO's
    insertions, as a run's does."""
    sc = load_scenario(path).with_overrides(delay=0, seed=4)
    bound = bind_run(RunConfig(sc, others=others), ShieldCache(), quiet=True)
    assert bound is not None
    shield = CommitmentShield(bound)
    kind = shield.kinds[RoadUserKind.VEHICLE]
    axis = kind.game.params.vehicle
    assert axis is not None
    before: dict[str, int] | None = None  # none before the first view: all is new then
    checked, empty = 0, 0
    with SumoSession(sc, others, geometry=bound.geometry) as sim:
        if insertions:
            shield.inserted = sim.insertions()
        while sim.time_s < sc.duration_s:
            sim.set_ego_speed_profile(-4.5)  # it waits before the junction
            snap = sim.observe()
            others = () if snap is None else snap.others
            for u in others:
                if before is None or u.id in shield._seen or u.dist_to_zone_m == math.inf:
                    continue
                times = later(kind.times[axis.cell_of(u.dist_to_zone_m, u.speed_mps)])
                assert times & ~before.get(u.stream_id, 0) == 0, (u.id, sim.time_s)
                checked += 1
            shield._seen.update(u.id for u in others)
            shield.now_s = sim.time_s
            if snap is None:  # the ego is not in the network: no view yet
                for _ in range(sc.steps_per_decision):
                    sim.step()
                continue
            phantoms = shield._phantoms(0)
            before = {s: phantoms[s] for s in shield._schedule}
            empty += sum(1 for b in before.values() if b == 0 or b == 1 << 159)
            for _ in range(sc.steps_per_decision):
                sim.step()
    return len(shield._schedule), checked, empty


@pytest.mark.parametrize("others", [OthersMode.SUMO, OthersMode.STRESS])
def test_scheduled_vehicles_appear_inside_the_phantoms_of_the_period_before(
    scheduled: Path, others: OthersMode
) -> None:
    """A route file's vehicle appears no earlier than its depart: the composed shield
    keeps a stream's insertion phantoms only from the earliest depart of its
    vehicles not seen yet (assumption 15), and each vehicle's first observation is
    inside the phantoms of the decision before it; between departures they are gone."""
    streams, checked, empty = _first_sightings(scheduled, others)
    assert streams == 2 and checked >= 24 and empty > 10, (checked, empty)


@pytest.mark.parametrize("others", [OthersMode.SUMO, OthersMode.STRESS])
def test_vehicles_inserted_before_a_view_without_them_keep_no_phantoms(
    late: Path, others: OthersMode
) -> None:
    """A vehicle SUMO inserted before a view that does not hold it has passed its
    zone or left the range, so its stream's insertion phantoms go (assumption 15);
    one SUMO inserts later than its ``depart`` (a burst) keeps them until it is in.
    Each first sighting is inside the phantoms of the decision before, and the
    phantoms of the vehicles that came and went before the ego are gone at once."""
    streams, checked, empty = _first_sightings(late, others, insertions=True)
    _, _, kept = _first_sightings(late, others)
    assert streams == 2 and checked >= 20 and empty > kept, (checked, empty, kept)
    sc = load_scenario(late).with_overrides(delay=0, seed=4)
    with SumoSession(sc, others) as sim:
        while sim.time_s < 40.0:
            sim.step()
        inserted = dict(sim.insertions())
    departs = {f"{sid}{k}_{j}" for sid in SCHEDULED for k in range(14) for j in range(3)}
    assert len(inserted) >= 8 and set(inserted) <= departs
    assert any(t > 3.5 for v, t in inserted.items() if v.endswith("0_1"))  # a burst waited


@pytest.mark.parametrize("others", [OthersMode.SUMO, OthersMode.STRESS])
def test_a_vehicle_inserted_inside_its_zone_is_covered_from_its_depart(
    in_zone: Path, others: OthersMode
) -> None:
    """A route file's vehicle inserted inside its zone with the ego: the composed
    shield's phantoms hold the zone from its depart until it is seen (each first
    sighting inside them), and shielded runs crossing there (right of way assumed:
    without it the ego and SUMO's drivers wait for each other) are safe; the per-kind
    shield, which cannot tell when it comes, refuses it."""
    sc = load_scenario(in_zone)
    flow = next(f for f in sc.flows if f.route == tuple(IN_ZONE["in_zone"][0]))
    conflict = ShieldCache().geometry(sc).vehicle_conflict(flow.id)
    assert conflict is not None
    d = conflict.dist_to_zone(f"{flow.route[0]}_0", IN_ZONE["in_zone"][1])
    assert d is not None and d < 0  # its front is inside the zone at insertion
    streams, checked, _ = _first_sightings(in_zone, others)
    assert streams == 2 and checked >= 24
    runs = [
        run(
            RunConfig(
                sc.with_overrides(seed=s, delay=k, right_of_way=RightOfWay.PRIORITY), others=others
            ),
            quiet=True,
        )
        for s in (5, 6)
        for k in (0, 2)
    ]
    assert [(r.collisions, r.empty_allowed_steps) for r in runs] == [(0, 0)] * 4
    assert any(r.arrived for r in runs)
    cache, game = vehicle_game(sc)
    assert cache.phantoms(game, scheduled=True).streams[flow.id]
    with pytest.raises(ConfigError, match=re.escape("inside its conflict zone")):
        cache.phantoms(game)  # the per-kind shields' (no schedule)
