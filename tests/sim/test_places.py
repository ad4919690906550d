"""A stream that meets the ego at two junctions has a zone at each, and none between.

On a 5x5 grid the ego drives north through B1 and B2; two streams loop round the
block east of them, crossing the ego's route at B1 and again at B2. Their
conflicts are one per place (``VehicleConflict.place``): between the junctions
the ego is in neither stream's zone, where one hull of both would hold it for
150 m.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sumoshield.abstraction.binding import ShieldCache
from sumoshield.errors import ConfigError
from sumoshield.games.solve import InfoModel
from sumoshield.runtime.loop import RunConfig, bind, run
from sumoshield.sim import geometry as g
from sumoshield.sim.scenario import RightOfWay, load_scenario
from sumoshield.sim.session import OthersMode
from tests.sim.generated import NETWORKS, TWICE, two_junctions, vehicle_flow

CHECK_STEP_M = 0.5
"""Sampling step of the brute-force overlap check."""


@pytest.fixture(scope="module")
def priority_grid(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The two-junction scenario on the priority grid (900 vehicles/h per stream)."""
    return two_junctions(tmp_path_factory.mktemp("priority"), 900.0)


@pytest.fixture(scope="module", params=["priority", "lanes"])
def grid(
    request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory, priority_grid: Path
) -> Path:
    """That, and the same on a grid with two lanes per direction and traffic lights
    (lane changes between the junctions)."""
    if request.param == "priority":
        return priority_grid
    options = [("5" if o == "3" else o) for o in NETWORKS["grid2"]]
    return two_junctions(tmp_path_factory.mktemp("lanes"), 900.0, options)


def test_a_stream_has_a_zone_at_each_junction(grid: Path) -> None:
    geo = g.conflict_geometry(load_scenario(grid))
    for fid in TWICE:
        first, second = geo.places(fid)
        assert (first.place, second.place) == (0, 1) and second.key == f"{fid}@1"
        # One junction apart (150 m blocks): the ego is free between the two zones.
        gap = second.ego_zone.entry_m - first.ego_zone.exit_m
        assert 120.0 < gap < 150.0, (fid, first.ego_zone, second.ego_zone)
    assert geo.ego_zone.length_m > 150.0  # the hull still spans both (the ego's own axis)


def _on_lanes(chain: g.LanePath, coords: np.ndarray) -> list[tuple[str, float]]:
    """Each path coordinate of a chain as (lane, lane position)."""
    offsets = np.asarray(chain.offsets_m)
    out = []
    for x in coords:
        i = max(int(np.searchsorted(offsets, x, side="right")) - 1, 0)
        out.append((chain.lane_ids[i], float(x - offsets[i])))
    return out


def test_every_overlap_is_in_one_place(grid: Path) -> None:
    """Brute force over both streams' lane chains: wherever a vehicle's front on
    any chain comes within the zones' radius of the ego's centre line, some place
    has the ego's position in its ego zone and the vehicle's ``d`` in its zone. A
    place that is left out, or an ego zone paired with another place's, fails."""
    sc = load_scenario(grid)
    geo = g.conflict_geometry(sc)
    net = g._read_net(sc.network)
    ego_coords, ego_points = geo.ego_path.samples(CHECK_STEP_M)
    behind = ego_coords >= sc.ego.length_m  # where SUMO inserts the ego: no zone before
    ego_coords, ego_points = ego_coords[behind], ego_points[behind]
    tol = g.SAMPLE_M + 1e-6
    checked = 0
    for flow in (f for f in sc.flows if f.id in TWICE):
        places = geo.places(flow.id)
        for chain in g.route_chains(net, flow.route, flow.vclass):
            radius = sc.ego.width_m / 2 + flow.width_m / 2  # on centre lines (assumption 19)
            radius += g.DEFAULT_MARGIN_M
            coords, points = chain.samples(CHECK_STEP_M)
            for (lane, pos), point in zip(_on_lanes(chain, coords), points, strict=True):
                near = np.linalg.norm(ego_points - point, axis=1) <= radius
                for x in ego_coords[near]:
                    ok = False
                    for c in places:
                        d = c.dist_to_zone(lane, pos)
                        assert d is not None
                        in_ego = c.ego_zone.entry_m - tol <= x <= c.ego_zone.exit_m + tol
                        ok |= in_ego and -c.zone_length_m - tol <= d <= tol
                    assert ok, (flow.id, lane, round(pos, 2), round(float(x), 2))
                    checked += 1
    assert checked > 200  # 272 pairs near each other on these networks


@pytest.mark.parametrize(
    ("others", "rw"),
    [(OthersMode.STRESS, RightOfWay.NONE), (OthersMode.SUMO, RightOfWay.PRIORITY)],
)
def test_the_ego_crosses_both_junctions(
    priority_grid: Path, others: OthersMode, rw: RightOfWay
) -> None:
    """Shielded at delays 0 and 2: no collision, no empty set, and the ego gets
    through in most runs. Stress drivers without right of way: the ego finds a gap
    at each junction in turn (with one zone over both it got through in none of
    12 such runs: measured before places). SUMO's drivers yielding to the ego
    (they do not without the assumption, and the ego waits for them) at both."""
    sc0 = load_scenario(priority_grid)
    results = [
        run(RunConfig(sc0.with_overrides(seed=s, delay=d, right_of_way=rw), others=others),
            quiet=True)
        for s in (11, 12, 13)
        for d in (0, 2)
    ]  # fmt: skip
    assert [(r.collisions, r.empty_allowed_steps) for r in results] == [(0, 0)] * len(results)
    assert sum(r.arrived for r in results) >= 3, [r.arrived for r in results]


