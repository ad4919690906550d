"""The composed shield (runtime/commitment.py) against real SUMO runs and by hand."""

from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from sumoshield.abstraction.binding import ShieldCache
from sumoshield.runtime.commitment import EPS_M, CommitmentShield, Leader, least_change
from sumoshield.runtime.delay import DelayedObservation, DelayedView
from sumoshield.runtime.loop import NullSink, RunConfig, StepRecord, bind, run
from sumoshield.sim.scenario import RoadUserKind, load_scenario
from sumoshield.sim.session import OthersMode
from sumoshield.sim.snapshot import RoadUser


class Steps(NullSink):
    def __init__(self) -> None:
        self.steps: list[StepRecord] = []

    def record(self, step: StepRecord) -> None:
        self.steps.append(step)


def shield_for(name: str, **overrides: Any) -> CommitmentShield:
    bound = bind(RunConfig(load_scenario(name).with_overrides(**overrides)), ShieldCache(), True)
    assert bound is not None and bound.composed
    return CommitmentShield(bound)


def ego_at(shield: CommitmentShield, front_m: float, speed_mps: float) -> RoadUser:
    return RoadUser(
        "ego", RoadUserKind.VEHICLE, "ego", 0.0, 0.0, 0.0, speed_mps, 5.0,
        shield.hull_entry_m - front_m, 0.0, path_m=front_m,
    )  # fmt: skip


def leader(front_m: float, speed_mps: float) -> RoadUser:
    return RoadUser(
        "ahead.0", RoadUserKind.VEHICLE, "ahead", 0.0, 0.0, 0.0, speed_mps, 5.0,
        math.inf, 0.0, path_m=front_m,
    )  # fmt: skip


def test_the_plans_are_what_sumo_does() -> None:
    """The shield predicts the ego's trajectory; SUMO must drive it exactly so."""
    sink = Steps()
    sc = load_scenario("intersection").with_overrides(seed=1)
    run(RunConfig(sc), sink=sink, quiet=True)
    shield = shield_for("intersection", seed=1)
    dt, n = sc.step_length_s, sc.steps_per_decision
    checked = 0
    for before, after in zip(sink.steps, sink.steps[1:], strict=False):
        if before.applied < 0:
            continue
        ego = before.snapshot.ego
        front = shield.hull_entry_m - ego.dist_to_zone_m
        plans = shield.plans(front, ego.speed_mps)
        row = int(np.flatnonzero(plans.first == before.applied)[0])  # "a, then brake"
        predicted = plans.fronts[row, n]
        observed = shield.hull_entry_m - after.snapshot.ego.dist_to_zone_m
        assert abs(predicted - observed) < 1e-6, (before.time_s, predicted, observed)
        checked += 1
    assert checked > 50 and dt > 0


