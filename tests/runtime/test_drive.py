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


def test_tally_measures_waiting_the_closest_approach_and_the_traffic() -> None:
    from sumoshield.runtime.loop import STOPPED_MPS, Tally

    def ego(t: float, speed: float) -> RoadUser:
        return dataclasses.replace(_user(EGO_ID, t), speed_mps=speed)

    near = dataclasses.replace(_user("west_east.0", 0.0), x_m=3.0, y_m=-46.0)  # 5 m off
    tally = Tally()
    tally.add(Snapshot(0.5, ego(0.0, 0.0), (near,)), (), None)  # waiting
    tally.add(Snapshot(1.0, ego(0.0, STOPPED_MPS), ()), (), None)  # not slower: moving
    tally.add(Snapshot(1.5, ego(0.0, 5.0), ()), (), 1.7)  # arrives within the period
    got = tally.fields(decision_period_s=0.5)
    assert got == {
        "collisions": 0,
        "arrived": True,
        "ego_travel_time_s": 1.2,  # from the first decision step to the arrival
        "waited_s": 0.5,
        "min_distance_m": 5.0,
        "road_users_mean": 0.33,
        "collision_records": (),
    }
    assert Tally().fields(0.5)["min_distance_m"] is None  # nobody seen


def test_the_recording_metadata_and_the_result_say_the_same_run() -> None:
    from typing import Any

    from sumoshield.runtime.loop import RunResult

    class Started(NullSink):
        def start(self, config: Any, meta: dict[str, Any], *args: Any) -> None:
            self.meta = meta

    scenario = load_scenario("intersection").with_overrides(seed=5, delay=1)
    snaps = [Snapshot(round(0.5 * i, 6), _user(EGO_ID, 0.5 * i), ()) for i in range(8)]
    sink = Started()
    result = drive(
        RunConfig(scenario, shielded=False),
        None,
        FakeSession(scripted_snapshots(snaps), arrive_at_s=3.0),
        sink,
    )
    shared = sink.meta.keys() & {f.name for f in dataclasses.fields(RunResult)}
    assert shared == {
        "scenario", "seed", "delay", "info_model", "shielded", "shield_delay", "unsound",
        "others", "ego_driver", "assumptions",
    }  # fmt: skip
    assert {k: sink.meta[k] for k in shared} == {k: getattr(result, k) for k in shared}
    assert (result.seed, result.delay, result.shielded) == (5, 1, False)
