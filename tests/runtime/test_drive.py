"""The loop over a scripted fake simulator: no SUMO, no shield files."""

from __future__ import annotations

import dataclasses

from sumoshield.runtime.loop import NullSink, RunConfig, drive, fail_safe_acceleration
from sumoshield.sim.ids import EGO_ID
from sumoshield.sim.scenario import RoadUserKind, load_scenario
from sumoshield.sim.snapshot import CollisionRecord, RoadUser, Snapshot
from tests.sim.fakes import FakeSession, scripted_snapshots


def _user(uid: str, t: float, speed: float = 10.0) -> RoadUser:
    return RoadUser(uid, RoadUserKind.VEHICLE, uid, 0.0, -50.0 + speed * t, 0.0, speed, 5.0,
                    50.0 - speed * t, 10.0)  # fmt: skip


def test_unshielded_loop_counts_steps_and_collisions_once() -> None:
    scenario = load_scenario("intersection")
    snaps = [
        Snapshot(round(0.5 * i, 6), _user("ego", 0.5 * i), (_user("west_east.0", 0.5 * i),))
        for i in range(20)
    ]
    hit = CollisionRecord(3.1, EGO_ID, "west_east.0", "junction", ":C_0_0", 1.0)
    sim = FakeSession(
        scripted_snapshots(snaps), collisions_at={3.1: (hit,), 3.2: (hit,)}, arrive_at_s=6.0
    )
    result = drive(RunConfig(scenario, shielded=False), None, sim, NullSink())
    assert result.steps == 12  # decisions at 0.0, 0.5, ..., 5.5; arrived at 6.0
    assert result.collisions == 1  # SUMO repeats a collision every step: one pair
    assert result.interventions == 0
    # SUMO lets a collided car drive on: reaching the route's end is no arrival then.
    assert not result.arrived and result.ego_travel_time_s is None
    clean = drive(
        RunConfig(scenario, shielded=False),
        None,
        FakeSession(scripted_snapshots(snaps), arrive_at_s=6.0),
        NullSink(),
    )
    assert clean.arrived and clean.ego_travel_time_s == 6.0 and clean.collisions == 0
    # The reckless agent accelerates towards its target speed.
    assert sim.accelerations[0] == (0.0, scenario.ego.accel_mps2)


def test_with_nothing_allowed_the_ego_stops_before_its_zone_and_leaves_it_inside() -> None:
    scenario = load_scenario("intersection")
    before = _user("ego", 0.0)  # 50 m before its zone
    inside = dataclasses.replace(before, dist_to_zone_m=-3.0)
    assert fail_safe_acceleration(before, scenario) == -scenario.ego.emergency_decel_mps2
    assert fail_safe_acceleration(inside, scenario) == scenario.ego.accel_mps2


def test_each_decision_step_shows_its_verdict() -> None:
    from sumoshield.runtime.loop import EgoDriver, ego_verdict
    from sumoshield.runtime.traffic import Verdict
    from sumoshield.sim.backend import EgoVerdict

    def verdict(proposed: int, action: int, allowed: int) -> Verdict:
        return Verdict(proposed, action, allowed, None, 0, 0)

    assert ego_verdict(None) is EgoVerdict.UNSHIELDED
    assert ego_verdict(verdict(2, 2, 0b111)) is EgoVerdict.KEPT
    assert ego_verdict(verdict(2, 0, 0b001)) is EgoVerdict.INTERVENED
    assert ego_verdict(verdict(2, -1, 0)) is EgoVerdict.FAIL_SAFE
    scenario = load_scenario("intersection")
    snaps = [Snapshot(round(0.5 * i, 6), _user("ego", 0.5 * i), ()) for i in range(8)]
    sim = FakeSession(scripted_snapshots(snaps), arrive_at_s=3.0)
    drive(RunConfig(scenario, shielded=False), None, sim, NullSink())
    assert sim.verdicts == [(0.5 * i, EgoVerdict.UNSHIELDED) for i in range(6)]
    # With each verdict the observations it was decided on: none known for k steps.
    k = scenario.delay_steps
    assert [g for _, g in sim.ghosts] == [None] * k + [()] * (6 - k)
    by_sumo = FakeSession(scripted_snapshots(snaps), arrive_at_s=3.0)
    drive(RunConfig(scenario, ego_driver=EgoDriver.SUMO), None, by_sumo, NullSink())
    assert by_sumo.verdicts == []  # SUMO's driver has no verdict to show
