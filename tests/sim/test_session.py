"""Real libsumo runs: collisions are reported, observations are consistent."""

from __future__ import annotations

import subprocess
import sys

from sumoshield.sim.ids import EGO_ID
from sumoshield.sim.scenario import RoadUserKind, Scenario, load_scenario
from sumoshield.sim.session import OthersMode, SumoSession
from sumoshield.sim.snapshot import RoadUser
from sumoshield.sim.stress import stress_bounds
from tests.conftest import REPO


def _run_constant(
    scenario: Scenario, others: OthersMode = OthersMode.SUMO
) -> set[tuple[frozenset[str], str]]:
    hits: set[tuple[frozenset[str], str]] = set()
    with SumoSession(scenario, others=others) as sim:
        sim.set_ego_speed_profile(0.0)
        while sim.time_s < scenario.duration_s and not sim.ego_arrived:
            snap = sim.observe()
            if snap is not None:
                assert abs(snap.ego.speed_mps - scenario.ego.depart_speed_mps) < 1e-6
            for _ in range(scenario.steps_per_decision):
                for c in sim.step():
                    if EGO_ID in c.pair:
                        hits.add((c.pair, c.kind))
    return hits


def _collides(name: str, kind: str) -> bool:
    """Some seed in 0..9 makes the ego at a constant speed collide in dense traffic."""
    scenario = load_scenario(name).with_overrides(density_scale=3.0)
    return any(
        any(k == kind for _, k in _run_constant(scenario.with_overrides(seed=seed)))
        for seed in range(10)
    )


def test_junction_collision_is_reported() -> None:
    assert _collides("intersection", "junction")


def test_pedestrian_collision_is_reported() -> None:
    assert _collides("crosswalk", "crossing")


def test_observe_distances_and_ego_control() -> None:
    scenario = load_scenario("intersection")
    with SumoSession(scenario) as sim:
        assert sim.observe() is None
        while sim.observe() is None:
            sim.step()
        snap = sim.observe()
        assert snap is not None
        # Front at lane position ~0 of the 242.8 m approach; zone entry at 244.65.
        assert 230.0 < snap.ego.dist_to_zone_m <= 244.65
        sim.set_ego_speed_profile(2.0)
        v0 = sim.ego_speed_mps
        for _ in range(scenario.steps_per_decision):
            sim.step()
        after = sim.observe()
        assert after is not None
        assert after.ego.speed_mps == sim.ego_speed_mps
        assert abs(after.ego.speed_mps - (v0 + 1.0)) < 1e-6
        for o in after.others:
            assert o.kind is RoadUserKind.VEHICLE
            assert o.speed_mps <= 13.89 * 1.2 + 1e-6


def test_stress_respects_bounds() -> None:
    scenario = load_scenario("intersection").with_overrides(seed=1)
    tops = {f.id: stress_bounds(f).top_speed_mps for f in scenario.flows}
    with SumoSession(scenario, others=OthersMode.STRESS) as sim:
        for _ in range(400):
            sim.step()
            snap = sim.observe()
            for o in () if snap is None else snap.others:
                assert 0.0 <= o.speed_mps <= tops[o.stream_id] + 1e-6


def test_libsumo_import_prints_nothing() -> None:
    code = (
        "from sumoshield.sim.session import import_libsumo, SumoSession\n"
        "from sumoshield.sim.scenario import load_scenario\n"
        "import_libsumo()\n"
        "s = load_scenario('crosswalk')\n"
        "with SumoSession(s) as sim:\n"
        "    [sim.step() for _ in range(20)]\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, check=True
    )
    assert out.stdout == ""


def _user(dist: float) -> RoadUser:
    return RoadUser("ego", RoadUserKind.VEHICLE, "ego", 0.0, 0.0, 0.0, 10.0, 5.0, dist, 10.0)


def test_zone_convention() -> None:
    assert _user(1.0).before_zone
    assert _user(0.0).in_zone and _user(-15.0).in_zone
    assert _user(-15.01).past_zone
