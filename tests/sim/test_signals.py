"""Traffic lights: fixed-time programs predicted, streams held at red, the ego's own red.

The generated grid (netgenerate's guessed traffic lights, static programs) is
what a user brings; SUMO runs it, and the checks compare with what SUMO does.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import pytest

from sumoshield.abstraction.binding import ShieldCache
from sumoshield.runtime import commitment
from sumoshield.runtime.delay import DelayInjector
from sumoshield.runtime.loop import NullSink, RunConfig, bind, drive, run
from sumoshield.sim.ids import EGO_ID
from sumoshield.sim.scenario import DelayMode, RightOfWay, load_scenario
from sumoshield.sim.session import OthersMode, SumoSession
from sumoshield.sim.signals import (
    EGO_MAY_CROSS,
    SignalPlan,
    held_until,
    read_plans,
    yields_until,
)
from tests.sim.generated import decide_while_waiting, grid_scenario, netgenerate, vehicle_flow
from tests.sinks import Masks

PLAN = SignalPlan("J", (10.0, 3.0, 12.0), ("Gr", "yr", "rG"), anchor_phase=0, anchor_end_s=10.0)
"""Link 0: green 0-10 s, yellow 10-13 s, red 13-25 s; link 1 red 0-13 s, green 13-25 s."""


def test_a_fixed_time_plan_repeats_its_phases() -> None:
    # SUMO reports a phase up to and including its end, the next one a step later.
    assert PLAN.state(0, 0.1) == "G" and PLAN.state(0, 10.0) == "G"
    assert PLAN.state(0, 10.1) == "y" and PLAN.state(0, 13.1) == "r"
    assert PLAN.state(0, 25.0) == "r" and PLAN.state(0, 25.1) == "G"
    assert PLAN.state(0, 25.0 + 14.0) == "r"
    assert PLAN.state(1, -1.0) == "G"  # the past: 24 s into the cycle before
    assert PLAN.phase_at(50.0 + 11.0) == (1, 63.0)


def test_red_until() -> None:
    assert PLAN.red_until(0, 14.0, 20.0) == 25.0  # red since 14 s: reported until 25 s
    assert PLAN.red_until(0, 12.0, 20.0) == -math.inf  # yellow at 12 s: not held
    assert PLAN.red_until(1, 1.0, 5.0) == 13.0
    always = SignalPlan("K", (5.0, 5.0), ("r", "r"), 0, 5.0)
    assert always.red_until(0, 0.0, 1.0) == math.inf
    assert held_until({"J": PLAN}, (("J", 0), ("J", 1)), 14.0, 20.0) == -math.inf
    assert held_until({"J": PLAN}, (("J", 0),), 14.0, 20.0) == 25.0
    assert held_until({}, (("J", 0),), 14.0, 20.0) == -math.inf  # not a fixed-time light
    assert held_until({"J": PLAN}, (), 14.0, 20.0) == -math.inf


FLOWS = {"west_east": ["A1B1", "B1C1"], "east_west": ["C1B1", "B1A1"]}


@pytest.fixture(scope="module")
def tls_grid(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("tls")
    grid = ("--grid", "--grid.number", "3", "--grid.length", "150", "--default.speed", "13.89")
    netgenerate(root / "tls.net.xml", *grid, "--default.lanenumber", "2", "--tls.guess", "true")
    text = grid_scenario("tls.net.xml", 150.0, 20.0, "delay_steps = 2\n")
    for fid, route in FLOWS.items():
        text += vehicle_flow(fid, route, 700.0, ignore_foe_prob=0.0)
    (root / "tls.toml").write_text(text)
    return root / "tls.toml"


def test_plans_predict_sumo(tls_grid: Path) -> None:
    sc = load_scenario(tls_grid)
    with SumoSession(sc, OthersMode.SUMO) as sim:
        plans = read_plans(sim.api)
        assert "B1" in plans
        checked = 0
        while sim.time_s < 200.0:
            sim.step()
            for tid, plan in plans.items():
                state = sim.api.trafficlight.getRedYellowGreenState(tid)
                assert state == plan.states[plan.phase_at(sim.time_s)[0]], (tid, sim.time_s)
                checked += 1
    assert checked > 1000


def test_the_geometry_knows_the_links(tls_grid: Path) -> None:
    g = ShieldCache().geometry(load_scenario(tls_grid))
    assert g.ego_stops and g.ego_stops[0][0] == "B1"
    for c in g.vehicles:
        assert c.signal_links and all(t == "B1" for t, _ in c.signal_links)
        assert c.stop_d_m >= 0.0


class Checked:
    """A SumoSession that checks, every step, that the ego enters a junction only
    on a state that lets it, and that no vehicle the shield holds at red is in its
    zone before the red ends."""

    def __init__(self, sim: SumoSession) -> None:
        self.sim = sim
        self.lane = ""
        self.crossings = 0
        self.held_checked = 0
        self.phantoms = 0

    def __getattr__(self, name: str) -> Any:
        return getattr(self.sim, name)

    def step(self) -> Any:
        out = self.sim.step()
        ls = self.sim.api
        if EGO_ID in ls.vehicle.getIDList():
            lane = ls.vehicle.getLaneID(EGO_ID)
            if lane.startswith(":") and not self.lane.startswith(":"):
                for tid, link, _ in self.sim.geometry.ego_stops:
                    plan = self.sim.signal_plans()[tid]
                    state = plan.state(link, self.sim.time_s)
                    if self.lane and lane.startswith(f":{tid}_"):
                        assert state in EGO_MAY_CROSS, (self.sim.time_s, state)
                        self.crossings += 1
            self.lane = lane
        # Phantoms: a vehicle SUMO inserts while its stream is held is held too (the
        # shield cleared its zone's periods for the phantoms).
        for uid in ls.simulation.getDepartedIDList():
            c = self.sim.geometry.vehicle_conflict(uid.rpartition(".")[0])
            if c is None:
                continue
            now = self.sim.time_s
            until = held_until(self.sim.signal_plans(), c.signal_links, now, now)
            if until > now:
                HELD[uid] = min(until, HELD.get(uid, math.inf))
                self.phantoms += 1
        for uid, until in list(HELD.items()):
            if self.sim.time_s >= until or uid not in ls.vehicle.getIDList():
                del HELD[uid]
                continue
            snap_d = self._d(uid)
            self.held_checked += 1
            assert snap_d is None or snap_d > 0.0, (uid, self.sim.time_s, until, snap_d)
        return out

    def _d(self, uid: str) -> float | None:
        ls = self.sim.api
        stream = uid.rpartition(".")[0]
        c = self.sim.geometry.vehicle_conflict(stream)
        if c is None:
            return None
        return c.dist_to_zone(ls.vehicle.getLaneID(uid), ls.vehicle.getLanePosition(uid))


HELD: dict[str, float] = {}
"""Per vehicle the shield held at red, when its red ends (filled by ``held_spy``)."""


@pytest.fixture
def held_spy(monkeypatch: pytest.MonkeyPatch) -> None:
    """Record in :data:`HELD` every vehicle the composed shield holds at red."""
    original = commitment.CommitmentShield._hold

    def spy(
        self: commitment.CommitmentShield,
        occupied: Any,
        phantoms: Any,
        cars: Any,
        age: int,
        then: float,
    ) -> dict[str, float]:
        out = original(self, occupied, phantoms, cars, age, then)
        for uid, until in out.items():
            HELD[uid] = min(until, HELD.get(uid, math.inf))
        return out

    monkeypatch.setattr(commitment.CommitmentShield, "_hold", spy)


@pytest.mark.parametrize("others", [OthersMode.SUMO, OthersMode.STRESS])
@pytest.mark.usefixtures("held_spy")
def test_shielded_ego_obeys_its_light_and_held_streams_stay_out(
    tls_grid: Path, others: OthersMode
) -> None:
    """Held vehicles (the shield cleared their zone's periods) never enter their zone
    before the red ends; the ego enters its junction only on green or yellow."""
    crossings = held = 0
    for seed in (0, 1, 2, 3):
        sc = load_scenario(tls_grid).with_overrides(seed=seed, delay=4)
        sc = dataclasses.replace(sc, duration_s=400.0)
        config = RunConfig(sc, others=others)
        bound = bind(config, ShieldCache(), quiet=True)
        assert bound is not None
        HELD.clear()
        with SumoSession(sc, others, geometry=bound.geometry) as sim:
            checked = Checked(sim)
            result = drive(config, bound, checked, NullSink())
        assert result.collisions == 0
        crossings += checked.crossings
        held += checked.held_checked
    assert crossings >= 1
    assert held > 100


@pytest.mark.parametrize("others", [OthersMode.SUMO, OthersMode.STRESS])
@pytest.mark.usefixtures("held_spy")
def test_vehicles_held_at_red_stay_out_of_their_zones(tls_grid: Path, others: OthersMode) -> None:
    """The shield's hold, over long runs with a waiting ego and a 2 s delay: every
    vehicle whose zone periods it cleared stays out of the zone until the red ends,
    and so does every vehicle SUMO inserts while its stream is held (phantoms)."""
    checked_total = phantoms = 0
    for seed in (0, 1):
        sc = load_scenario(tls_grid).with_overrides(seed=seed, delay=4)
        sc = dataclasses.replace(sc, duration_s=600.0)
        bound = bind(RunConfig(sc, others=others), ShieldCache(), quiet=True)
        assert bound is not None
        shield = commitment.CommitmentShield(bound)
        injector = DelayInjector(4, DelayMode.FIXED, 0.0, seed=seed)
        HELD.clear()
        step = 0
        with SumoSession(sc, others, geometry=bound.geometry) as sim:
            checked = Checked(sim)
            shield.signals = sim.signal_plans()
            while sim.time_s < sc.duration_s:
                step = decide_while_waiting(sim, shield, injector, step)
                for _ in range(sc.steps_per_decision):
                    checked.step()
        checked_total += checked.held_checked
        phantoms += checked.phantoms
    assert checked_total > 2000
    assert phantoms > 20


# -- right of way: minor green yields to the ego's major green (assumption 14) -------

PERMISSIVE = SignalPlan(
    "J", (10.0, 3.0, 12.0), ("Gg", "yy", "rG"), anchor_phase=0, anchor_end_s=10.0
)
"""Link 0 (the ego's): green 0-10 s; link 1: minor green 0-10 s, major green 13-25 s."""


def test_yields_until_the_states_change() -> None:
    plans = {"J": PERMISSIVE}
    assert yields_until(plans, (("J", 1),), ("J", 0), 2.0) == 10.0
    assert yields_until(plans, (("J", 1),), ("J", 0), 11.0) == -math.inf  # yellow
    assert yields_until(plans, (("J", 1),), ("J", 0), 14.0) == -math.inf  # it has priority
    assert yields_until(plans, (("J", 1),), None, 2.0) == -math.inf  # no ego light there
    assert yields_until(plans, (("K", 1),), ("J", 0), 2.0) == -math.inf  # another light
    always = SignalPlan("J", (5.0,), ("Gg",), 0, 5.0)
    assert yields_until({"J": always}, (("J", 1),), ("J", 0), 2.0) == math.inf


@pytest.fixture(scope="module")
def left_turns(tls_grid: Path) -> Path:
    """Oncoming traffic turning left across the ego's path on a minor green."""
    text = tls_grid.read_text().split("\n[[flows]]")[0]
    text += vehicle_flow("left", ["B2B1", "B1C1"], 500.0, ignore_foe_prob=0.0)
    text += vehicle_flow("west_east", ["A1B1", "B1C1"], 500.0, ignore_foe_prob=0.0)
    path = tls_grid.with_name("left.toml")
    path.write_text(text.replace("duration_s = 150.0", "duration_s = 110.0"))
    return path


def _left_runs(
    path: Path,
    others: OthersMode,
    rw: RightOfWay,
    runs: tuple[tuple[int, float], ...] = ((0, 20.0), (1, 47.0), (2, 74.0)),
    **kw: Any,
) -> list[Any]:
    base = load_scenario(path)
    out = []
    for seed, depart in runs:
        ego = dataclasses.replace(base.ego, depart_s=depart)
        sc = dataclasses.replace(base, ego=ego, duration_s=depart + 90.0)
        sc = sc.with_overrides(seed=seed, delay=2, right_of_way=rw)
        out.append(run(RunConfig(sc, others=others, **kw), quiet=True))
    return out


@pytest.mark.parametrize("others", [OthersMode.SUMO, OthersMode.STRESS])
def test_left_turners_yield_to_the_ego(left_turns: Path, others: OthersMode) -> None:
    """Under right_of_way = "minor-green" the ego crosses on its green while
    oncoming left turners wait (SUMO's drivers; stress drivers at the rule's
    edge), with no collision and no empty set (without the hold-once memory SUMO's
    drivers, who creep on to their waiting position, run it empty)."""
    held = _left_runs(left_turns, others, RightOfWay.MINOR_GREEN)
    assert [(r.collisions, r.empty_allowed_steps) for r in held] == [(0, 0)] * 3
    assert sum(r.arrived for r in held) == 3
    if others is OthersMode.SUMO:  # without it, the ego waits for them, and they for it
        plain = _left_runs(left_turns, others, RightOfWay.NONE)
        assert sum(r.arrived for r in plain) <= 1


def test_stress_drivers_that_do_not_yield_are_a_danger(left_turns: Path) -> None:
    """Past the assumptions (stress drivers that neither yield nor stop at red)
    the same shield collides: the yielding the stress drivers do is what it rests on."""
    (r,) = _left_runs(
        left_turns,
        OthersMode.STRESS,
        RightOfWay.MINOR_GREEN,
        ((2, 47.0),),
        stress_breaks_assumptions=True,
    )  # fmt: skip  (a seed whose left turners meet the ego: the flows' own streams)
    assert any("left." in c[1] + c[2] for c in r.collision_records), r.collision_records


def test_zones_the_ego_has_passed_change_no_verdict(
    tls_grid: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The composed shield leaves the zones the ego's front is past out of its
    phantoms and holds (it never goes back): every allowed set is the one it
    computes with them all, at a light with held streams, at delays 0 and 2."""
    original = commitment.CommitmentShield._phantoms
    for seed, delay in ((0, 0), (1, 2), (2, 2)):
        sc = dataclasses.replace(
            load_scenario(tls_grid).with_overrides(seed=seed, delay=delay), duration_s=120.0
        )
        masks = []
        for every_zone in (False, True):
            if every_zone:
                monkeypatch.setattr(
                    commitment.CommitmentShield,
                    "_phantoms",
                    lambda self, age, front_m=-math.inf: original(self, age),
                )
            sink = Masks()
            r = run(RunConfig(sc), sink=sink, quiet=True)
            masks.append(sink.allowed)
        monkeypatch.setattr(commitment.CommitmentShield, "_phantoms", original)
        assert r.arrived and len(masks[0]) > 20
        assert masks[0] == masks[1], (seed, delay)
