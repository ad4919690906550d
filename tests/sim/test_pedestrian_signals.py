"""Walkers at red (``pedestrian_signals = "obeyed"``, assumption 20), checked in SUMO.

The composed shield may take a crossing as closed to every walker it does not see
on it while the crossing's fixed-time light has shown red since the view was
taken: SUMO's walkers do not step onto a red crossing unless its striping model
has them jammed, which takes a crowd (``tools/measure_pedestrian_red.py``). These
tests run SUMO's walkers on a generated grid of lights with crossings and hold
the shield's closures to what SUMO does, step by step.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import pytest

from sumoshield.abstraction.binding import ShieldCache
from sumoshield.errors import ConfigError
from sumoshield.runtime import commitment
from sumoshield.runtime.delay import DelayedView, DelayInjector
from sumoshield.runtime.loop import RunConfig, bind, run
from sumoshield.sim.scenario import DelayMode, PedestrianSignals, RoadUserKind, load_scenario
from sumoshield.sim.session import OthersMode, SumoSession
from tests.sim.generated import (
    PRIORITY_GRID,
    decide_while_waiting,
    grid_scenario,
    netgenerate,
    write_walkers,
)

LIGHTS_WITH_CROSSINGS = [
    *(o for o in PRIORITY_GRID if o not in ("-j", "priority")),
    "--default.lanenumber", "2", "--tls.guess", "true", "--sidewalks.guess",
    "--crossings.guess",
]  # fmt: skip
"""The 3x3 grid of 150 m blocks, two lanes per direction, lights guessed (B1 has one),
sidewalks and a crossing over every arm."""

WALKS = [["A1B1", "B1C1"], ["C1B1", "B1A1"], ["A0B0", "B0B1", "B1B2"], ["B2B1", "B1B0", "B0A0"]]
"""Walks over B1, where the ego crosses (B0B1 to B1B2): west-east both ways over its
crossings, and along its road over the others."""


@pytest.fixture(scope="module")
def grid(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The grid with a walker every 2.5 s over B1 and ``pedestrian_signals = "obeyed"``;
    the ego departs at 60 s."""
    root = tmp_path_factory.mktemp("pedestrian_signals")
    netgenerate(root / "g.net.xml", *LIGHTS_WITH_CROSSINGS)
    walkers = [(f"w{k}", 2.5 * k, 10.0 + (k % 5) * 20.0, WALKS[k % len(WALKS)]) for k in range(200)]
    write_walkers(root / "w.rou.xml", walkers)
    extra = 'demand = ["w.rou.xml"]\npedestrian_signals = "obeyed"\ndelay_steps = 2\n'
    (root / "s.toml").write_text(grid_scenario("g.net.xml", 500.0, 60.0, extra))
    return root / "s.toml"


Closure = tuple[float, float, str, float, frozenset[str]]
"""(now, view time, crossing lane, red until, walkers the view shows on it)."""


def _spy(monkeypatch: pytest.MonkeyPatch, closures: list[Closure], cover: list[int]) -> None:
    """Record every closure the shield makes, and check that what it lets walkers on a
    closed crossing occupy covers what each of them may (``cover``: such checks)."""
    red_crossings = commitment.CommitmentShield._red_crossings
    environment = commitment.CommitmentShield.environment

    def spy_red(
        self: commitment.CommitmentShield, view: DelayedView, age: int
    ) -> dict[str, tuple[float, int]]:
        out = red_crossings(self, view, age)
        seen_s = self.now_s - age * self.period_s
        for key, (until, _) in out.items():
            edge = self._crossing_edge[key]
            on = frozenset(o.user.id for o in view.observations if o.user.edge_id == edge)
            closures.append((self.now_s, seen_s, key, until, on))
        return out

    def spy_env(self: commitment.CommitmentShield, view: DelayedView | None) -> Any:
        out = environment(self, view)
        if out is None or view is None or not closures or closures[-1][0] != self.now_s:
            return out
        kind = self.kinds[RoadUserKind.PERSON]
        age = self.budget.read_age(view.age)
        for _, _, key, _, on in (c for c in closures if c[0] == self.now_s):
            for obs in view.observations:
                if obs.user.id in on and key in out[0]:
                    walked = frozenset(self._crossed.get(obs.user.id, ()))
                    for k, times in kind.user_times(obs.user, age, walked):
                        if k == key:
                            assert out[0][key] & times == times, (self.now_s, key, obs.user.id)
                            cover.append(1)
        return out

    monkeypatch.setattr(commitment.CommitmentShield, "_red_crossings", spy_red)
    monkeypatch.setattr(commitment.CommitmentShield, "environment", spy_env)


