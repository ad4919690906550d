"""Streams that change lanes on a three-lane grid: chains, mapping, and what the
composed shield reads from them, against SUMO.

Routes that need a lane change (a right turn then a left turn) used to be
refused, and a vehicle that changed lanes onto a lane no connection leads to
aborted the run. Now every lane of a route edge is on a chain, and a vehicle's
distance ``d`` is the least over every way on, so that it never drops from one
lane to the next (it only jumps up, where the vehicle commits to a later zone);
the composed shield allows jumps only where a vehicle may not stop before its
zone any more. The SUMO test checks the invariant that argument needs: a
vehicle's occupancy times from each new observation lie within those from the
last one, a period on.
"""

from __future__ import annotations

import itertools
from pathlib import Path

import pytest

from sumoshield.abstraction.binding import ShieldCache
from sumoshield.games.occupancy import shift, upward
from sumoshield.runtime.commitment import CommitmentShield
from sumoshield.runtime.loop import RunConfig, bind
from sumoshield.sim.geometry import LanePath, _edge_of, _nearest_ahead, _read_net, route_chains
from sumoshield.sim.scenario import RoadUserKind, load_scenario
from sumoshield.sim.session import OthersMode, SumoSession
from tests.sim.generated import grid_scenario, netgenerate, vehicle_flow

FLOWS = {
    # Right at C1 onto C1B1, then left at B1 (it needs C1B1's left lane): refused before.
    "right_left": ["C2C1", "C1B1", "B1B0"],
    # Left at A1, straight over B1 across the ego's path, and on.
    "left_straight": ["A2A1", "A1B1", "B1C1", "C1C2"],
    "west_east": ["A1B1", "B1C1"],
    "east_west": ["C1B1", "B1A1"],
}


