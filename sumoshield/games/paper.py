"""The paper's three reference games, exactly as ``paper-games.md`` fixes them.

* :func:`car_game` — the car–car intersection (ego against one crossing car).
* :func:`pedestrian_game` — the car–pedestrian crosswalk.
* :func:`gridworld_game` — the robot-and-kid gridworld on a ``parkN`` layout.

Every parameter defaults to the reference implementation's value and can be
overridden (the shield spec files in ``shields/`` do so by key).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sumoshield.errors import ConfigError
from sumoshield.games.factored import FactoredGame
from sumoshield.games.game import Csr, Game, GameSize, IntArray
from sumoshield.games.longitudinal import TRAFFIC_LABELS
from sumoshield.inputs import read_text

MAX_LAYOUT_SIDE = 100
"""Largest gridworld width or height a layout may have."""


def _trunc_to_step(x: IntArray | np.ndarray, step: int) -> IntArray:
    """Round toward zero to a multiple of ``step`` (the reference's ``round2``)."""
    return (np.trunc(np.asarray(x, dtype=np.float64) / step) * step).astype(np.int64)


@dataclass(frozen=True, slots=True)
class CarParams:
    """Parameters of the car–car game (reference defaults)."""

    max_distance_m: int = 100
    distance_step_m: int = 2
    max_speed_mps: int = 10
    speed_change_mps: dict[str, int] = field(default_factory=lambda: {"D": -2, "S": 0, "A": 1})
    round_s: float = 0.5
    zone_m: int = 2
    flag_max_speed_mps: int = 8


@dataclass(frozen=True, slots=True)
class PedestrianParams:
    """Parameters of the car–pedestrian game (reference defaults)."""

    max_distance_m: int = 100
    max_speed_mps: int = 20
    speed_change_mps: dict[str, int] = field(default_factory=lambda: {"D": -2, "S": 0, "A": 1})
    round_s: float = 0.5
    zone_m: int = 3
    unsafe_min_speed_mps: int = 2
    flag_max_speed_mps: int = 8
    max_pedestrian: int = 100


@dataclass(frozen=True, slots=True)
class CarPart:
    """A car on an approach: distance to the crossing and speed (plus the flag ``w``).

    ``states`` lists ``(distance, speed, w)`` per part state; the passed state
    is ``len(states)``.
    """

    states: IntArray
    index: IntArray  # [distance // step, speed, w] -> part state, -1 if absent


def _car_part(p: CarParams, with_flag: bool) -> CarPart:
    n_d = p.max_distance_m // p.distance_step_m + 1
    rows: list[tuple[int, int, int]] = []
    for di in range(n_d):
        for v in range(p.max_speed_mps + 1):
            flags = (0, 1) if with_flag and v <= p.flag_max_speed_mps else (0,)
            rows.extend((di * p.distance_step_m, v, w) for w in flags)
    states = np.array(rows, dtype=np.int64)
    index = np.full((n_d, p.max_speed_mps + 1, 2), -1, dtype=np.int64)
    index[states[:, 0] // p.distance_step_m, states[:, 1], states[:, 2]] = np.arange(len(states))
    return CarPart(states, index)


def _car_moves(p: CarParams, part: CarPart, label: str, set_flag: bool) -> Csr:
    """One move of a car part: speed change, then position update with the new speed."""
    d, v = part.states[:, 0], part.states[:, 1]
    v2 = np.clip(v + p.speed_change_mps[label], 0, p.max_speed_mps)
    d2 = _trunc_to_step(d - v2 * p.round_s, p.distance_step_m)
    passed = d2 < 0
    d2 = np.minimum(d2, p.max_distance_m)
    if set_flag:
        w2 = ((label == "A") & (v <= p.flag_max_speed_mps) & (v2 <= p.flag_max_speed_mps)).astype(
            np.int64
        )
    else:
        w2 = part.states[:, 2]
    d2c = np.where(passed, 0, d2)
    w2 = np.where(v2 <= p.flag_max_speed_mps, w2, 0)
    target = part.index[d2c // p.distance_step_m, v2, w2]
    target = np.where(passed, len(part.states), target)
    assert np.all(target >= 0)
    src = np.arange(len(part.states), dtype=np.int64)
    return Csr.from_pairs(len(part.states), src, target)


def car_factored(p: CarParams | None = None) -> FactoredGame:
    """The car game in factored form: ego part ``(ed, ev, w)``, adversary ``(ad, av)``."""
    p = p or CarParams()
    ego = _car_part(p, with_flag=True)
    adv = _car_part(p, with_flag=False)
    ego_moves = tuple(_car_moves(p, ego, a, set_flag=True) for a in TRAFFIC_LABELS)
    adv_src, adv_dst = [], []
    for a in TRAFFIC_LABELS:
        rel = _car_moves(p, adv, a, set_flag=False)
        adv_src.append(np.repeat(np.arange(rel.n, dtype=np.int64), rel.degree))
        adv_dst.append(rel.indices)
    adv_moves = Csr.from_pairs(len(adv.states), np.concatenate(adv_src), np.concatenate(adv_dst))
    unsafe = (ego.states[:, 0] <= p.zone_m)[:, None] & (adv.states[:, 0] <= p.zone_m)[None, :]
    top = p.max_distance_m // p.distance_step_m
    initial = (int(ego.index[top, 0, 0]), int(adv.index[top, 0, 0]))
    return FactoredGame("paper-intersection", TRAFFIC_LABELS, ego_moves, adv_moves, unsafe, initial)


def car_factored_size(p: CarParams) -> GameSize:
    """:class:`GameSize` of :func:`car_factored` (its parts' state lists only)."""
    n_ego = len(_car_part(p, with_flag=True).states)
    n_other = len(_car_part(p, with_flag=False).states)
    return GameSize.factored(len(TRAFFIC_LABELS), n_ego, n_other)


def car_game(p: CarParams | None = None) -> Game:
    """The reference car game: the factored game with one joint sink."""
    return car_factored(p).product(joint_sink=True)


def _crosswalk_car(p: PedestrianParams) -> CarParams:
    """The car of the crosswalk game: 1 m cells."""
    return CarParams(
        max_distance_m=p.max_distance_m,
        distance_step_m=1,
        max_speed_mps=p.max_speed_mps,
        speed_change_mps=p.speed_change_mps,
        round_s=p.round_s,
        flag_max_speed_mps=p.flag_max_speed_mps,
    )


def pedestrian_game_size(p: PedestrianParams) -> GameSize:
    """:class:`GameSize` of :func:`pedestrian_game` (one state set for both players)."""
    n = len(_car_part(_crosswalk_car(p), with_flag=True).states) * (p.max_pedestrian + 1) + 1
    return GameSize(len(TRAFFIC_LABELS), n, n)


def pedestrian_game(p: PedestrianParams | None = None) -> Game:
    """The reference car–pedestrian game.

    State ``(d1, v, w, d2)``: car distance, car speed, flag, pedestrian variable.
    The pedestrian's turn may move ``d1`` as well, so this game is not factored.
    """
    p = p or PedestrianParams()
    car = _car_part(_crosswalk_car(p), with_flag=True)
    n_car, n_ped = len(car.states), p.max_pedestrian + 1
    sink = n_car * n_ped
    n = sink + 1
    d1, v, w = (np.repeat(car.states[:, i], n_ped) for i in range(3))
    d2 = np.tile(np.arange(n_ped, dtype=np.int64), n_car)
    src = np.arange(sink, dtype=np.int64)

    ego_rels = []
    for a in TRAFFIC_LABELS:
        v2 = np.clip(v + p.speed_change_mps[a], 0, p.max_speed_mps)
        d1n = _trunc_to_step(d1 - v2 * p.round_s, 1)
        passed = d1n < 0
        d1n = np.minimum(np.where(passed, 0, d1n), p.max_distance_m)
        w2 = ((a == "A") & (v2 <= p.flag_max_speed_mps)).astype(np.int64)
        car2 = car.index[d1n, v2, w2]
        dst = np.where(passed, sink, car2 * n_ped + d2)
        ego_rels.append(Csr.from_pairs(n, np.append(src, sink), np.append(dst, sink)))

    env_src, env_dst = [np.append(src, sink)], [np.append(src, sink)]  # stay
    for delta in (-1, 1):
        d2n = np.clip(d2 + delta, 0, p.max_pedestrian)
        env_src.append(src)
        env_dst.append(car.index[d1, v, w] * n_ped + d2n)
        d1n = np.minimum(d1 + delta, p.max_distance_m)
        passed = d1n < 0
        car2 = car.index[np.where(passed, 0, d1n), v, w]
        env_src.append(src)
        env_dst.append(np.where(passed, sink, car2 * n_ped + d2))
    env = Csr.from_pairs(n, np.concatenate(env_src), np.concatenate(env_dst))

    unsafe = np.append((v >= p.unsafe_min_speed_mps) & (d1 <= p.zone_m) & (d1 >= d2), False)
    top = int(car.index[p.max_distance_m, 0, 0])
    initial = top * n_ped + p.max_pedestrian
    return Game(
        "paper-crosswalk", TRAFFIC_LABELS, tuple(ego_rels), env, unsafe, unsafe.copy(), initial
    )


@dataclass(frozen=True, slots=True)
class Layout:
    """A gridworld layout (``parkN.txt``)."""

    width: int
    height: int
    obstacles: frozenset[tuple[int, int]]
    kid_moves: tuple[str, ...]
    robot_moves: tuple[str, ...]

    @staticmethod
    def parse(text: str) -> Layout:
        """Parse a layout; raises ``ValueError`` on anything malformed."""
        tok = text.split()
        try:
            width, height, n_obs = int(tok[0]), int(tok[1]), int(tok[2])
            if not (1 <= width <= MAX_LAYOUT_SIDE and 1 <= height <= MAX_LAYOUT_SIDE):
                raise ValueError(f"width and height must be in [1, {MAX_LAYOUT_SIDE}]")
            if n_obs < 0:
                raise ValueError("the obstacle count must be non-negative")
            pos = 3
            obstacles = set()
            for _ in range(n_obs):
                obstacles.add((int(tok[pos]), int(tok[pos + 1])))
                pos += 2
            n_kid = int(tok[pos])
            kid = tuple(tok[pos + 1 : pos + 1 + n_kid])
            pos += 1 + n_kid
            n_robot = int(tok[pos])
            robot = tuple(tok[pos + 1 : pos + 1 + n_robot])
        except IndexError:
            raise ValueError("truncated layout") from None
        if len(robot) != n_robot or len(kid) != n_kid or n_kid < 1 or n_robot < 1:
            raise ValueError("truncated layout")
        if n_robot > 64:
            raise ValueError("at most 64 robot moves are supported")
        for move in kid + robot:
            if not move or any(ch not in _STEP for ch in move):
                raise ValueError(f"move {move!r} is not a word over {''.join(_STEP)}")
        return Layout(width, height, frozenset(obstacles), kid, robot)

    @staticmethod
    def load(path: Path) -> Layout:
        """Read and parse a layout file (one-line :class:`ConfigError` on failure)."""
        text = read_text(path, "Layout file")
        try:
            return Layout.parse(text)
        except ValueError as exc:
            raise ConfigError(
                f"Layout file {Path(path).name} must be a parkN layout "
                f"(width height obstacles... kid moves robot moves): {exc}."
            ) from None

    def free(self, cell: tuple[int, int]) -> bool:
        x, y = cell
        return 0 <= x < self.width and 0 <= y < self.height and cell not in self.obstacles


_STEP = {"U": (0, 1), "D": (0, -1), "L": (-1, 0), "R": (1, 0), "S": (0, 0)}


def _apply(
    layout: Layout, at: tuple[int, int], other: tuple[int, int], move: str
) -> tuple[int, int] | None:
    """Where ``move`` from ``at`` ends, or None if it is illegal there."""
    x, y = at
    for i, ch in enumerate(move):
        dx, dy = _STEP[ch]
        x, y = x + dx, y + dy
        if not layout.free((x, y)):
            return None
        if i < len(move) - 1 and (x, y) == other:
            return None
    return (x, y)


@dataclass(frozen=True, slots=True, eq=False)
class Gridworld:
    """The gridworld game with its state decoding.

    ``ctrl_cells[s] = (robot_x, robot_y, kid_x, kid_y)`` for controller state
    ``s``; likewise ``env_cells`` for environment states (the robot has moved).
    """

    game: Game
    layout: Layout
    ctrl_cells: IntArray
    env_cells: IntArray


def gridworld_size(layout: Layout) -> GameSize:
    """An upper bound on :func:`gridworld`'s size: every pair of free cells, both turns."""
    free = layout.width * layout.height - len(layout.obstacles)
    return GameSize(len(layout.robot_moves), free * free, free * free)


def gridworld(layout: Layout) -> Gridworld:
    """The robot-and-kid game, restricted to states reachable from the start."""
    start = ((0, 0), (layout.width - 1, layout.height - 1))
    ctrl: dict[tuple[tuple[int, int], tuple[int, int]], int] = {start: 0}
    env: dict[tuple[tuple[int, int], tuple[int, int]], int] = {}
    ego_edges: list[list[tuple[int, int]]] = [[] for _ in layout.robot_moves]
    env_edges: list[tuple[int, int]] = []
    queue: deque[tuple[bool, tuple[tuple[int, int], tuple[int, int]]]] = deque([(True, start)])
    while queue:
        is_ctrl, (robot, kid) = queue.popleft()
        if is_ctrl:
            s = ctrl[(robot, kid)]
            for a, move in enumerate(layout.robot_moves):
                end = _apply(layout, robot, kid, move)
                if end is None:
                    continue
                key = (end, kid)
                if key not in env:
                    env[key] = len(env)
                    queue.append((False, key))
                ego_edges[a].append((s, env[key]))
        else:
            t = env[(robot, kid)]
            for move in layout.kid_moves:
                end = _apply(layout, kid, robot, move)
                if end is None:
                    continue
                key = (robot, end)
                if key not in ctrl:
                    ctrl[key] = len(ctrl)
                    queue.append((True, key))
                env_edges.append((t, ctrl[key]))

    def cells(table: dict[tuple[tuple[int, int], tuple[int, int]], int]) -> IntArray:
        out = np.zeros((len(table), 4), dtype=np.int64)
        for (r, k), i in table.items():
            out[i] = (*r, *k)
        return out

    def rel(n: int, edges: list[tuple[int, int]]) -> Csr:
        arr = np.array(edges, dtype=np.int64).reshape(-1, 2)
        return Csr.from_pairs(n, arr[:, 0], arr[:, 1])

    ctrl_cells, env_cells = cells(ctrl), cells(env)
    game = Game(
        name="paper-gridworld",
        labels=layout.robot_moves,
        ego=tuple(rel(len(ctrl), e) for e in ego_edges),
        env=rel(len(env), env_edges),
        unsafe_ctrl=(ctrl_cells[:, :2] == ctrl_cells[:, 2:]).all(axis=1),
        unsafe_env=(env_cells[:, :2] == env_cells[:, 2:]).all(axis=1),
        initial=0,
    )
    return Gridworld(game, layout, ctrl_cells, env_cells)