@pytest.mark.parametrize("others", [OthersMode.SUMO, OthersMode.STRESS])
def test_walkers_stay_off_the_crossings_the_shield_closes(
    grid: Path, monkeypatch: pytest.MonkeyPatch, others: OthersMode
) -> None:
    """With the ego waiting before B1 and a 1 s delay, every SUMO step: a walker on a
    crossing the shield closed (red since the view, until the red ends) is one the
    view showed on it; and the zone keeps what those walkers may occupy. Stress
    mode's walkers (their speeds at random) are SUMO's at a light: they stop at red."""
    closures: list[Closure] = []
    cover: list[int] = []
    _spy(monkeypatch, closures, cover)
    sc = load_scenario(grid)
    bound = bind(RunConfig(sc, others=others), ShieldCache(), quiet=True)
    assert bound is not None and bound.geometry is not None
    shield = commitment.CommitmentShield(bound)
    injector = DelayInjector(sc.delay_steps, DelayMode.FIXED, 0.0, seed=0)
    checked = entered = step = 0
    on_before: dict[str, set[str]] = {}
    with SumoSession(sc, others, geometry=bound.geometry) as sim:
        shield.signals = sim.signal_plans()
        lanes = {c.crossing_lane_id for c in bound.geometry.crossings if c.signal_links}
        while sim.time_s < sc.duration_s:
            step = decide_while_waiting(sim, shield, injector, step)
            for _ in range(sc.steps_per_decision):
                sim.step()
                ls, now = sim.api, sim.time_s
                on_now = {lane: set[str]() for lane in lanes}
                for p in ls.person.getIDList():
                    lane = ls.person.getLaneID(p)
                    if lane in on_now:
                        on_now[lane].add(p)
                for lane, ids in on_now.items():
                    entered += len(ids - on_before.get(lane, set()))
                on_before = on_now
                for t, _, key, until, on in closures:
                    if t <= now < until:
                        assert on_now[key] <= on, (now, key, sorted(on_now[key] - on), until)
                        checked += 1
    assert shield._red_broken == set()  # the monitor saw no walker step on at red
    assert entered > 20  # walkers did cross the crossings on the ego's route
    assert checked > 1000
    assert len(cover) > 25  # walkers were on crossings the shield closed


def test_the_monitor_sees_walkers_that_step_on_at_red(grid: Path) -> None:
    """Stress mode past the assumptions (walkers step onto red crossings): they do,
    in SUMO, and the monitor drops the assumption at that light."""
    sc = load_scenario(grid)
    bound = bind(RunConfig(sc, others=OthersMode.STRESS), ShieldCache(), quiet=True)
    assert bound is not None and bound.geometry is not None
    shield = commitment.CommitmentShield(bound)
    injector = DelayInjector(sc.delay_steps, DelayMode.FIXED, 0.0, seed=0)
    at_red = step = 0
    lane_of: dict[str, str] = {}
    with SumoSession(sc, OthersMode.STRESS, geometry=bound.geometry, stress_runs_red=True) as sim:
        plans = shield.signals = sim.signal_plans()
        links = {c.crossing_lane_id: c.signal_links for c in bound.geometry.crossings}
        while sim.time_s < 200.0 and not shield._red_broken:
            step = decide_while_waiting(sim, shield, injector, step)
            for _ in range(sc.steps_per_decision):
                sim.step()
                for p in sim.api.person.getIDList():
                    lane = sim.api.person.getLaneID(p)
                    if lane != lane_of.get(p) and links.get(lane):
                        tls, link = links[lane][0]
                        at_red += plans[tls].state(link, sim.time_s) in "rR"
                    lane_of[p] = lane
    assert at_red > 0
    assert shield._red_broken and shield._red_broken <= {"B0", "B1", "B2"}


@pytest.mark.parametrize("others", [OthersMode.SUMO, OthersMode.STRESS])
def test_the_ego_crosses_sooner_and_collides_with_no_walker(grid: Path, others: OthersMode) -> None:
    """Shielded runs at a 1 s delay: no collision and no empty set, with and without
    the assumption; with it the ego gets through sooner in SUMO's traffic (without
    it, walkers waiting at B1's red crossings keep it back for the whole run)."""
    cache = ShieldCache()
    travel: dict[PedestrianSignals, float] = {}
    for assumed in PedestrianSignals:
        sc = load_scenario(grid).with_overrides(pedestrian_signals=assumed)
        sc = dataclasses.replace(sc, duration_s=210.0)
        r = run(RunConfig(sc, others=others), quiet=True, cache=cache)
        assert r.collisions == 0 and r.empty_allowed_steps == 0, (assumed, r)
        assert (assumed is PedestrianSignals.OBEYED) == ("signals:obeyed" in (r.assumptions or ""))
        arrived = r.ego_travel_time_s if r.arrived else None
        travel[assumed] = sc.duration_s if arrived is None else arrived
    if others is OthersMode.SUMO:
        assert travel[PedestrianSignals.OBEYED] < travel[PedestrianSignals.NOT_ASSUMED], travel


def test_walkers_that_may_pass_red_are_refused(grid: Path, tmp_path: Path) -> None:
    """A walker type with ``jmDriveAfterRedTime`` (SUMO lets it step on at red):
    the assumption cannot hold, and the binding says so in one line."""
    text = (grid.parent / "w.rou.xml").read_text()
    text = text.replace('vClass="pedestrian"', 'vClass="pedestrian" jmDriveAfterRedTime="2"')
    (tmp_path / "w.rou.xml").write_text(text)
    (tmp_path / "g.net.xml").write_bytes((grid.parent / "g.net.xml").read_bytes())
    (tmp_path / "s.toml").write_text(grid.read_text())
    with pytest.raises(ConfigError, match="jmDriveAfterRedTime") as err:
        bind(RunConfig(load_scenario(tmp_path / "s.toml")), ShieldCache(), quiet=True)
    assert "\n" not in str(err.value)


def test_the_key_takes_its_values_only(grid: Path) -> None:
    bad = grid.with_name("bad.toml")
    bad.write_text(grid.read_text().replace('"obeyed"', '"yes"'))
    with pytest.raises(ConfigError, match=r"'pedestrian_signals'.*'not-assumed', 'obeyed'"):
        load_scenario(bad)


def test_the_cli_flag_overrides_the_scenario(
    grid: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``run --pedestrian-signals not-assumed`` on a scenario that assumes it: the run's
    assumptions say which holds."""
    import json

    from sumoshield import cli

    for value, shown in (("not-assumed", False), ("obeyed", True)):
        args = ["run", str(grid), "--pedestrian-signals", value, "--duration", "70"]
        assert cli.main([*args, "--json", "--no-compare"]) == 0
        out = json.loads(capsys.readouterr().out)
        assert ("signals:obeyed" in out["assumptions"]) is shown, out["assumptions"]