@pytest.fixture(scope="module")
def grid3(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("grid3")
    net = root / "grid3.net.xml"
    grid = ("--grid", "--grid.number", "3", "--grid.length", "150", "--default.speed", "13.89")
    netgenerate(net, *grid, "--default.lanenumber", "3", "-j", "priority")
    text = grid_scenario("grid3.net.xml", 120.0, 30.0, "delay_steps = 1\n")
    for fid, route in FLOWS.items():
        text += vehicle_flow(fid, route, 500.0, ignore_foe_prob=0.0)
    scenario = root / "grid3.toml"
    scenario.write_text(text)
    return scenario


def test_every_connection_of_a_route_is_on_a_chain(grid3: Path) -> None:
    """Whatever lane a vehicle changed to, the junction lanes it takes are on a chain
    (normal lanes are mapped by their edge)."""
    net = _read_net(grid3.parent / "grid3.net.xml")
    for route in FLOWS.values():
        lanes = {lid for ch in route_chains(net, tuple(route)) for lid in ch.lane_ids}
        for a, b in itertools.pairwise(route):
            for conn in net.getEdge(a).getConnections(net.getEdge(b)):
                via = conn.getViaLaneID()
                while via:
                    assert via in lanes, (route, via)
                    outs = net.getLane(via).getOutgoing()
                    via = outs[0].getViaLaneID() if outs else ""


def test_d_never_drops_from_one_lane_to_the_next(grid3: Path) -> None:
    sc = load_scenario(grid3)
    geometry = ShieldCache().geometry(sc)
    net = _read_net(sc.network)
    checked = 0
    for conflict in geometry.vehicles:
        rem = dict(conflict.lane_rem)
        route = next(f.route for f in sc.flows if f.id == conflict.stream_id)
        for ch in route_chains(net, route):
            keys = [lid if lid.startswith(":") else _edge_of(lid) for lid in ch.lane_ids]
            for i in range(len(keys) - 1):
                end = rem[keys[i]] - ch.lengths_m[i]
                if end < -conflict.zone_length_m:
                    break  # past the zone
                assert rem[keys[i + 1]] >= end - 1e-6, (conflict.stream_id, keys[i : i + 2])
                checked += 1
    assert checked > 20


def test_vehicle_times_never_widen_in_sumo(grid3: Path) -> None:
    """SUMO's drivers changing lanes: each new observation's occupancy times are
    within the last one's a period on (the composed shield's invariant)."""
    sc = load_scenario(grid3)
    bound = bind(RunConfig(sc), ShieldCache(), quiet=True)
    assert bound is not None
    kind = CommitmentShield(bound).kinds[RoadUserKind.VEHICLE]
    last: dict[str, tuple[int, float, float, int]] = {}
    checked = jumps = step = 0
    with SumoSession(sc, OthersMode.SUMO, geometry=bound.geometry) as sim:
        while sim.time_s < sc.duration_s:
            sim.set_ego_speed_profile(-4.5)  # the ego waits at the start of its route
            snap = sim.observe()
            for _ in range(sc.steps_per_decision):
                sim.step()
            step += 1
            if snap is None:
                continue
            for u in snap.others:
                if u.kind is not RoadUserKind.VEHICLE or u.stream_id not in FLOWS:
                    continue
                times = dict(kind.user_times(u, 0)).get(u.stream_id, 0)
                if u.id in last:
                    n, d, v, old = last[u.id]
                    assert times & ~shift(old, step - n) == 0, (
                        f"{u.id} at {snap.time_s:.1f} s: d {d:.1f} -> {u.dist_to_zone_m:.1f} m"
                    )
                    checked += 1
                    # It moved on less than its slower speed allows: d jumped up.
                    slowest = min(v, u.speed_mps) * sc.decision_period_s * (step - n)
                    jumps += u.dist_to_zone_m > d - slowest + 2.0
                last[u.id] = (step, u.dist_to_zone_m, u.speed_mps, times)
    assert checked > 500
    assert jumps > 0  # some vehicle committed to a later zone: the jump was exercised


def _chain(*lanes: tuple[str, float]) -> LanePath:
    ids = tuple(lid for lid, _ in lanes)
    lengths = tuple(length for _, length in lanes)
    offsets = tuple(float(sum(lengths[:i])) for i in range(len(lanes)))
    shapes = tuple(((0.0, 0.0), (length, 0.0)) for length in lengths)
    return LanePath(ids, offsets, lengths, tuple(3.2 for _ in lanes), shapes)


def test_a_later_lane_change_to_a_nearer_zone_is_no_drop_of_d() -> None:
    """Two lanes of edge E2 meet the ego at different points (5 m and 30 m into E2):
    a vehicle coming off junction lane J0 (towards E2's lane 0, zone at 30 m) may
    change to lane 1 (zone at 5 m). Its d on J0 must already be the nearer one, or
    d drops by 25 m when it enters E2 (which nothing in the game allows)."""
    chains = (
        _chain(("E1_0", 100.0), (":J_0_0", 10.0), ("E2_0", 100.0)),
        _chain(("E1_1", 100.0), (":J_1_0", 20.0), ("E2_1", 100.0)),
    )
    # entry - offset on each chain: zone at 30 m (chain 0) and 5 m (chain 1) into E2.
    rem = {"E1": min(140.0, 125.0), ":J_0_0": 40.0, ":J_1_0": 25.0, "E2": min(30.0, 5.0)}
    _nearest_ahead(chains, rem, passed=set())
    assert rem[":J_0_0"] == 15.0  # E2's 5 m plus its own 10 m
    assert rem["E1"] == 115.0  # and on E1, through J0
    for ch in chains:
        keys = [lid if lid.startswith(":") else _edge_of(lid) for lid in ch.lane_ids]
        for i in range(len(keys) - 1):
            assert rem[keys[i + 1]] >= rem[keys[i]] - ch.lengths_m[i] - 1e-9


def test_nothing_is_carried_back_from_past_the_zone() -> None:
    chains = (
        _chain(("E1_0", 100.0), (":J_0_0", 10.0), ("E2_0", 100.0)),
        _chain(("E1_1", 100.0), (":J_1_0", 30.0), ("E2_1", 100.0)),
    )
    # The zone is on E1 (at 50 m); E2 is past it on both chains, with other offsets.
    rem = {"E1": 50.0, ":J_0_0": -50.0, ":J_1_0": -50.0, "E2": -80.0}
    _nearest_ahead(chains, rem, passed={"E2"})
    assert rem == {"E1": 50.0, ":J_0_0": -50.0, ":J_1_0": -50.0, "E2": -80.0}


def test_a_farther_vehicle_that_can_stop_occupies_no_more(grid3: Path) -> None:
    """What ignoring a far jump rests on: in the vehicle game, a cell from which the
    vehicle can stop before its zone has upward-closed occupancy times, and a
    farther cell (same speed) has a subset of them."""
    sc = load_scenario(grid3)
    bound = bind(RunConfig(sc), ShieldCache(), quiet=True)
    assert bound is not None
    kind = CommitmentShield(bound).kinds[RoadUserKind.VEHICLE]
    axis = kind.game.params.vehicle
    assert axis is not None
    period = sc.decision_period_s
    d_lo, _, _, v_hi = axis.bounds()
    checked = 0
    for j in range(axis.n_v):
        for k in range(axis.n_d - 1):
            cell, farther = k * axis.n_v + j, (k + 1) * axis.n_v + j
            v = float(v_hi[cell])
            if d_lo[cell] < v**2 / (2 * axis.decel_mps2) + v * period + 5.0:
                continue
            near_t, far_t = kind.times[cell], kind.times[farther]
            assert near_t == upward(near_t), (k, j)
            assert far_t & ~near_t == 0, (k, j)
            checked += 1
    assert checked > 1000
