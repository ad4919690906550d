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
import math
from pathlib import Path

import numpy as np
import pytest

from sumoshield.abstraction.binding import ShieldCache
from sumoshield.errors import ConfigError
from sumoshield.games.occupancy import shift, upward
from sumoshield.runtime.commitment import CommitmentShield
from sumoshield.runtime.loop import RunConfig, bind
from sumoshield.sim.geometry import (
    DEFAULT_MARGIN_M,
    ConflictGeometry,
    LanePath,
    _distances,
    _edge_of,
    _nearest_ahead,
    _read_net,
    diverging_lanes,
    route_chains,
)
from sumoshield.sim.scenario import RoadUserKind, Scenario, load_scenario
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


def _grid3(
    root: Path, flows: dict[str, list[str]], per_h: float, duration_s: float, depart_s: float
) -> Path:
    """A scenario on a 3x3 grid of three-lane roads with priority junctions, with
    ``flows`` of SUMO's drivers (who yield) and the ego crossing B1 northwards."""
    grid = ("--grid", "--grid.number", "3", "--grid.length", "150", "--default.speed", "13.89")
    netgenerate(root / "grid3.net.xml", *grid, "--default.lanenumber", "3", "-j", "priority")
    text = grid_scenario("grid3.net.xml", duration_s, depart_s, "delay_steps = 1\n")
    for fid, route in flows.items():
        text += vehicle_flow(fid, route, per_h, ignore_foe_prob=0.0)
    scenario = root / "grid3.toml"
    scenario.write_text(text)
    return scenario


@pytest.fixture(scope="module")
def grid3(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _grid3(tmp_path_factory.mktemp("grid3"), FLOWS, 500.0, 120.0, 30.0)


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


def test_an_ego_route_that_needs_a_lane_change_is_refused_with_what_to_do(grid3: Path) -> None:
    """SUMO's drivers may change lanes on the way; the ego keeps its lane, so a route
    it can drive only by changing lanes is refused, in one line that says so and
    what to do instead."""
    net = _read_net(grid3.parent / "grid3.net.xml")
    route = tuple(FLOWS["right_left"])
    assert route_chains(net, route)  # SUMO's drivers: fine
    with pytest.raises(ConfigError) as err:
        route_chains(net, route, lane_changes=False)
    text = str(err.value)
    assert "\n" not in text and "no lane of edge C1B1 leads to edge B1B0" in text
    assert "keeps its lane" in text and "tools/pick_egos.py" in text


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


AHEAD = {
    # Along the ego's lanes, then a lane change on B1B2 to the lane beside the ego's
    # (the ego's lane does not turn left at B2).
    "ahead_left": ["B0B1", "B1B2", "B2A2"],
    # Along the ego's lane, then right at B1: a connection out of the ego's lane.
    "ahead_right": ["B0B1", "B1C1"],
}


@pytest.fixture(scope="module")
def grid3_ahead(tmp_path_factory: pytest.TempPathFactory) -> Path:
    # The ego departs late: until then the streams fill the ego's lanes unhindered.
    return _grid3(tmp_path_factory.mktemp("grid3_ahead"), AHEAD, 900.0, 150.0, 140.0)


def _candidates(sc: Scenario, geometry: ConflictGeometry) -> dict[str, set[str]]:
    """Per flow, the lanes by which its chains leave the ego's lanes (before the
    clearance test)."""
    net = _read_net(sc.network)
    out: dict[str, set[str]] = {}
    for flow in sc.flows:
        for ch in route_chains(net, flow.route):
            lanes = {lane for lane, _ in diverging_lanes(geometry.ego_path, ch)}
            out.setdefault(flow.id, set()).update(lanes)
    return out


def test_a_lane_beside_the_egos_is_no_way_out_of_them(grid3_ahead: Path) -> None:
    """A vehicle that changed to the lane beside the ego's is beside the ego, not
    ahead of it; one turning off the ego's lane along a connection is still ahead
    of it there, and so on the lanes of the edge it turns onto while its back may
    be on the turn (assumption 8)."""
    sc = load_scenario(grid3_ahead)
    geometry = ShieldCache().geometry(sc)
    candidates = _candidates(sc, geometry)
    kept = {lane for lane, _ in geometry.diverging}
    assert "B1B2_1" in candidates["ahead_left"]
    assert "B1B2_1" not in kept
    assert {":B1_12_0", "B1C1_0"} <= candidates["ahead_right"] & kept  # the right turn


def test_bodies_on_lanes_dropped_as_beside_are_clear_of_the_egos_lane_in_sumo(
    grid3_ahead: Path,
) -> None:
    """SUMO's drivers changing lanes and turning: no vehicle is ever off its lane's
    centre line (assumption 19), and whenever a vehicle's front is on a lane
    dropped from the ways out of the ego's lanes, its body (SUMO's rectangle:
    front, heading, length, width) stays farther from the ego's centre line than
    the ego's half width plus the margin."""
    import libsumo

    sc = load_scenario(grid3_ahead)
    geometry = ShieldCache().geometry(sc)
    kept = {lane for lane, _ in geometry.diverging}
    dropped = set().union(*_candidates(sc, geometry).values()) - kept
    assert dropped
    ego_line = np.array([pt for shape in geometry.ego_path.shapes for pt in shape])
    reach = sc.ego.width_m / 2 + DEFAULT_MARGIN_M
    checked = centred = 0
    with SumoSession(sc, OthersMode.SUMO, geometry=geometry) as sim:
        while sim.time_s < 130.0:
            sim.step()
            for vid in libsumo.vehicle.getIDList():
                assert libsumo.vehicle.getLateralLanePosition(vid) == 0.0, (vid, sim.time_s)
                centred += 1
                if libsumo.vehicle.getLaneID(vid) not in dropped:
                    continue
                x, y = libsumo.vehicle.getPosition(vid)
                a = math.radians(libsumo.vehicle.getAngle(vid))
                heading = np.array([math.sin(a), math.cos(a)])
                side = np.array([heading[1], -heading[0]])
                length = libsumo.vehicle.getLength(vid)
                half = libsumo.vehicle.getWidth(vid) / 2
                t = np.linspace(0.0, 1.0, 21)[:, None]
                axis = np.array([x, y]) - t * length * heading
                body = np.vstack([axis + s * half * side for s in (-1.0, 0.0, 1.0)])
                gap = float(_distances(body, ego_line[:-1], ego_line[1:]).min())
                assert gap > reach, (vid, libsumo.vehicle.getLaneID(vid), sim.time_s, gap)
                checked += 1
    assert checked > 100
    assert centred > 10_000
