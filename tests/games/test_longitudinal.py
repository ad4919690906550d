"""The longitudinal abstraction contains every continuous successor (no SUMO)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sumoshield.games.longitudinal import (
    STOP_MPS,
    LongitudinalParams,
    PedestrianAxis,
    Timing,
    VehicleAxis,
    longitudinal_game,
)

TIMING = Timing(0.1, 0.5)
AXIS = VehicleAxis(
    extent_m=15.7,
    max_distance_m=60.0,
    distance_step_m=2.0,
    max_speed_mps=16.7,
    speed_step_mps=1.0,
    accel_mps2=2.6,
    decel_mps2=9.0,
)


def _simulate(
    d: np.ndarray, v: np.ndarray, accels: np.ndarray, axis: VehicleAxis
) -> tuple[np.ndarray, np.ndarray]:
    """SUMO's Euler update with a per-step acceleration, speeds clipped."""
    for a in accels.T:
        v = np.clip(v + a * TIMING.step_s, 0.0, axis.max_speed_mps)
        d = d - v * TIMING.step_s
    return d, v


@pytest.mark.parametrize("accel_range", [(-9.0, 2.6), (-4.5, -4.5), (0.0, 0.0), (3.0, 3.0)])
def test_vehicle_successors_contain_simulation(accel_range: tuple[float, float]) -> None:
    rng = np.random.default_rng(0)
    lo, hi = accel_range
    moves = AXIS.moves(lo, hi, TIMING)
    n = 200_000
    d = rng.uniform(-AXIS.extent_m, AXIS.max_distance_m + 20, n)
    v = np.where(rng.random(n) < 0.1, 0.0, rng.uniform(0, AXIS.max_speed_mps, n))
    # Bang-bang and uniformly random per-step accelerations.
    steps = TIMING.steps
    accels = np.where(rng.random((n, steps)) < 0.5, lo, hi)
    accels[: n // 2] = rng.uniform(lo, hi, (n // 2, steps))
    src = AXIS.cell(d, v)
    d2, v2 = _simulate(d, v, accels, AXIS)
    dst = AXIS.cell(d2, v2)
    for s, t in zip(src, dst, strict=True):
        if s == AXIS.n_states:
            continue
        assert t in moves.row(s) or (t == AXIS.n_states and AXIS.n_states in moves.row(s))


@pytest.mark.parametrize("drop", [0.0, 2.5])
def test_upward_jumps_and_small_drops_are_contained(drop: float) -> None:
    """A vehicle switching lane chains: ``d`` jumps up by up to ``jump_m`` or drops
    by up to ``drop_m`` besides driving; ``moves(drop_m=...)`` holds every such
    successor."""
    axis = dataclasses.replace(AXIS, jump_m=6.0)
    rng = np.random.default_rng(2)
    moves = axis.moves(-9.0, 2.6, TIMING, drop_m=drop)
    n = 100_000
    d = rng.uniform(-axis.extent_m, axis.max_distance_m + 20, n)
    v = rng.uniform(0, axis.max_speed_mps, n)
    accels = rng.uniform(-9.0, 2.6, (n, TIMING.steps))
    accels[: n // 2] = 2.6  # the farthest a period takes it
    src = axis.cell(d, v)
    d2, v2 = _simulate(d, v, accels, axis)
    d2 = d2 + np.where(rng.random(n) < 0.5, rng.uniform(-drop, 0.0, n), rng.uniform(0, 6.0, n))
    dst = axis.cell(d2, v2)
    for s, t in zip(src, dst, strict=True):
        if s != axis.n_states:
            assert t in moves.row(s) or (t == axis.n_states and axis.n_states in moves.row(s))


def test_with_upward_jumps_a_vehicle_comes_no_nearer_than_it_drives() -> None:
    """Without ``drop_m`` a jump goes either way, so a far vehicle may come
    ``jump_m`` nearer each period than it can drive; with ``drop_m = 0`` never."""
    axis = dataclasses.replace(AXIS, jump_m=6.0)
    far, _ = axis.travel(np.array([axis.max_speed_mps]), axis.accel_mps2, TIMING)
    d_lo, _, _, _ = axis.bounds()
    for drop, reach in ((0.0, float(far[0])), (None, float(far[0]) + 6.0)):
        moves = axis.moves(-9.0, 2.6, TIMING, drop_m=drop)
        top = axis.n_d - 1
        cell = top * axis.n_v + axis.n_v - 1  # the farthest row, at the top speed
        nearest = min(d_lo[t] for t in moves.row(cell) if t != axis.n_states)
        assert d_lo[cell] - reach - axis.distance_step_m <= nearest
        assert nearest <= d_lo[cell] - reach + axis.distance_step_m


def test_braking_from_standstill_stays_put() -> None:
    moves = AXIS.moves(-4.5, -4.5, TIMING)
    for k in range(AXIS.n_d):
        stopped = k * AXIS.n_v
        assert list(moves.row(stopped)) == [stopped]
    assert 4.5 * TIMING.step_s > STOP_MPS


def test_occupancy_covers_collisions_between_decisions() -> None:
    """In the zone at some step of a period implies occupying at its start."""
    rng = np.random.default_rng(1)
    occ = AXIS.occupying(TIMING)
    n = 100_000
    d = rng.uniform(-AXIS.extent_m - 5, 40, n)
    v = rng.uniform(0, AXIS.max_speed_mps, n)
    cur_d, cur_v = d.copy(), v.copy()
    inside = np.zeros(n, dtype=bool)
    for _ in range(TIMING.steps):
        cur_v = np.clip(cur_v + rng.uniform(-9, 2.6, n) * TIMING.step_s, 0, AXIS.max_speed_mps)
        cur_d = cur_d - cur_v * TIMING.step_s
        inside |= (cur_d <= 0) & (cur_d >= -AXIS.extent_m)
    inside |= (d <= 0) & (d >= -AXIS.extent_m)
    cells = AXIS.cell(d, v)
    live = cells < AXIS.n_states
    assert np.all(occ[cells[live & inside]])


def test_pedestrian_successors_contain_any_walk() -> None:
    axis = PedestrianAxis(max_distance_m=30.0, distance_step_m=0.5, max_speed_mps=2.26)
    moves = axis.moves(TIMING)
    rng = np.random.default_rng(2)
    q = rng.uniform(0, 40, 100_000)
    q2 = np.maximum(q + rng.uniform(-1, 1, q.size) * axis.max_speed_mps * TIMING.period_s, 0)
    for s, t in zip(axis.cell(q), axis.cell(q2), strict=True):
        assert t in moves.row(s)


def test_game_shape() -> None:
    p = LongitudinalParams(TIMING, AXIS, {"D": -4.5, "S": 0.0, "A": 3.0}, vehicle=AXIS)
    g = longitudinal_game("t", p)
    assert g.unsafe.shape == (AXIS.n_states, AXIS.n_states)
    assert g.labels == ("D", "S", "A")


def test_scalar_cell_matches_vectorised() -> None:
    rng = np.random.default_rng(3)
    d = rng.uniform(-30, 150, 5000)
    v = np.where(rng.random(5000) < 0.2, 0.0, rng.uniform(0, 17, 5000))
    v[:50] = np.arange(50) * 0.5  # exact cell boundaries
    assert [AXIS.cell_of(a, b) for a, b in zip(d, v, strict=True)] == list(AXIS.cell(d, v))
