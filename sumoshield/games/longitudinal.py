"""Sound finite abstractions of road users moving along a path.

This is the game core's side of the SUMO shields: it knows nothing of SUMO, only
the numbers a scenario implies (step length, decision period, speed ranges,
acceleration bounds, the extent of the conflict zone). The SUMO side derives
those numbers (``sumoshield/abstraction/derive.py``) and maps observations onto cells
with :meth:`VehicleAxis.cell` and :meth:`PedestrianAxis.cell`.

**Vehicles.** A vehicle's state is ``d``, the distance from its front bumper to
the entry of its conflict zone along its own path (positive before the zone),
and its speed ``v``. It occupies the zone while ``-extent <= d <= 0``, with
``extent`` the zone's length plus the vehicle's length, and has passed it below
``-extent``. Cells are a grid in ``d`` from ``-extent`` (the last cell open above:
everything beyond the range, including road users not seen yet) times speed
cells: a "stopped" cell ``[0, STOP_MPS]``, then ``(STOP_MPS, dv]``, ``(dv, 2dv]``, ….

SUMO's default (Euler) update over one step ``dt`` is ``v' = clip(v + a·dt, 0,
v_max)``, then ``x' = x + v'·dt``. Over a decision period of ``N`` steps with a
per-step acceleration in ``[a_lo, a_hi]``, the final speed and the distance
travelled are monotone in the initial speed and in every step's acceleration.
So from a cell ``[d_lo, d_hi) × [v_lo, v_hi]`` the successor lies in
``[d_lo - s(v_hi, a_hi), d_hi - s(v_lo, a_lo)] × [v_N(v_lo, a_lo), v_N(v_hi,
a_hi)]``, where ``s`` sums the ``N`` clipped new speeds times ``dt``; every cell
that this box touches is a successor (boundaries included, generously). The
Euler bound with the new speeds also contains the ballistic update, whose step
uses the mean of old and new speed.

**Collisions between decision points.** If two road users are in their zones
at some instant ``tau`` of the period starting at decision ``n``, then at ``n``
each was at ``d(n) = d(tau) + (distance travelled until tau)``, so
``-extent <= d(n) <= s(v_hi, a_max)``. A cell is *occupying* when its ``d``
interval meets ``[-extent, s(v_hi, a_max)]``; a pair of occupying cells is
unsafe. A shield that keeps every decision point out of unsafe pairs therefore
excludes collisions at every instant, not just at the samples.

**Pedestrians.** A pedestrian's state is ``q``, its planar distance to the
conflict region (where it would overlap the ego's lane on the crossing). It
can stop, turn and run at any moment, so only its top speed ``u`` matters, and
distance to a set is 1-Lipschitz. SUMO's striping model moves pedestrians
sideways between stripes and repositions them between a walking area and the
crossing, so the observed ``q`` is not ``u``-Lipschitz itself; the abstraction
assumes it stays within ``J`` (``displacement_m``) of a coordinate ``s`` that is
(``tools/measure_pedestrian_displacement.py``: 0.68 m needed at the top speed
over 30 seeds, SUMO's pedestrians and stress mode alike). Cells are a grid in
``s`` from 0, the last open above; ``s`` changes by at most ``u·T`` per period,
and a cell is occupying when ``s_lo <= u·T + J``. Under the route-following
assumption a pedestrian whose progress along the crossing is more than ``2 J``
past the region (in its walking direction) is passed for good.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

import numpy as np

from sumoshield.games.factored import FactoredGame
from sumoshield.games.game import BoolArray, Csr, IntArray

TRAFFIC_LABELS: Final[tuple[str, str, str]] = ("D", "S", "A")
"""The ego's actions in every traffic game: brake, keep speed, accelerate (action ``a``
is ``TRAFFIC_LABELS[a]``); also the tie-break order of corrective actions."""


def action_accelerations(decel_mps2: float, accel_mps2: float) -> tuple[float, float, float]:
    """The acceleration of each of :data:`TRAFFIC_LABELS`, in m/s², in that order.

    ``D`` brakes at ``decel_mps2``, ``S`` keeps the speed, ``A`` accelerates at
    ``accel_mps2``: the harness applies exactly these over a decision period, so the
    games, the shields' plans and the runtime all use this one map.
    """
    return (-decel_mps2, 0.0, accel_mps2)


ABSTRACTION_VERSION = 5
"""Bumped whenever the abstraction below changes: it is part of every SUMO shield's
spec hash, so that cached artifacts built by an older abstraction are not reused."""

EPS = 1e-6
"""Slack on every cell boundary test: a value on a boundary counts for both cells."""

STOP_MPS = 0.01
"""Speeds up to this are the "stopped" cell: braking ends there exactly, so a
stopped vehicle's abstract successor does not creep forward."""


