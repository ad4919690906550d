"""The keep-walking assumption against SUMO, and the composed shield's use of it.

Containment: drive real SUMO runs (SUMO's walkers, and stress-mode walkers at
the edge of the assumption), and for every observation of a walker on a
crossing check that every later SUMO step in which its body overlaps the
crossing's conflict region falls in a period its keep-walking occupancy times
(:meth:`KindOccupancy.keeping_on`) hold. Seeds 900-903 were not looked at while
the least speed was chosen (seeds 0-29, ``tools/measure_pedestrian_progress.py``).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sumoshield.abstraction.binding import ShieldCache
from sumoshield.abstraction.occupancy import KindOccupancy
from sumoshield.data import DATA_DIR
from sumoshield.errors import ConfigError
from sumoshield.games.occupancy import HORIZON, shift, upward
from sumoshield.runtime.commitment import CommitmentShield
from sumoshield.runtime.delay import DelayedObservation, DelayedView
from sumoshield.runtime.loop import RunConfig, bind
from sumoshield.sim.geometry import pedestrian_distance
from sumoshield.sim.scenario import PedestrianAssumption, RoadUserKind, load_scenario
from sumoshield.sim.session import OthersMode, SumoSession
from sumoshield.sim.snapshot import RoadUser

SPEC = DATA_DIR / "shields" / "sumo-crosswalk-keep-walking.toml"


def _persons(seed: int) -> tuple[KindOccupancy, CommitmentShield]:
    """The crosswalk's composed shield under its keep-walking spec."""
    sc = load_scenario("crosswalk").with_overrides(seed=seed)
    bound = bind(RunConfig(sc, shield_spec=SPEC), ShieldCache(), quiet=True)
    assert bound is not None
    shield = CommitmentShield(bound)
    return shield.kinds[RoadUserKind.PERSON], shield


def contained(seed: int, others: OthersMode, speed_scale: float = 1.0) -> int:
    """Crosswalk walkers' steps in a region checked; raises on one outside its times."""
    sc = dataclasses.replace(load_scenario("crosswalk").with_overrides(seed=seed), duration_s=80.0)
    kind, _ = _persons(seed)
    walk_min = kind.keep_walking_mps  # stress walkers: at the edge of the true rule
    if speed_scale != 1.0:  # a mutation: the rule claims walkers are faster than they are
        axis = kind.game.params.pedestrian
        assert axis is not None
        fast = dataclasses.replace(axis, keep_walking_mps=axis.keep_walking_mps * speed_scale)
        params = dataclasses.replace(kind.game.params, pedestrian=fast)
        kind = dataclasses.replace(kind, game=dataclasses.replace(kind.game, params=params))
    period = sc.decision_period_s
    crossings = kind.game.geometry.crossings
    pending: list[tuple[str, str, float, int]] = []  # (walker, crossing, seen at, times)
    checked = 0
    with SumoSession(sc, others, geometry=kind.game.geometry, stress_walk_min_mps=walk_min) as sim:
        while sim.time_s < sc.duration_s and not sim.ego_arrived:
            sim.set_ego_speed_profile(-4.5)  # the ego stops far before the crossing
            snap = sim.observe()
            sim.step()
            if snap is None:
                continue
            users = {u.id: u for u in snap.others if u.kind is RoadUserKind.PERSON}
            for uid, key, t0, times in pending:
                u = users.get(uid)
                c = next(c for c in crossings if c.crossing_lane_id == key)
                if u is None:
                    continue
                along = c.crossing_coordinate(u.x_m, u.y_m)
                half = u.length_m / 2
                inside = (
                    along + half >= c.pedestrian_zone.entry_m
                    and along - half <= c.pedestrian_zone.exit_m
                )
                t = min(int((snap.time_s - t0) / period + 1e-9), HORIZON - 1)
                if inside:
                    checked += 1
                    assert times >> t & 1, (
                        f"seed {seed}: {uid} in the region of {key} at {snap.time_s:.1f} s, "
                        f"period {t} after it was seen at {t0:.1f} s, outside its times"
                    )
            if round(snap.time_s / period, 6) % 1 == 0:  # decision steps: new observations
                for u in users.values():
                    for c in crossings:
                        if u.edge_id == c.crossing_edge_id:
                            pending.append(
                                (u.id, c.crossing_lane_id, snap.time_s, kind.keeping_on(c, u))
                            )
    return checked


@pytest.mark.parametrize("others", [OthersMode.SUMO, OthersMode.STRESS])
@pytest.mark.parametrize("seed", [900, 901])
def test_keep_walking_contains_sumo_walkers(others: OthersMode, seed: int) -> None:
    assert contained(seed, others) > 50


def test_keep_walking_containment_catches_a_faster_rule() -> None:
    """The mutation: a least speed 3x the assumed one is broken by SUMO's walkers."""
    with pytest.raises(AssertionError, match="outside its times"):
        for seed in (900, 901, 902, 903):
            contained(seed, OthersMode.STRESS, speed_scale=3.0)


