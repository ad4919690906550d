"""Golden conflict-zone numbers of the bundled networks."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from sumoshield.sim.geometry import conflict_geometry
from sumoshield.sim.scenario import load_scenario


def test_intersection_zones() -> None:
    g = conflict_geometry(load_scenario("intersection"))
    assert g.ego_path.lane_ids == ("S2C_0", ":C_2_0", "C2N_0")
    we = g.vehicle_conflict("west_east")
    ew = g.vehicle_conflict("east_west")
    assert we is not None and ew is not None
    # Cars 1.8 m wide on their lanes' centre lines (assumption 19): bodies overlap only
    # where the centre lines come within 0.9 + 0.9 + 0.5 m (sampled every 5 cm).
    assert (we.ego_zone.entry_m, we.ego_zone.exit_m) == pytest.approx((246.05, 250.70))
    assert (we.other_zone.entry_m, we.other_zone.exit_m) == pytest.approx((249.30, 253.90))
    assert (ew.ego_zone.entry_m, ew.ego_zone.exit_m) == pytest.approx((249.30, 253.90))
    assert (ew.other_zone.entry_m, ew.other_zone.exit_m) == pytest.approx((246.05, 250.70))
    assert (g.ego_zone.entry_m, g.ego_zone.exit_m) == pytest.approx((246.05, 253.90))


def test_crosswalk_zones() -> None:
    g = conflict_geometry(load_scenario("crosswalk"))
    assert g.vehicles == ()
    (c,) = g.crossings
    assert c.crossing_lane_id == ":X_c0_0"
    assert c.axis == pytest.approx((0.0, 1.0))
    # Crossing 4 m wide at x = 0, ego lane centre 1.6 m into the crossing.
    assert (c.ego_zone.entry_m, c.ego_zone.exit_m) == pytest.approx((246.35, 253.65))
    assert (c.pedestrian_zone.entry_m, c.pedestrian_zone.exit_m) == pytest.approx((0.2, 3.0))
    assert c.axial_direction(0.0) == 1 and c.axial_direction(180.0) == -1


def test_near_interval_box_tests_lose_nothing() -> None:
    """The box tests that skip far samples and segments give what checking every
    sample against every segment gives (random paths and polylines)."""
    import numpy as np

    from sumoshield.sim.geometry import SAMPLE_M, Interval, LanePath, _near_interval

    rng = np.random.default_rng(7)
    for _ in range(200):
        walk = np.cumsum(rng.normal(0.0, 20.0, size=(int(rng.integers(2, 6)), 2)), axis=0)
        shape = tuple((float(x), float(y)) for x, y in walk)
        length = float(np.sum(np.linalg.norm(np.diff(walk, axis=0), axis=1)))
        path = LanePath(("e_0",), (0.0,), (length,), (3.2,), (shape,))
        polyline = np.cumsum(rng.normal(0.0, 30.0, size=(int(rng.integers(2, 8)), 2)), axis=0)
        radius = float(rng.uniform(0.5, 15.0))
        coords, points = path.samples()
        a, b = polyline[:-1], polyline[1:]
        ab = b - a
        t = np.clip(
            np.einsum("pnk,nk->pn", points[:, None, :] - a, ab) / np.sum(ab * ab, axis=1), 0, 1
        )
        dist = np.linalg.norm(points[:, None, :] - (a + t[..., None] * ab), axis=2).min(axis=1)
        near = coords[dist <= radius]
        want = (
            Interval(float(near.min()) - SAMPLE_M, float(near.max()) + SAMPLE_M)
            if near.size
            else None
        )
        assert _near_interval(path, polyline, radius) == want


def test_far_stretches_of_a_route_are_bounded_not_enumerated(tmp_path: Path) -> None:
    """A route far from the ego's path is no stream of the ego's; one that comes near
    has its chains enumerated only around the near part: before it ``d`` is a lower
    bound of the whole route's (nearer, never dropping from lane to lane), after it
    ``inf`` (passed); near it, exactly the whole route's."""
    from sumoshield.sim import geometry as g
    from tests.sim.generated import PRIORITY_GRID, grid_scenario, netgenerate, vehicle_flow

    options = [("5" if o == "3" else o) for o in PRIORITY_GRID]  # a 5x5 grid
    netgenerate(tmp_path / "g.net.xml", *options)
    routes = {
        "before": ["E1D1", "D1C1", "C1B1", "B1A1"],  # E1D1 far: cut
        "after": ["C1B1", "B1A1", "A1A2", "A2A3", "A3A4"],  # A2A3, A3A4 far: cut
        "far": ["E0E1", "E1E2"],
    }
    text = grid_scenario("g.net.xml", 60.0, 1.0)
    for fid, route in routes.items():
        text += vehicle_flow(fid, route, 300.0)
    (tmp_path / "s.toml").write_text(text)
    sc = load_scenario(tmp_path / "s.toml")
    geo = conflict_geometry(sc)
    assert geo.vehicle_conflict("far") is None and "far" not in geo.in_lane
    net = g._read_net(sc.network)
    line = g._polyline(geo.ego_path)
    assert g._near_part(net, tuple(routes["far"]), line) is None
    assert g._near_part(net, tuple(routes["before"]), line) == (1, 4)
    assert g._near_part(net, tuple(routes["after"]), line) == (0, 3)
    for fid, cut_edges in (("before", {"E1D1"}), ("after", {"A2A3", "A3A4"})):
        cut = dict(geo.vehicle_conflict(fid).lane_rem)  # type: ignore[union-attr]
        flow = next(f for f in sc.flows if f.id == fid)
        chains = g.route_chains(net, flow.route, flow.vclass)
        whole = g.stream_conflict(
            fid, geo.ego_path, sc.ego.width_m, chains, flow.width_m, net=net,
            behind_m=sc.ego.length_m,
        )  # fmt: skip
        assert len(whole) == 1  # one place
        full = dict(whole[0].lane_rem)
        assert set(full) <= set(cut)
        for lane, d in full.items():
            ahead = lane.split("_")[0] if not lane.startswith(":") else lane
            if fid == "after" and (ahead in cut_edges or lane.startswith((":A2", ":A3"))):
                assert cut[lane] == math.inf  # after: passed
            elif fid == "before" and (ahead in cut_edges or lane.startswith(":D1")):
                assert cut[lane] <= d + 1e-9  # before: a lower bound
            else:
                assert cut[lane] == pytest.approx(d)  # near: the same
        # d never drops from a lane to the next (at a lane's end it is at most the
        # next lane's start).
        for ch in chains:
            keys = [lid if lid.startswith(":") else lid.rsplit("_", 1)[0] for lid in ch.lane_ids]
            for i in range(len(keys) - 1):
                if cut[keys[i + 1]] == math.inf:
                    break
                assert cut[keys[i]] - ch.lengths_m[i] <= cut[keys[i + 1]] + 1e-6