def test_only_the_composed_shield_keeps_a_zone_per_place(priority_grid: Path) -> None:
    """A per-kind shield (full state) reads one distance per road user: refused."""
    sc = load_scenario(priority_grid)
    with pytest.raises(ConfigError, match=r"'twice'.* at 2 places.*full-state"):
        bind(RunConfig(sc, info_model=InfoModel.FULL_STATE), ShieldCache(), quiet=True)


def _chain(lanes: list[str]) -> g.LanePath:
    """A straight chain of 100 m lanes (the grouping reads only lanes and offsets)."""
    n = len(lanes)
    shapes = tuple(((0.0, 100.0 * i), (0.0, 100.0 * (i + 1))) for i in range(n))
    return g.LanePath(
        tuple(lanes), tuple(100.0 * i for i in range(n)), (100.0,) * n, (3.2,) * n, shapes
    )


def test_a_loops_passes_are_told_apart_by_where_along_its_route() -> None:
    """A route through one junction of the ego's twice (grid4x4's loop round a block,
    first into the ego's exit edge, then across it): one chain is near the ego on
    both passes, another only on the second (on the first it keeps to the ego's
    lanes). Each pass is one place. Pairing the chains' passes by their order on
    each chain (the rule before) puts one chain's second pass with the other's
    first: a zone over the whole loop, 1157 m on grid4x4, whose jump of ``d``
    (1151 m) let every phantom reach every zone at once there; the ego waited
    at the first junction for the whole run (caught)."""
    lanes = ["in_{}", ":J_0_{}", "out_{}", "x_{}", "back_{}", ":J_1_{}", "away_{}"]
    a, b = (_chain([lane.format(i) for lane in lanes]) for i in (0, 1))
    ego_zone = g.Interval(10.0, 20.0)
    first = g.VehicleConflict("s", a, ego_zone, g.Interval(150.0, 160.0))  # on :J_0_0
    second = [g.VehicleConflict("s", p, ego_zone, g.Interval(550.0, 560.0)) for p in (a, b)]
    groups = g._passes([second[1], first, second[0]])
    assert [sorted(c.other_zone.entry_m for c in grp) for grp in groups] == [[150.0], [550.0] * 2]
    places = [g._place("s", i, grp, (a, b), 1e9, None, a) for i, grp in enumerate(groups)]
    assert max(c.zone_length_m for c in places) < 20.0
    assert max(c.jump_m for c in places) < 1.0


LOOP = ["A1B1", "B1C1", "C1C2", "C2B2", "B2B1", "B1C1", "C1D1"]
"""Round the block east of B1 and B2, through B1C1 twice: it crosses the ego's route
at B1, turns across it at B2, and at B1 again."""


@pytest.fixture(scope="module")
def loop(priority_grid: Path) -> Path:
    text = priority_grid.read_text(encoding="utf-8").split("\n[[flows]]")[0]
    text += vehicle_flow("loop", LOOP, 600.0, ignore_foe_prob=0.0)
    path = priority_grid.with_name("loop.toml")
    path.write_text(text, encoding="utf-8")
    return path


def test_a_route_through_an_edge_twice_is_mapped_to_its_next_zone(loop: Path) -> None:
    """On every lane of a looping route, each stretch of it near the ego's route
    still ahead is stood for by a place whose ego zone covers that stretch's, with
    ``d`` at most the distance to it along the route (never farther than the
    truth) and not past it, and no zone spans the loop: taking the least over
    every pass, the passed ones included, or one place for both passes at B1,
    gives a zone of 600 m (both caught)."""
    sc = load_scenario(loop)
    geo = g.conflict_geometry(sc)
    net = g._read_net(sc.network)
    flow = next(f for f in sc.flows if f.id == "loop")
    places = geo.places("loop")
    assert len(places) == 3  # B1 on the first pass, B1 on the second, B2
    assert max(c.zone_length_m for c in places) < 20.0
    tol = g.SAMPLE_M + 1e-6
    checked = 0
    for chain in g.route_chains(net, flow.route, flow.vclass):
        stretches = g.vehicle_conflict(
            "loop", geo.ego_path, sc.ego.width_m, chain, flow.width_m, behind_m=sc.ego.length_m
        )
        coords, _ = chain.samples(CHECK_STEP_M)
        for (lane, pos), u in zip(_on_lanes(chain, coords), coords, strict=True):
            for z in (z for z in stretches if z.other_zone.exit_m >= u):
                ok = False
                for c in places:
                    d = c.dist_to_zone(lane, pos)
                    assert d is not None
                    covers = (c.ego_zone.entry_m - tol <= z.ego_zone.entry_m
                              and z.ego_zone.exit_m <= c.ego_zone.exit_m + tol)  # fmt: skip
                    near = d <= z.other_zone.entry_m - u + tol
                    ok |= covers and near and d >= -(c.zone_length_m + flow.length_m)
                assert ok, (lane, round(pos, 2), z.other_zone)
                checked += 1
    assert checked > 1000


def test_the_ego_crosses_a_looping_stream_safely(loop: Path) -> None:
    sc0 = load_scenario(loop)
    results = [
        run(RunConfig(sc0.with_overrides(seed=s, delay=d, right_of_way=RightOfWay.PRIORITY),
                      others=others), quiet=True)
        for s in (21, 22)
        for d in (0, 2)
        for others in (OthersMode.SUMO, OthersMode.STRESS)
    ]  # fmt: skip
    assert [(r.collisions, r.empty_allowed_steps) for r in results] == [(0, 0)] * len(results)
    assert sum(r.arrived for r in results) >= 6, [r.arrived for r in results]