@dataclass(frozen=True, slots=True)
class Timing:
    """SUMO's step and the shield's decision period (a whole number of steps)."""

    step_s: float
    period_s: float

    @property
    def steps(self) -> int:
        return round(self.period_s / self.step_s)


@dataclass(frozen=True, slots=True)
class VehicleAxis:
    """A vehicle's abstraction: zone extent, grid and dynamics bounds."""

    extent_m: float
    max_distance_m: float
    distance_step_m: float
    max_speed_mps: float
    speed_step_mps: float
    accel_mps2: float
    decel_mps2: float
    jump_m: float = 0.0
    """Largest change of ``d`` per period besides driving (a vehicle switching lane
    chains on a multi-lane road; see :class:`~sumoshield.sim.geometry.VehicleConflict`)."""

    @property
    def n_d(self) -> int:
        return math.ceil((self.max_distance_m + self.extent_m) / self.distance_step_m) + 1

    @property
    def n_v(self) -> int:
        """Speed cells: ``[0, STOP]``, then ``(STOP, dv]``, ``(dv, 2dv]``, … up to the top speed."""
        return 1 + math.ceil(self.max_speed_mps / self.speed_step_mps - EPS)

    def speed_cell(self, v: np.ndarray) -> IntArray:
        v = np.asarray(v, dtype=np.float64)
        j = np.ceil(v / self.speed_step_mps - 1e-12).astype(np.int64)
        return np.where(v <= STOP_MPS, 0, np.clip(j, 1, self.n_v - 1))

    @property
    def n_states(self) -> int:
        return self.n_d * self.n_v

    def cell_of(self, d: float, v: float) -> int:
        """:meth:`cell` of one road user, without numpy's per-call overhead."""
        if d < -self.extent_m:
            return self.n_states
        n_v, dv = self.n_v, self.speed_step_mps
        k = min(math.floor((d + self.extent_m) / self.distance_step_m), self.n_d - 1)
        j = 0 if v <= STOP_MPS else min(max(math.ceil(v / dv - 1e-12), 1), n_v - 1)
        return k * n_v + j

    def cell(self, d: np.ndarray, v: np.ndarray) -> IntArray:
        """Part states of continuous ``(d, v)``; ``n_states`` means passed."""
        d = np.asarray(d, dtype=np.float64)
        v = np.asarray(v, dtype=np.float64)
        k = np.floor((d + self.extent_m) / self.distance_step_m).astype(np.int64)
        k = np.minimum(k, self.n_d - 1)
        j = self.speed_cell(v)
        return np.where(d < -self.extent_m, self.n_states, k * self.n_v + j)

    def bounds(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Per part state: ``d_lo, d_hi, v_lo, v_hi`` (``d_hi = inf`` on the last row)."""
        k = np.repeat(np.arange(self.n_d), self.n_v)
        j = np.tile(np.arange(self.n_v), self.n_d)
        d_lo = -self.extent_m + k * self.distance_step_m
        d_hi = np.where(k == self.n_d - 1, np.inf, d_lo + self.distance_step_m)
        v_lo = np.where(j == 0, 0.0, np.where(j == 1, STOP_MPS, (j - 1) * self.speed_step_mps))
        v_hi = np.where(j == 0, STOP_MPS, np.minimum(j * self.speed_step_mps, self.max_speed_mps))
        return d_lo, d_hi, v_lo.astype(np.float64), v_hi

    def travel(self, v0: np.ndarray, accel: float, timing: Timing) -> tuple[np.ndarray, np.ndarray]:
        """Distance travelled and final speed over one period at constant acceleration."""
        v = np.asarray(v0, dtype=np.float64).copy()
        dist = np.zeros_like(v)
        for _ in range(timing.steps):
            v = np.clip(v + accel * timing.step_s, 0.0, self.max_speed_mps)
            dist += v * timing.step_s
        return dist, v

    def occupying(self, timing: Timing, drop_m: float | None = None) -> BoolArray:
        """Cells from which the road user may be in the zone within a period
        (``drop_m``: :meth:`moves`)."""
        d_lo, d_hi, _, v_hi = self.bounds()
        reach, _ = self.travel(v_hi, self.accel_mps2, timing)
        down = (self.jump_m if drop_m is None else drop_m) + EPS
        return (d_lo <= reach + down) & (d_hi >= -self.extent_m - self.jump_m - EPS)

    def moves(
        self, accel_lo: float, accel_hi: float, timing: Timing, drop_m: float | None = None
    ) -> Csr:
        """Successor cells under per-step accelerations in ``[accel_lo, accel_hi]``.

        ``d`` may jump by ``jump_m`` besides driving, either way; or, with
        ``drop_m``, up by ``jump_m`` but down by ``drop_m`` only (a vehicle that
        commits to a way with a later zone is farther than mapped, never nearer:
        :class:`~sumoshield.sim.geometry.VehicleConflict`).
        """
        d_lo, d_hi, v_lo, v_hi = self.bounds()
        far, v_top = self.travel(v_hi, accel_hi, timing)
        near, v_bot = self.travel(v_lo, accel_lo, timing)
        down = self.jump_m if drop_m is None else drop_m
        nd_lo, nd_hi = d_lo - far - down, d_hi - near + self.jump_m
        # A road user that cannot move stays where it is: no slack below then, or
        # a stopped vehicle would creep into the next cell in the abstraction.
        moving = (far > 0) | (down > 0)
        k_lo = np.floor((nd_lo + self.extent_m) / self.distance_step_m - EPS * moving)
        x_hi = (np.minimum(nd_hi, 1e9) + self.extent_m) / self.distance_step_m
        # The upper end is exclusive; where the road user surely moves, allow slack.
        k_hi = np.where(
            (near > 0) | (self.jump_m > 0), np.floor(x_hi + EPS), np.ceil(x_hi - EPS) - 1
        )
        k_lo = np.clip(k_lo, -1, self.n_d - 1).astype(np.int64)  # -1: passed
        k_hi = np.clip(k_hi, -1, self.n_d - 1).astype(np.int64)
        j_lo = self.speed_cell(np.maximum(v_bot - EPS, 0.0))
        j_hi = self.speed_cell(v_top + EPS)
        src, dst = _boxes(k_lo, k_hi, j_lo, j_hi, self.n_v, passed=self.n_states)
        return Csr.from_pairs(self.n_states, src, dst)


@dataclass(frozen=True, slots=True)
class PedestrianAxis:
    """A pedestrian's abstraction: a smooth distance to the conflict region, top speed.

    The cells are over a *smooth* coordinate ``s`` that changes by at most
    ``max_speed_mps`` per second; an observed distance ``q`` lies within
    ``displacement_m`` of it (:meth:`cells_of` maps an observation to every cell
    of ``[q - J, q + J]``). The body can overlap the region in a period only if
    ``s`` at its start is at most ``u·T + J``.
    """

    max_distance_m: float
    distance_step_m: float
    max_speed_mps: float
    displacement_m: float = 0.0
    route_following: bool = False
    """Progress along the walking route never decreases (beyond ``2 J``): a
    pedestrian past the region is in the passed state for good. (The game is the
    same; the mapping of observations differs.)"""
    keep_walking_mps: float = 0.0
    """``keep-walking``: on a crossing a pedestrian's progress in its walking
    direction grows at least this fast (beyond ``2 J``); 0: it may stop anywhere.
    (The game is the same; the composed shield reads it,
    :func:`sumoshield.games.occupancy.passing_times`.)"""

    def reach(self, timing: Timing) -> float:
        """How close ``s`` must be for the body to reach the region within a period."""
        return self.max_speed_mps * timing.period_s + self.displacement_m

    def steps(self, timing: Timing) -> np.ndarray:
        """Per cell, the largest change of ``s`` in one period."""
        lo, _ = self.bounds()
        return np.full_like(lo, self.max_speed_mps * timing.period_s)

    def cells_of(self, q: float) -> range:
        """Every cell the smooth coordinate may be in for an observed distance ``q``."""
        step, top = self.distance_step_m, self.n_states - 1
        hi = min(int(max(q + self.displacement_m, 0.0) // step), top)
        return range(self.nearest_cell_of(q), hi + 1)

    def nearest_cell_of(self, q: float) -> int:
        """The nearest of :meth:`cells_of` (the first)."""
        step, top = self.distance_step_m, self.n_states - 1
        return min(int(max(q - self.displacement_m, 0.0) // step), top)

    @property
    def n_states(self) -> int:
        return math.ceil(self.max_distance_m / self.distance_step_m) + 1

    def cell(self, q: np.ndarray) -> IntArray:
        q = np.maximum(np.asarray(q, dtype=np.float64), 0.0)
        k = np.floor(q / self.distance_step_m).astype(np.int64)
        return np.minimum(k, self.n_states - 1)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        k = np.arange(self.n_states)
        lo = k * self.distance_step_m
        hi = np.where(k == self.n_states - 1, np.inf, lo + self.distance_step_m)
        return lo.astype(np.float64), hi

    def occupying(self, timing: Timing) -> BoolArray:
        lo, _ = self.bounds()
        return lo <= self.reach(timing) + EPS

    def moves(self, timing: Timing) -> Csr:
        lo, hi = self.bounds()
        step = self.steps(timing)
        k_lo = np.floor(np.maximum(lo - step, 0.0) / self.distance_step_m - EPS)
        k_hi = np.floor(np.minimum(hi + step, 1e9) / self.distance_step_m + EPS)
        k_lo = np.clip(k_lo, 0, self.n_states - 1).astype(np.int64)
        k_hi = np.clip(k_hi, 0, self.n_states - 1).astype(np.int64)
        zeros = np.zeros_like(k_lo)
        src, dst = _boxes(k_lo, k_hi, zeros, zeros, 1, passed=self.n_states)
        return Csr.from_pairs(self.n_states, src, dst)


def _boxes(
    k_lo: IntArray, k_hi: IntArray, j_lo: IntArray, j_hi: IntArray, n_v: int, passed: int
) -> tuple[IntArray, IntArray]:
    """Edges from each source to every cell of its box; ``k = -1`` is the passed state."""
    src_list, dst_list = [], []
    n = len(k_lo)
    src = np.arange(n, dtype=np.int64)
    for dk in range(int((k_hi - k_lo).max()) + 1):
        for dj in range(int((j_hi - j_lo).max()) + 1):
            k, j = k_lo + dk, j_lo + dj
            ok = (k <= k_hi) & (j <= j_hi)
            cell = np.where(k < 0, passed, k * n_v + j)
            src_list.append(src[ok])
            dst_list.append(cell[ok])
    return np.concatenate(src_list), np.concatenate(dst_list)


@dataclass(frozen=True, slots=True)
class LongitudinalParams:
    """Everything a SUMO shield game depends on (hashed into its spec).

    ``ego_accel_mps2`` maps each label to the acceleration the harness applies
    exactly over the period. Exactly one of ``vehicle`` and ``pedestrian`` is set.
    """

    timing: Timing
    ego: VehicleAxis
    ego_accel_mps2: dict[str, float]
    vehicle: VehicleAxis | None = None
    pedestrian: PedestrianAxis | None = None


def longitudinal_game(name: str, p: LongitudinalParams) -> FactoredGame:
    """The factored game: ego against one vehicle or one pedestrian."""
    labels = tuple(p.ego_accel_mps2)
    ego_moves = tuple(p.ego.moves(a, a, p.timing) for a in p.ego_accel_mps2.values())
    ego_occ = p.ego.occupying(p.timing)
    if p.vehicle is not None:
        other = p.vehicle.moves(-p.vehicle.decel_mps2, p.vehicle.accel_mps2, p.timing)
        other_occ = p.vehicle.occupying(p.timing)
        initial_other = p.vehicle.n_states - p.vehicle.n_v
    elif p.pedestrian is not None:
        other = p.pedestrian.moves(p.timing)
        other_occ = p.pedestrian.occupying(p.timing)
        initial_other = p.pedestrian.n_states - 1
    else:
        raise ValueError("a longitudinal game needs a vehicle or a pedestrian")
    unsafe = ego_occ[:, None] & other_occ[None, :]
    initial_ego = p.ego.n_states - p.ego.n_v
    return FactoredGame(name, labels, ego_moves, other, unsafe, (initial_ego, initial_other))
