"""The SUMO abstraction over-approximates SUMO itself.

Drive real SUMO runs (the ego with random actions, the others by SUMO or by the
stress driver), map every decision step's continuous state to cells, and check:

* every observed successor cell lies in the game's successor set (the ego's
  under the action it was given, a vehicle's under any move);
* every pedestrian's observed distance ``q`` stays within the displacement
  allowance ``J`` of a walk at the top speed ``u`` (pairwise: ``|q_j - q_i| <=
  u |t_j - t_i| + 2 J``, which in one dimension is exactly what such a walk
  needs), and under the route-following assumption a pedestrian mapped to the
  passed state never overlaps a conflict region again;
* every collision SUMO reports involves a pair whose cells at the start of that
  decision period are unsafe in the game.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sumoshield.abstraction.derive import SumoGame
from sumoshield.abstraction.kinds import load_any_spec, scenario_game
from sumoshield.data import DATA_DIR
from sumoshield.games.longitudinal import TRAFFIC_LABELS, PedestrianAxis
from sumoshield.sim.ids import EGO_ID
from sumoshield.sim.scenario import load_scenario
from sumoshield.sim.session import OthersMode, SumoSession
from sumoshield.sim.snapshot import RoadUser


def _cells(sg: SumoGame, users: tuple[RoadUser, ...]) -> dict[str, int]:
    return {u.id: int(c) for u, c in zip(users, sg.other_cells(users), strict=True)}


def _check(name: str, spec_file: str, others: OthersMode, seeds: range) -> tuple[int, int, int]:
    spec = load_any_spec(DATA_DIR / "shields" / spec_file)
    base = load_scenario(name)
    base = dataclasses.replace(base, duration_s=min(base.duration_s, 90.0))
    transitions = collisions = 0
    checked_pairs = 0
    for seed in seeds:
        scenario = base.with_overrides(seed=seed)
        sg = scenario_game(spec.game, spec.parameters, scenario)
        game = sg.game(spec.game)
        ego_moves, other_moves = game.ego_with_sink(), game.other_with_sink()
        unsafe = game.unsafe_with_sinks()
        rng = np.random.default_rng(seed)
        accel = sg.params.ego_accel_mps2
        walks: dict[str, list[tuple[float, float]]] = {}
        gone: set[str] = set()
        passed = game.n_other
        with SumoSession(scenario, others, geometry=sg.geometry) as sim:
            prev = None
            while sim.time_s < scenario.duration_s and not sim.ego_arrived:
                snap = sim.observe()
                if snap is None:
                    sim.step()
                    continue
                e = int(sg.params.ego.cell(snap.ego.dist_to_zone_m, snap.ego.speed_mps))
                others_now = _cells(sg, snap.others)
                if sg.params.pedestrian is not None:
                    for u, q in zip(snap.others, sg.pedestrian_q(snap.others), strict=True):
                        walks.setdefault(u.id, []).append((snap.time_s, float(q)))
                        if u.id in gone:
                            assert q > 0, (seed, snap.time_s, u.id, "back after passing")
                        if others_now[u.id] == passed:
                            gone.add(u.id)
                if prev is not None:
                    e0, a0, o0 = prev
                    assert e in set(ego_moves[a0].row(e0)), (seed, snap.time_s, e0, a0, e)
                    for uid, c in others_now.items():
                        if uid in o0 and sg.params.vehicle is not None:
                            assert c in set(other_moves.row(o0[uid])), (seed, uid, o0[uid], c)
                            transitions += 1
                action = int(rng.integers(0, 3))
                sim.set_ego_speed_profile(accel[TRAFFIC_LABELS[action]])
                hit: set[str] = set()
                for _ in range(scenario.steps_per_decision):
                    for c in sim.step():
                        if EGO_ID in c.pair:
                            hit |= set(c.pair) - {EGO_ID}
                    if sim.ego_arrived:
                        break
                for uid in hit:
                    if uid in others_now:
                        assert unsafe[e, others_now[uid]], (seed, snap.time_s, uid)
                        collisions += 1
                checked_pairs += len(others_now)
                prev = (e, action, others_now)
        if sg.params.pedestrian is not None:
            transitions += _check_walks(sg.params.pedestrian, walks, seed)
    return transitions, collisions, checked_pairs


def _check_walks(
    axis: PedestrianAxis, walks: dict[str, list[tuple[float, float]]], seed: int
) -> int:
    """Every trace within ``J`` of a walk at speed ``u``; returns the pairs checked."""
    pairs = 0
    for uid, rows in walks.items():
        t, q = np.array(rows).T
        slack = np.abs(q[:, None] - q[None, :]) - axis.max_speed_mps * np.abs(
            t[:, None] - t[None, :]
        )
        worst = float(slack.max()) / 2
        assert worst <= axis.displacement_m + 1e-9, (seed, uid, worst)
        pairs += len(t) - 1
    return pairs


@pytest.mark.parametrize("others", [OthersMode.SUMO, OthersMode.STRESS])
def test_intersection_abstraction_contains_sumo(others: OthersMode) -> None:
    transitions, collisions, _ = _check("intersection", "sumo-intersection.toml", others, range(4))
    assert transitions > 2000
    if others is OthersMode.SUMO:
        assert collisions > 0  # the random ego does collide, and each one was unsafe


@pytest.mark.parametrize("others", [OthersMode.SUMO, OthersMode.STRESS])
def test_crosswalk_abstraction_contains_sumo(others: OthersMode) -> None:
    transitions, _, _ = _check("crosswalk", "sumo-crosswalk.toml", others, range(4))
    assert transitions > 500


@pytest.mark.slow
@pytest.mark.parametrize("others", [OthersMode.SUMO, OthersMode.STRESS])
@pytest.mark.parametrize(
    ("name", "spec"),
    [("intersection", "sumo-intersection.toml"), ("crosswalk", "sumo-crosswalk.toml")],
)
def test_containment_many_seeds(name: str, spec: str, others: OthersMode) -> None:
    transitions, _, _ = _check(name, spec, others, range(4, 40))
    assert transitions > 0


def test_scalar_and_vectorised_cells_agree() -> None:
    spec = load_any_spec(DATA_DIR / "shields" / "sumo-crosswalk.toml")
    scenario = dataclasses.replace(load_scenario("crosswalk"), duration_s=70.0)
    sg = scenario_game(spec.game, spec.parameters, scenario)
    seen = 0
    with SumoSession(scenario, geometry=sg.geometry) as sim:
        while sim.time_s < scenario.duration_s:
            snap = sim.observe()
            if snap is not None and snap.others:
                assert [sg.other_cell(u) for u in snap.others] == list(sg.other_cells(snap.others))
                seen += len(snap.others)
            sim.step()
    assert seen > 100
