"""Walkers not seen yet: per crossing and per stream, from the demand's schedule on.

The composed shield's phantoms of a crossing are those walking in from beyond the
tracked distance, and per pedestrian stream whose walk may take it over that
crossing, its insertion positions by their distance to *that* crossing's region; a
stream of explicit ``<person>``s has them only from the earliest ``depart`` of its
walkers not seen yet on (SUMO inserts no one before its ``depart``), none once all
were seen. Before, every crossing had every stream's insertions at the distance to
the nearest crossing, at all times: on a generated grid with random walkers every
shielded ego waited the whole run (0 of 24 arrived; SUMO's driver 12 of 12).
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from sumoshield.abstraction.binding import ShieldCache
from sumoshield.games.occupancy import later
from sumoshield.runtime.commitment import CommitmentShield
from sumoshield.runtime.loop import RunConfig, run
from sumoshield.runtime.loop import bind as bind_run
from sumoshield.sim.scenario import RoadUserKind, load_scenario
from sumoshield.sim.session import OthersMode, SumoSession
from tests.sim.generated import WALKING_GRID, grid_scenario, netgenerate, write_walkers

WALKS = [
    ["A1B1", "B1C1"], ["C1B1", "B1A1"], ["B2B1", "B1B0"], ["B0B1", "B1B2"],
    ["B1C1", "C1C2"], ["A1B1", "B1B2"], ["C1B1", "B1B0"], ["A0B0", "B0B1"],
]  # fmt: skip
"""Walks over B1 (where the ego crosses), from it, and next to it."""


@pytest.fixture(scope="module")
def walkers(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A priority grid with sidewalks and crossings, and a route file of 40 walkers
    at irregular departures (gaps up to 14 s), inserted at the start, the middle or
    near the end of their first edge."""
    root = tmp_path_factory.mktemp("walkers")
    netgenerate(root / "g.net.xml", *WALKING_GRID)
    walkers = [
        (f"w{k}", 1.0 + 3.0 * k + (11.0 if k % 4 == 0 else 0.0) + 0.5 * (k % 3),
         (0.0, 70.0, 125.0)[k % 3], WALKS[k % len(WALKS)])
        for k in range(40)
    ]  # fmt: skip
    write_walkers(root / "w.rou.xml", walkers)
    (root / "s.toml").write_text(grid_scenario("g.net.xml", 140.0, 5.0, 'demand = ["w.rou.xml"]\n'))
    # The ego departing after 20 walkers did: some of them it never sees.
    late = grid_scenario(
        "g.net.xml", 140.0, 60.0, 'demand = ["w.rou.xml"]\nsensing_range_m = 40.0\n'
    )
    (root / "late.toml").write_text(late)
    return root / "s.toml"


BACK = 12
"""Decisions before a first sighting whose phantoms must cover it."""


def _first_sightings(path: Path, others: OthersMode) -> tuple[int, int, int]:
    """Each walker's first observation is, on every crossing it may walk over,
    inside that crossing's phantoms of each of the :data:`BACK` decisions before
    (its times moved to each one's frame; the earlier ones still wait for its
    departure), asserted; returns (walker streams scheduled, crossing sightings
    checked, decisions at which a crossing had no phantom but those walking in
    from beyond the tracked distance)."""
    sc = load_scenario(path).with_overrides(delay=0, seed=2)
    bound = bind_run(RunConfig(sc, others=others), ShieldCache(), quiet=True)
    assert bound is not None
    shield = CommitmentShield(bound)
    kind = shield.kinds[RoadUserKind.PERSON]
    keys = {z.key for z in shield.zones if z.kind is RoadUserKind.PERSON}
    history: list[dict[str, int]] = []  # the last BACK decisions' phantoms, newest last
    checked, bare = 0, 0
    with SumoSession(sc, others, geometry=bound.geometry) as sim:
        while sim.time_s < sc.duration_s:
            sim.set_ego_speed_profile(-4.5)  # it waits before the junction
            snap = sim.observe()
            if snap is None:  # the ego has not departed: no decision, no view
                for _ in range(sc.steps_per_decision):
                    sim.step()
                continue
            seen = snap.others
            for u in seen:
                if u.id in shield._seen or u.kind is not RoadUserKind.PERSON:
                    continue
                for key, times in kind.user_times(u, 0):
                    for before in reversed(history):
                        times = later(times)
                        assert times & ~before[key] == 0, (u.id, key, sim.time_s)
                        checked += 1
            shield._seen.update(u.id for u in seen)
            shield.now_s = sim.time_s
            phantoms = shield._phantoms(0)
            history = [*history[-BACK + 1 :], {k: phantoms[k] for k in keys}]
            bare += sum(1 for k in keys if history[-1][k] == kind.phantom_edge(0))
            for _ in range(sc.steps_per_decision):
                sim.step()
    near = {sid for k in keys for sid in kind.phantoms.walkers.get(k, {})}
    return len(near & shield._schedule.keys()), checked, bare


@pytest.mark.parametrize("others", [OthersMode.SUMO, OthersMode.STRESS])
def test_walkers_appear_inside_their_crossings_phantoms_of_the_decisions_before(
    walkers: Path, others: OthersMode
) -> None:
    """Every walker's first sighting is covered, crossing by crossing, by the
    phantoms of the 12 decisions before; and the crossings often have none of a
    stream's at all (its next walker departs later, or all were seen)."""
    streams, checked, bare = _first_sightings(walkers, others)
    assert streams >= 3 and checked >= 400 and bare > 20, (streams, checked, bare)


@pytest.mark.parametrize("others", [OthersMode.SUMO, OthersMode.STRESS])
def test_walkers_that_left_before_the_ego_looked_keep_no_phantoms(
    walkers: Path, others: OthersMode
) -> None:
    """The ego departs at 60 s and senses 40 m: walkers that departed before it
    and walked out of range before its first view are never seen. Their streams'
    insertion phantoms are not kept for them (SUMO inserted them long before the
    view, which would hold them had they still been there), so the crossings
    often have none of a stream's (with them kept: 159 such decisions, not 336);
    and every first sighting is still inside the phantoms of the decisions before
    (skipping walkers 6 s before their departure fails it)."""
    streams, checked, bare = _first_sightings(walkers.parent / "late.toml", others)
    assert streams >= 3 and checked >= 400 and bare >= 250, (streams, checked, bare)


def test_shielded_runs_among_scheduled_walkers_are_safe_and_get_through(walkers: Path) -> None:
    """Shielded runs at delays 0 and 2: no collision, no empty set after the first
    view (at delay 2 the ego departs knowing nothing), and the ego gets through."""
    sc = load_scenario(walkers)
    by = {
        (s, k): run(RunConfig(sc.with_overrides(seed=s, delay=k)), quiet=True)
        for s in (0, 1)
        for k in (0, 2)
    }
    runs = list(by.values())
    assert all(r.collisions == 0 for r in runs)
    empty = {key: r.empty_allowed_steps for key, r in by.items()}
    assert all(n <= (1 if key[1] else 0) for key, n in empty.items()), empty
    assert sum(r.arrived for r in runs) >= 3, [r.ego_travel_time_s for r in runs]
    assert math.isfinite(min(r.ego_travel_time_s or math.inf for r in runs))
