"""The composed shield's vehicle occupancy times against SUMO.

Drive the bundled junction (crossing cars on two lanes of the major road), and a
three-lane grid whose drivers change lanes, in real SUMO, SUMO's drivers and
stress-mode ones, the ego held back far before its first junction.
For every observation of a crossing vehicle, :meth:`KindOccupancy.user_times`
(the cell's times less :class:`~sumoshield.games.occupancy.VehicleWindows`, what
the observed point itself cannot do) must hold every later SUMO step in which the
vehicle is in its zone. Seeds 1100-1101 were not looked at when the window was made.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from sumoshield.abstraction.binding import ShieldCache
from sumoshield.games.occupancy import HORIZON
from sumoshield.runtime.commitment import CommitmentShield
from sumoshield.runtime.loop import RunConfig, bind
from sumoshield.sim.scenario import RoadUserKind, load_scenario
from sumoshield.sim.session import OthersMode, SumoSession
from tests.sim.test_lane_changes import FLOWS, _grid3


def contained(seed: int, others: OthersMode, scenario: str | Path = "junction") -> int:
    """Steps of vehicles in their zones checked; raises on one outside its times."""
    base = load_scenario(scenario).with_overrides(seed=seed)
    sc = dataclasses.replace(base, duration_s=min(base.duration_s, 70.0))
    bound = bind(RunConfig(sc), ShieldCache(), quiet=True)
    assert bound is not None
    kind = CommitmentShield(bound).kinds[RoadUserKind.VEHICLE]
    period = sc.decision_period_s
    pending: dict[tuple[str, str], list[tuple[float, int]]] = {}  # (seen at, times)
    checked = 0
    with SumoSession(sc, others, geometry=bound.geometry) as sim:
        while sim.time_s < sc.duration_s:
            sim.set_ego_speed_profile(-4.5)  # the ego stops far before the junction
            snap = sim.observe()
            sim.step()
            if snap is None:
                continue
            for user in snap.others:
                if user.kind is not RoadUserKind.VEHICLE:
                    continue
                for u in user.at_places():
                    key = (u.id, u.stream_id)
                    if -u.zone_length_m <= u.dist_to_zone_m <= 0.0:
                        for t0, times in pending.get(key, ()):
                            elapsed = (snap.time_s - t0) / period
                            t = min(int(elapsed + 1e-9), HORIZON - 1)
                            boundary = abs(elapsed - round(elapsed)) < 1e-6 and t > 0
                            assert times >> t & 1 or (boundary and times >> (t - 1) & 1), (
                                f"{u.id} in its zone {u.stream_id} at {snap.time_s:.1f} s, "
                                f"period {t} after {t0:.1f} s: not in {times:b}"
                            )
                            checked += 1
                    got = dict(kind.user_times(u, 0)).get(u.stream_id)
                    if got is None:
                        continue
                    seen = pending.setdefault(key, [])
                    seen.append((snap.time_s, got))
                    del seen[:-60]  # the last 30 s of observations
    return checked


@pytest.mark.parametrize("others", [OthersMode.SUMO, OthersMode.STRESS])
@pytest.mark.parametrize("seed", [1100, 1101])
def test_vehicle_times_contain_sumo(seed: int, others: OthersMode) -> None:
    # Crude mutations of the window (no acceleration, or no braking, assumed of the
    # vehicles) fail it in stress mode; finer ones are for the unit test
    # (tests/games/test_occupancy.py), since neither SUMO's drivers nor stress ones
    # drive at the bounds' very edge here.
    assert contained(seed, others) > 1000  # cars crossed their zones, observed before


@pytest.fixture(scope="module")
def grid3(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The three-lane grid of ``test_lane_changes``: SUMO's drivers change lanes
    (``d`` jumps up where they commit to a later zone; near the zones, where the
    window's last period is used, this grid has no jump: ``near_jump_m`` is 0)."""
    return _grid3(tmp_path_factory.mktemp("grid3w"), FLOWS, 500.0, 70.0, 20.0)


@pytest.mark.parametrize("others", [OthersMode.SUMO, OthersMode.STRESS])
def test_vehicle_times_contain_sumo_changing_lanes(grid3: Path, others: OthersMode) -> None:
    assert contained(1102, others, grid3) > 300