def _stepped(
    shield: CommitmentShield,
    front_m: float,
    speed_mps: float,
    acc0: np.ndarray,
    then: np.ndarray,
    rel: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """The plans stepped period by period, as SUMO drives them (the reference)."""
    from sumoshield.games.occupancy import HORIZON

    ramp = np.arange(1, shield.n_sub + 1) * shield.dt
    s = np.full(len(acc0), front_m)
    v = np.full(len(acc0), speed_mps)
    chunks = [s[:, None].copy()]
    settled = np.zeros(len(acc0), dtype=bool)
    for t in range(HORIZON):
        acc = acc0 if t == 0 else np.where(s < rel, then, -shield.brake_mps2)
        vs = np.minimum(np.maximum(v[:, None] + acc[:, None] * ramp, 0.0), shield.max_speed_mps)
        ss = s[:, None] + shield.dt * np.cumsum(vs, axis=1)
        chunks.append(ss)
        s, v = ss[:, -1], vs[:, -1]
        settled = (v <= 0.0) & (np.where(s < rel, then, -shield.brake_mps2) <= 0.0)
        if settled.all():
            break
    return np.hstack(chunks), settled


def test_the_plans_in_closed_form_are_the_plans_stepped() -> None:
    """The shield's plans (computed per phase in closed form) are the trajectories
    stepped period by period, for random states, first actions and release points."""
    shield = shield_for("intersection", seed=1)
    rng = np.random.default_rng(7)
    for _ in range(300):
        n = int(rng.integers(1, 12))
        acc0 = rng.choice(shield.accel, n)
        then = rng.choice([-shield.brake_mps2, *shield.accel[1:]], n)
        front = float(rng.uniform(-50.0, 50.0))
        rel = np.where(then < 0, -np.inf, front + rng.uniform(-5.0, 200.0, n))
        speed = float(rng.choice([0.0, rng.uniform(0.0, shield.max_speed_mps)]))
        fronts, settled = shield._drive(front, speed, acc0, then, rel)
        want, want_settled = _stepped(shield, front, speed, acc0, then, rel)
        assert fronts.shape == want.shape
        np.testing.assert_allclose(fronts, want, rtol=0, atol=1e-9)
        assert (settled == want_settled).all()
        # Over a shorter horizon: where every plan comes to rest within it, the same.
        short = int(rng.integers(1, 60))
        fronts, settled, done = shield._drive_for(short, front, speed, acc0, then, rel)
        assert done == (want.shape[1] <= shield.n_sub * short + 1), short
        if done:
            np.testing.assert_allclose(fronts, want, rtol=0, atol=1e-9)
            assert (settled == want_settled).all()


def test_kept_plans_are_the_plans_made_afresh() -> None:
    """The speeds, braking and leader distances kept between decisions
    (``_cruise``, ``_braked_plans``, ``_braked``) give the very floats a shield
    that keeps nothing computes: states revisited in a random order, at speeds that
    repeat (top speed, standstill) and at others."""
    warm = shield_for("intersection-following", delay=2)
    cold = shield_for("intersection-following", delay=2)
    rng = np.random.default_rng(11)
    speeds = [0.0, warm.max_speed_mps, 7.25, *rng.uniform(0.0, warm.max_speed_mps, 5)]
    states = [(float(rng.uniform(-80.0, 120.0)), float(rng.choice(speeds))) for _ in range(60)]
    leaders = [Leader(130.0, 0.0, 2), Leader(160.0, 9.5, 2), Leader(75.0, 4.0, 0)]
    for front, speed in [*states, *states[::-1]]:
        for kept in (cold._cruises, cold._braked_cache, cold._braking):
            kept.clear()
        got, want = warm._simulate(front, speed), cold._simulate(front, speed)
        assert np.array_equal(got.first, want.first)
        assert np.array_equal(got.fronts, want.fronts)
        assert np.array_equal(got.settled, want.settled)
        for lead in leaders:
            cold._braking.clear()
            assert np.array_equal(
                warm.behind_leaders(got, [lead]), cold.behind_leaders(want, [lead])
            )


def test_zone_times_are_the_periods_each_plan_touches_the_zone() -> None:
    """Per plan, the periods in which it may occupy a zone, against a check of
    every period (bisected on the non-decreasing fronts in the shield)."""
    from sumoshield.games.occupancy import FULL, HORIZON

    shield = shield_for("junction")
    rng = np.random.default_rng(5)
    n = shield.n_sub
    for _ in range(100):
        front = float(rng.uniform(-60.0, 60.0))
        plans = shield._simulate(front, float(rng.uniform(0.0, shield.max_speed_mps)))
        for zone in shield.zones:
            b = plans.fronts[:, ::n]
            periods = b.shape[1] - 1
            for row, bits in enumerate(shield._zone_times(plans, zone)):
                want = 0
                for p in range(periods):
                    lo, hi = b[row, p], b[row, p + 1]
                    if hi >= zone.entry_m - EPS_M and lo <= zone.exit_m + EPS_M:
                        want |= 1 << p
                last = b[row, -1]
                inside = zone.entry_m - EPS_M <= last <= zone.exit_m + EPS_M
                if inside if plans.settled[row] else last <= zone.exit_m + EPS_M:
                    want |= FULL ^ ((1 << min(periods, HORIZON - 1)) - 1)
                assert bits == want & FULL, (front, zone.key, row)


def test_the_car_ahead_holds_the_ego_back() -> None:
    """A leader close ahead that may brake as hard as it can: no accelerating into it."""
    shield = shield_for("intersection-following", delay=2)
    ego = ego_at(shield, 100.0, 10.0)
    near = DelayedView(2, (DelayedObservation(leader(112.0, 10.0), 2, False),))
    far = DelayedView(2, (DelayedObservation(leader(190.0, 10.0), 2, False),))
    mask_near, _ = shield.allowed(ego, near)
    mask_far, _ = shield.allowed(ego, far)
    assert mask_far >> 2 & 1  # far ahead: accelerating is fine
    assert not mask_near >> 2 & 1  # close: not
    assert mask_near & 1  # and braking stays allowed
    # A leader behind the ego is a follower: not the ego's shield's business.
    behind = DelayedView(2, (DelayedObservation(leader(90.0, 10.0), 2, False),))
    assert shield.allowed(ego, behind)[0] == shield.allowed(ego, DelayedView(2, ()))[0]
    # Front ahead but back behind the ego's front: beside it, on a lane it leaves the
    # ego's lanes by (the next lane of the edge), not ahead (with it the set was empty).
    beside = DelayedView(2, (DelayedObservation(leader(102.0, 0.0), 2, False),))
    assert shield.allowed(ego, beside)[0] == shield.allowed(ego, DelayedView(2, ()))[0]


def test_the_fail_safe_inside_a_zone_does_not_drive_into_the_car_ahead() -> None:
    """Inside a zone with no safe action, the fail-safe drives the ego out, unless a
    car seen ahead is within its reach; at a standstill that reach is what one
    period of accelerating and braking again covers, not 0 (with 0, a car stopped
    0.2 m ahead was rear-ended, measured on a generated grid)."""
    shield = shield_for("intersection-following", delay=0)
    zone = shield.zones[0]
    front = (zone.entry_m + zone.exit_m) / 2
    for speed, gap, drives in [(0.0, 0.2, False), (0.0, 0.6, False), (0.0, 5.0, True),
                               (10.0, 20.0, False), (10.0, 40.0, True)]:  # fmt: skip
        shield._leader_backs = [front + gap]
        assert shield.inside(ego_at(shield, front, speed)) is drives, (speed, gap)
    shield._leader_backs = []
    assert shield.inside(ego_at(shield, front, 0.0))
    assert not shield.inside(ego_at(shield, zone.entry_m - 1.0, 0.0))  # not in a zone


def test_a_car_that_passed_the_ego_on_a_lane_leaving_its_lanes_is_no_leader() -> None:
    """Seen beside the ego (back not ahead of its front) on a lane by which it leaves
    the ego's lanes, a car that then moves ahead there is still beside it, not a car
    just ahead (on ingolstadt7 such cars, passing the ego waiting at its internal
    waiting position, ran its set empty); back in the ego's lanes it is a leader."""
    shield = shield_for("intersection-following", delay=0)
    ego = ego_at(shield, 100.0, 0.0)
    free = shield.allowed(ego, DelayedView(0, ()))[0]

    def seen(front: float, diverging: bool) -> DelayedView:
        car = dataclasses.replace(leader(front, 0.0), diverging=diverging)
        return DelayedView(0, (DelayedObservation(car, 0, False),))

    assert shield.allowed(ego, seen(103.0, True))[0] == free  # beside: back at 98
    assert shield.allowed(ego, seen(105.3, True))[0] == free  # still beside, now ahead
    assert shield.allowed(ego, seen(105.3, False))[0] != free  # in the ego's lane
    fresh = shield_for("intersection-following", delay=0)
    assert fresh.allowed(ego, seen(105.3, True))[0] != free  # never seen beside: a leader


def test_crossing_traffic_holds_the_ego_back() -> None:
    """A crossing car about to enter its zone: the ego near the junction may not go."""
    shield = shield_for("intersection", delay=0)
    zone = next(z for z in shield.zones if z.key == "west_east")
    ego = ego_at(shield, zone.entry_m - 12.0, 10.0)
    car = RoadUser(
        "west_east.0", RoadUserKind.VEHICLE, "west_east", 0.0, 0.0, 90.0, 13.0, 5.0,
        10.0, 10.0,
    )  # fmt: skip
    busy = DelayedView(0, (DelayedObservation(car, 0, False),))
    mask, _ = shield.allowed(ego, busy)
    assert mask == 0b001  # only braking keeps a way out
    empty, _ = shield.allowed(ego, DelayedView(0, ()))
    assert empty == 0b111


def test_least_change() -> None:
    assert least_change(0b011, 2) == 1
    assert least_change(0b001, 2) == 0
    assert least_change(0b100, 0) == 2


def test_two_cars_one_leaving_one_coming_do_not_empty_the_set() -> None:
    """The configuration that once emptied the intersection of per-car shields
    (intersection, flows inserted 100 m on, stress, delay 0, seed 20953)."""
    sc = load_scenario("intersection").with_overrides(delay=0, seed=20953)
    flows = tuple(dataclasses.replace(f, depart_pos_m=100.0) for f in sc.flows)
    sc = dataclasses.replace(sc, flows=flows)
    r = run(RunConfig(sc, others=OthersMode.STRESS), quiet=True)
    assert (r.collisions, r.empty_allowed_steps) == (0, 0)


def test_intersection_following_is_shielded() -> None:
    """The car ahead and crossing traffic at once, real SUMO: no collision, no empty
    set, and the reckless ego alone runs into the car ahead."""
    for seed in (0, 1, 2):
        sc = load_scenario("intersection-following").with_overrides(seed=seed)
        r = run(RunConfig(sc), quiet=True)
        assert (r.collisions, r.empty_allowed_steps) == (0, 0)
    # Seed 2: one whose car ahead the reckless ego meets (the flows' own streams).
    reckless = run(RunConfig(sc, shielded=False), quiet=True)
    assert any(c[2].startswith("ahead.") for c in reckless.collision_records)


def test_compare_rss_tool_runs() -> None:
    """tools/compare_rss.py (the shield's side; ad-rss is not a dependency)."""
    import subprocess

    out = subprocess.run(
        [sys.executable, "tools/compare_rss.py", "--no-rss", "--speeds", "10", "--delays", "1"],
        capture_output=True, text=True, check=True, timeout=120,
    )  # fmt: skip
    row = out.stdout.strip().splitlines()[-1].split()
    assert row[:3] == ["1", "10.0", "10.0"] and 0.0 < float(row[3]) < float(row[4])


@pytest.fixture(scope="module")
def merging(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A flow that turns into the ego's exit edge (its cars may merge in just ahead
    of the ego, ignoring it) and a crossing flow, on a priority grid."""
    from tests.sim.generated import PRIORITY_GRID, grid_scenario, netgenerate, vehicle_flow

    root = tmp_path_factory.mktemp("merge")
    netgenerate(root / "g.net.xml", *PRIORITY_GRID)
    text = grid_scenario("g.net.xml", 120.0, 5.0)
    text += vehicle_flow("turning", ["A1B1", "B1B2"], 600.0)
    text += vehicle_flow("crossing", ["C1B1", "B1A1"], 400.0)
    (root / "merge.toml").write_text(text, encoding="utf-8")
    return root / "merge.toml"


@pytest.mark.parametrize(
    ("others", "delay", "seeds"),
    [(OthersMode.SUMO, 0, (0, 1, 2)), (OthersMode.STRESS, 2, (8, 3, 2))],
)
def test_traffic_merging_in_ahead_of_the_ego_is_shielded(
    merging: Path, others: OthersMode, delay: int, seeds: tuple[int, ...]
) -> None:
    """Cars that turn into the ego's lane ahead of it: the merge zone stays occupied
    from a car's first possible arrival until it is seen past it (then it is the
    car ahead), so the ego never meets one there nor runs empty behind one it did
    not see merge yet (stress seed 8 runs empty without the upward closure)."""
    for seed in seeds:
        sc = load_scenario(merging).with_overrides(seed=seed, delay=delay)
        r = run(RunConfig(sc, others=others), quiet=True)
        assert (r.collisions, r.empty_allowed_steps) == (0, 0), (seed, r.collision_records)


def test_merging_traffic_is_dangerous_and_refused_unless_composed(merging: Path) -> None:
    from tests.conftest import run_cli

    reckless = [
        run(RunConfig(load_scenario(merging).with_overrides(seed=s), shielded=False), quiet=True)
        for s in (3, 6)  # seed 6 meets a merging car (the flows' own streams)
    ]
    assert any(c[1].startswith("turning.") or c[2].startswith("turning.")
               for r in reckless for c in r.collision_records)  # fmt: skip
    out = run_cli("run", str(merging), "--info-model", "full-state", "--json")
    assert out.returncode == 2
    assert out.stderr.strip().splitlines() == [
        "sumoshield: error: In scenario merge.toml, flow 'turning' drives into the ego's "
        "lane on B1B2_0 after the ego's first edge: a car merging in ahead of the ego is "
        "modelled only by the composed shield (this run's shield is full-state). Set "
        "own_edge_traffic = \"drop\" to drop the demand's vehicles on the ego's edges, or "
        "choose a route for the ego that such traffic joins only on its first edge."
    ]


def test_a_car_joining_behind_the_ego_start_is_a_follower(tmp_path: Path) -> None:
    """A stream that U-turns onto the ego's first lane behind where SUMO inserts the
    ego meets it only behind it: no zone there (the ego does not start inside one,
    which made the fail-safe drive it into crossing traffic on cologne1), and the
    shielded runs are safe."""
    from sumoshield.abstraction.binding import ShieldCache
    from tests.sim.generated import PRIORITY_GRID, grid_scenario, netgenerate, vehicle_flow

    netgenerate(tmp_path / "g.net.xml", *PRIORITY_GRID)
    text = grid_scenario("g.net.xml", 90.0, 5.0)
    text += vehicle_flow("uturn", ["B1B0", "B0B1"], 300.0, ignore_foe_prob=0.0)
    text += vehicle_flow("crossing", ["C1B1", "B1A1"], 300.0)
    (tmp_path / "u.toml").write_text(text, encoding="utf-8")
    sc = load_scenario(tmp_path / "u.toml")
    g = ShieldCache().geometry(sc)
    assert "uturn" in g.in_lane and g.vehicle_conflict("uturn") is None
    for seed in (0, 1):
        r = run(RunConfig(sc.with_overrides(seed=seed, delay=2)), quiet=True)
        assert (r.collisions, r.empty_allowed_steps) == (0, 0)
