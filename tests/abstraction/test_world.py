"""A run's world: the scenario, its network and geometry read once, games derived once."""

from __future__ import annotations

import dataclasses
from collections import Counter
from pathlib import Path
from typing import Any

import pytest
import sumolib

from sumoshield.abstraction import binding, derive, world
from sumoshield.abstraction.binding import ShieldCache
from sumoshield.abstraction.derive import SumoShieldParams
from sumoshield.games.solve import InfoModel
from sumoshield.runtime.loop import NullSink, RunConfig, run
from sumoshield.sim import geometry, network
from sumoshield.sim.geometry import conflict_geometry
from sumoshield.sim.scenario import RoadUserKind, load_scenario


@pytest.fixture
def reads(monkeypatch: pytest.MonkeyPatch) -> Counter[str]:
    """Counts the world's reads (scenario files, networks, geometry, derived games),
    starting from a process that has read nothing."""
    counts: Counter[str] = Counter()

    def counting(module: Any, name: str) -> None:
        real = getattr(module, name)

        def wrapped(*args: Any, **kwargs: Any) -> Any:
            counts[name] += 1
            return real(*args, **kwargs)

        monkeypatch.setattr(module, name, wrapped)

    counting(binding, "load_scenario")
    counting(geometry, "compute_conflict_geometry")
    counting(world, "bind")
    counting(sumolib.net, "readNet")
    monkeypatch.setattr(network, "_READ", {})
    return counts


def test_a_run_reads_its_world_once(reads: Counter[str]) -> None:
    """The run's scenario, the spec's scenario (the same file), the spec hash, the
    binding and the session share one world: each read once, one game derived."""
    cache = ShieldCache()
    sc = cache.scenario("crosswalk").with_overrides(seed=2)
    run(RunConfig(sc, shielded=True), NullSink(), quiet=True, cache=cache)
    # The scenario file once (the spec's; the run's is the same file, from the cache);
    # its network parsed once (facts, geometry and phantoms); the geometry once; one
    # game for the spec's scenario (its hash and the check that the shield fits)
    # and one for the run's (another seed, the same physics).
    assert reads == Counter(load_scenario=1, readNet=1, compute_conflict_geometry=1, bind=2), reads
    reads.clear()
    run(RunConfig(sc.with_overrides(seed=3), shielded=True), NullSink(), quiet=True, cache=cache)
    assert reads == Counter(bind=1), reads  # a worker's next run: only its own game


def test_a_world_derives_each_game_once() -> None:
    sc = load_scenario("crosswalk")
    w = ShieldCache().world(sc)
    game = w.game("sumo-crosswalk", SumoShieldParams())
    assert w.game("sumo-crosswalk", SumoShieldParams()) is game
    other = w.game("sumo-crosswalk", SumoShieldParams(pedestrian_speed_margin=2.0))
    assert other is not game and other.params != game.params
    assert game.params == derive.bind("sumo-crosswalk", SumoShieldParams(), sc, w.geometry).params


def test_equal_scenarios_share_a_world_and_others_do_not() -> None:
    cache = ShieldCache()
    sc = load_scenario("crosswalk")
    assert cache.world(sc) is cache.world(load_scenario("crosswalk"))
    assert cache.world(sc.with_overrides(seed=5)) is not cache.world(sc)
    assert cache.world(sc.with_overrides(seed=5)).geometry is cache.world(sc).geometry


def test_the_spec_hash_reads_no_scenario_of_its_own(reads: Counter[str]) -> None:
    """A SUMO spec's hash covers the game derived for its scenario: taken from the
    cache's world of that scenario, not from a scenario loaded again."""
    cache = ShieldCache()
    sc = cache.scenario("crosswalk")
    spec = cache.spec(binding.shield_spec_for(sc, InfoModel.EGO_EXACT, None))
    assert reads["load_scenario"] == 1
    from sumoshield.abstraction.kinds import load_any_spec

    assert load_any_spec(spec.path).spec_hash == spec.spec_hash  # the same hash from disk


def test_a_specs_scenario_file_is_the_one_loaded_by_name() -> None:
    """The file a spec names is keyed by its resolved path, which the scenario
    loaded by name shares: one file, one scenario."""
    cache = ShieldCache()
    sc = cache.scenario("crosswalk")
    assert cache.scenario_file(sc.source) is sc
    assert cache.scenario_file(sc.source.parent / ".." / "scenarios" / sc.source.name) is sc
    assert cache.scenario_file(load_scenario("junction").source) is cache.scenario("junction")


def test_the_kinds_crossing_the_ego_and_the_fastest_crossing_vehicle() -> None:
    """What a shield must cover and an auto spec's speed grid are the world's:
    the kinds whose paths cross the ego's, and the top speed of the vehicle flows
    meeting its route (a flow ahead of the ego on its lane is not one)."""
    cache = ShieldCache()
    crosswalk = cache.world(load_scenario("crosswalk"))
    assert crosswalk.crossing_kinds == {RoadUserKind.PERSON}
    assert crosswalk.crossing_top_speed_mps == 0.0
    sc = load_scenario("junction")
    junction = cache.world(sc)
    assert junction.crossing_kinds == {RoadUserKind.PERSON, RoadUserKind.VEHICLE}
    assert junction.crossing_top_speed_mps == pytest.approx(16.668)

    def faster(flow_id: str) -> float:
        flows = tuple(
            dataclasses.replace(f, speed_factor_max=1.5) if f.id == flow_id else f for f in sc.flows
        )
        return cache.world(dataclasses.replace(sc, flows=flows)).crossing_top_speed_mps

    assert faster("ahead") == pytest.approx(16.668)  # on the ego's lane: it never crosses
    assert faster("west_east") > 16.668 + 1.0


def test_geometry_is_shared_across_densities_and_seeds_not_speeds_or_sensing() -> None:
    """What the geometry depends on keys it: a sweep's densities and seeds share one;
    faster flows (a zone's top speed) or another sensing range do not."""
    cache = ShieldCache()
    sc = load_scenario("intersection")
    g = cache.geometry(sc)
    assert cache.geometry(sc.with_overrides(density_per_h=300.0, seed=4)) is g
    faster = tuple(dataclasses.replace(f, speed_factor_max=1.5) for f in sc.flows)
    assert cache.geometry(dataclasses.replace(sc, flows=faster)) is not g
    nearer = dataclasses.replace(sc, sensing_range_m=sc.sensing_range_m - 20)
    assert cache.geometry(nearer) is not g
    assert cache.geometry(nearer) == conflict_geometry(nearer)


class Started(NullSink):
    """Keeps what a run's sink is started with."""

    def start(self, config: Any, meta: Any, shield: Any = None, world: Any = None) -> None:
        self.shield, self.world = shield, world


def test_the_binding_and_the_recorder_are_handed_the_runs_world(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    cache = ShieldCache()
    sc = load_scenario("crosswalk").with_overrides(seed=1)
    started = Started()
    run(RunConfig(sc), started, quiet=True, cache=cache)
    assert started.world is cache.world(sc)
    assert started.shield.world is started.world
    # The recorder draws the world's geometry, not one of its own.
    from sumoshield.record import RerunSink
    from sumoshield.record import sink as sink_module

    drawn: list[Any] = []
    real = sink_module.scene_of

    def scene_of(*args: Any) -> Any:
        drawn.append(args[-1])
        return real(*args)

    monkeypatch.setattr(sink_module, "scene_of", scene_of)
    run(RunConfig(sc), RerunSink(tmp_path / "r.rrd"), quiet=True, cache=cache)
    assert drawn == [cache.world(sc).geometry] and drawn[0] is cache.world(sc).geometry
