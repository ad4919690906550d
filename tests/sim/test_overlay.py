"""The shield drawn in sumo-gui (:mod:`sumoshield.sim.overlay`), checked through TraCI
against the real ``sumo`` binary (its ``poi`` and ``polygon`` domains are sumo-gui's),
and a headless libsumo run that draws nothing."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import pytest

from sumoshield.runtime.loop import NullSink, RunConfig, drive
from sumoshield.sim.backend import Backend, EgoVerdict, SumoLaunch
from sumoshield.sim.overlay import PREFIX, Observed, ShieldOverlay
from sumoshield.sim.scenario import RoadUserKind, Scenario, load_scenario
from sumoshield.sim.session import SumoSession, Watched
from sumoshield.sim.snapshot import RoadUser, Snapshot

GHOST = f"{PREFIX}ghost."
Point = tuple[float, float]


def _short(name: str, duration_s: float, seed: int = 0) -> Scenario:
    scenario = dataclasses.replace(load_scenario(name), duration_s=duration_s)
    return scenario.with_overrides(seed=seed)


class Drawn(Watched):
    """A TraCI session whose decision steps are drawn by an overlay (as in sumo-gui,
    without the view: ``sumo`` has no ``gui`` domain), and what was drawn each step."""

    def __init__(self, sim: SumoSession) -> None:
        super().__init__(sim)
        self.session = sim
        self.overlay = ShieldOverlay(sim.scenario, sim.geometry)
        self.snapshots: list[Snapshot] = []
        self.steps: list[
            tuple[int, tuple[Observed, ...] | None, dict[str, tuple[float, float]]]
        ] = []

    def observe(self) -> Snapshot | None:
        snap = self.sim.observe()
        if snap is not None:
            self.snapshots.append(snap)
        return snap

    def show_verdict(self, verdict: EgoVerdict, ghosts: Sequence[Observed] | None) -> None:
        self.sim.show_verdict(verdict, ghosts)  # headless: draws nothing itself
        api = self.session.api
        self.overlay.draw_belief(api, ghosts)
        drawn = {
            pid: tuple(api.poi.getPosition(pid))
            for pid in api.poi.getIDList()
            if pid.startswith(GHOST) and not pid.endswith(".label")
        }
        self.steps.append(
            (len(self.snapshots) - 1, None if ghosts is None else tuple(ghosts), drawn)
        )


@pytest.mark.parametrize(("name", "seed"), [("intersection", 0), ("crosswalk", 2)])
def test_ghosts_are_drawn_each_decision_step_at_the_delayed_positions(name: str, seed: int) -> None:
    scenario = _short(name, 90.0, seed)
    config = RunConfig(scenario, shielded=False, sumo=SumoLaunch(Backend.TRACI))
    with SumoSession(scenario, launch=config.sumo) as sim:
        drawn = Drawn(sim)
        drive(config, None, drawn, NullSink())
        zones = {z.id for z in drawn.overlay.zones}
        assert zones and zones <= set(sim.api.polygon.getIDList())
    k = scenario.delay_steps
    assert [g is None for _, g, _ in drawn.steps[:k]] == [True] * k  # nothing known yet
    removed = 0
    previous: set[str] = set()
    for index, ghosts, pois in drawn.steps[k:]:
        assert ghosts is not None
        expected = {}
        for obs in ghosts:
            assert obs.age == k
            then = {u.id: u for u in drawn.snapshots[index - obs.age].others}[obs.user.id]
            expected[f"{GHOST}{obs.user.id}"] = (then.x_m, then.y_m)
        assert pois == expected  # every ghost, exactly where it was k steps ago
        removed += len(previous - set(pois))
        previous = set(pois)
    moved = [
        pid for (_, _, a), (_, _, b) in zip(drawn.steps, drawn.steps[1:], strict=False)
        for pid in a.keys() & b.keys() if a[pid] != b[pid]
    ]  # fmt: skip
    assert moved and removed  # ghosts follow their road users, and go when they go


def test_a_headless_run_draws_nothing() -> None:
    scenario = _short("crosswalk", 70.0)
    config = RunConfig(scenario, shielded=False)
    with SumoSession(scenario) as sim:
        result = drive(config, None, sim, NullSink())
        assert result.steps > 20 and result.road_users_mean > 0  # decision steps, with users
        assert sim.api.poi.getIDList() == () and sim.api.polygon.getIDList() == ()


def test_a_believed_region_reaches_the_zone_at_the_top_speed_over_the_age() -> None:
    scenario = load_scenario("intersection")
    with SumoSession(scenario, launch=SumoLaunch(Backend.TRACI)) as sim:
        overlay = ShieldOverlay(scenario, sim.geometry)
    c = sim.geometry.vehicles[0]
    flow = {f.id: f for f in scenario.flows}[c.stream_id]
    top = min(c.top_speed_mps, flow.max_speed_mps * flow.speed_factor_max)
    reach = top * 2 * scenario.decision_period_s  # two decision steps old
    size = c.zone_length_m, flow.length_m
    user = _vehicle(c.stream_id, reach - 0.1, *size)
    assert [(key, inside) for key, _, inside in overlay.believed(user, 2)] == [(c.key, True)]
    far = _vehicle(c.stream_id, reach + 0.1, *size)
    assert [inside for _, _, inside in overlay.believed(far, 2)] == [False]
    assert [inside for _, _, inside in overlay.believed(far, 3)] == [True]  # older: farther
    past = _vehicle(c.stream_id, -(c.zone_length_m + flow.length_m) - 0.1, *size)
    assert [inside for _, _, inside in overlay.believed(past, 2)] == [False]  # it has passed


def _vehicle(stream: str, dist_m: float, zone_m: float, length_m: float) -> RoadUser:
    return RoadUser(
        id=f"{stream}.0", kind=RoadUserKind.VEHICLE, stream_id=stream, x_m=0.0, y_m=0.0,
        angle_deg=0.0, speed_mps=5.0, length_m=length_m, dist_to_zone_m=dist_m,
        zone_length_m=zone_m,
    )  # fmt: skip