def _walker(x: float, angle: float, edge: str) -> RoadUser:
    return RoadUser(
        "south_north.0", RoadUserKind.PERSON, "south_north", x, 0.0, angle, 1.0, 0.48,
        5.0, 1.0, edge_id=edge, edge_pos_m=0.0,
    )  # fmt: skip


def test_monitor_falls_back_when_a_walker_stops_on_the_crossing() -> None:
    kind, shield = _persons(0)
    c = kind.game.geometry.crossings[0]
    # A walker at the start of the crossing, facing along its axis.
    ox, oy = c.origin
    angle = (
        90.0
        if c.axis[0] > 0.5
        else (270.0 if c.axis[0] < -0.5 else (0.0 if c.axis[1] > 0 else 180.0))
    )
    start = c.pedestrian_zone.entry_m - 1.0
    user = dataclasses.replace(
        _walker(ox + c.axis[0] * start, angle, c.crossing_edge_id), y_m=oy + c.axis[1] * start
    )
    assert c.axial_direction(angle) == 1
    view = DelayedView(0, (DelayedObservation(user, 0, False),))
    ego = RoadUser("ego", RoadUserKind.VEHICLE, "ego", 0.0, 0.0, 90.0, 0.0, 5.0, 50.0, 5.0)
    bounded = kind.keeping_on(c, user)
    assert bounded and not bounded >> (HORIZON - 1) & 1  # it leaves in bounded time
    shield.allowed(ego, view)
    occupied = shield.environment(view)
    assert occupied is not None
    assert occupied[0][c.crossing_lane_id] & bounded == bounded
    # It stands still: after 2 J / v_min + a period it has broken the assumption.
    axis = kind.game.params.pedestrian
    assert axis is not None
    periods = int(2 * axis.displacement_m / axis.keep_walking_mps / shield.period_s) + 2
    for _ in range(periods):
        shield.allowed(ego, view)
    assert c.crossing_lane_id in shield._broke[user.id]
    env = shield.environment(view)
    assert env is not None
    # Route-following times: from its first period on, for good.
    times = env[0][c.crossing_lane_id]
    assert times == upward(times) and times >> (HORIZON - 1) & 1


def test_narrowing_keeps_the_invariant() -> None:
    """A re-observation never widens a walker's times (jitter within 2 J)."""
    _, shield = _persons(0)
    first = (1 << 10) - (1 << 2)  # periods 2..9
    assert shield._narrowed("w", "k", first) == first
    shield._decision += 1
    wider = (1 << 12) - 1  # periods 0..11
    assert shield._narrowed("w", "k", wider) == shift(first, 1)


def test_keep_walking_is_for_derived_shields_only(tmp_path) -> None:  # type: ignore[no-untyped-def]
    crosswalk = load_scenario("crosswalk")
    with pytest.raises(ConfigError, match='applies to shield = "auto"'):
        crosswalk.with_overrides(pedestrians=PedestrianAssumption.KEEP_WALKING)
    text = crosswalk.source.read_text().replace(
        'network = "crosswalk"', 'network = "crosswalk"\npedestrians = "keep-walking"'
    )
    bad = tmp_path / "named.toml"
    bad.write_text(text)
    with pytest.raises(ConfigError, match=r"'pedestrians'.*absent unless shield = \"auto\""):
        load_scenario(bad)


@pytest.mark.parametrize("others", [OthersMode.SUMO, OthersMode.STRESS])
def test_walkers_never_reach_a_crossing_their_walk_keeps_clear_of(others: OthersMode) -> None:
    """``ConflictGeometry.walk_reach``: on the junction a walker on the south side never
    uses the north crossing (and vice versa); SUMO's walkers and stress walkers
    never overlap the region of a crossing their walk keeps clear of, while they
    do overlap their own crossing's (so the check can fail: a reach of 0 mistaken
    for far would)."""
    sc = dataclasses.replace(load_scenario("junction").with_overrides(seed=902), duration_s=90.0)
    geometry = ShieldCache().geometry(sc)
    far = {(f, k): r for f, k, r in geometry.walk_reach if r > 0}
    assert len(far) == 4 and min(far.values()) > 2 * 0.75
    closest_far, own_overlaps = float("inf"), 0
    with SumoSession(sc, others, geometry=geometry) as sim:
        while sim.time_s < sc.duration_s:
            sim.set_ego_speed_profile(-4.5)
            snap = sim.observe()
            sim.step()
            if snap is None:
                continue
            for u in snap.others:
                if u.kind is not RoadUserKind.PERSON:
                    continue
                for c in geometry.crossings:
                    d = float(
                        pedestrian_distance(
                            c, c.width_m, u.length_m, np.array([u.x_m]), np.array([u.y_m])
                        )[0]
                    )
                    if (u.stream_id, c.crossing_lane_id) in far:
                        closest_far = min(closest_far, d)
                    elif d <= 0:
                        own_overlaps += 1
    assert own_overlaps > 0
    assert closest_far > 0.0, "a walker overlapped a crossing its walk keeps clear of"
