"""The scripted simulator the runtime's tests run on (``tests/sim/fakes.py``)."""

from __future__ import annotations

from sumoshield.sim.scenario import RoadUserKind
from sumoshield.sim.snapshot import RoadUser, Snapshot
from tests.sim.fakes import FakeSession, scripted_snapshots


def _user(dist: float) -> RoadUser:
    return RoadUser("ego", RoadUserKind.VEHICLE, "ego", 0.0, 0.0, 0.0, 10.0, 5.0, dist, 10.0)


def test_fake_session_replays_script() -> None:
    snaps = [Snapshot(0.0, _user(20.0), ()), Snapshot(0.5, _user(15.0), ())]
    fake = FakeSession(scripted_snapshots(snaps), arrive_at_s=1.0)
    fake.set_ego_speed_profile(-4.5)
    for _ in range(5):
        fake.step()
    snap = fake.observe()
    assert snap is not None and snap.ego.dist_to_zone_m == 15.0
    assert fake.accelerations == [(0.0, -4.5)]
    assert not fake.ego_arrived
    for _ in range(5):
        fake.step()
    assert fake.ego_arrived
