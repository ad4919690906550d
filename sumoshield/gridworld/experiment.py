"""The paper's treasure experiment (Table 2) on a gridworld, many plays in lockstep.

One treasure at a time lies on a uniformly random free cell; the robot scores
+1 when a move of its ends on it, and a new treasure is drawn. The robot proposes
moves towards the treasure, the kid chases the robot's true cell (both
stochastic, :mod:`sumoshield.gridworld.policy`). The shield of delay ``k`` sees
the controller state of ``k`` rounds ago and the ``k`` actions applied since
(full-state model) and replaces a proposal outside its allowed set
(:class:`~sumoshield.gridworld.correction.Correction`).

Counting, chosen to match the reference implementation (``exp3.txt``: "100
rounds with 2000 steps each"; its ``play_game`` alternates robot and kid each
step):

* A play is ``half_moves`` half-moves: robot, kid, robot, … (2000 half-moves are
  1000 robot moves).
* Start-up: the shield needs ``k`` applied actions before its first knowledge
  state exists. The robot's first ``k`` moves are the shield's start-up history
  (stay, ``S``, if ``(s0, S…S)`` is winning, else the lowest winning history);
  the robot proposes nothing then, so they count no intervention (the reference
  plays its precomputed initial moves the same way). They are part of the play
  and may score.
* An intervention is a robot move whose applied action differs from the
  proposed one. A collision is a half-move after which both agents share a cell.
* A knowledge state with no allowed action (impossible from a winning start,
  since ``Wk`` is closed) fails closed: the robot stays, and it is counted.

All plays of one configuration advance together as numpy arrays; every round
draws the same four uniforms per play (proposal, correction, kid, treasure), so
configurations run with the same seed see common random numbers.
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from sumoshield.data import LAYOUTS_DIR, SHIELDS_DIR
from sumoshield.games.game import BoolArray, IntArray
from sumoshield.games.paper import Gridworld, Layout, gridworld
from sumoshield.games.spec import load_spec
from sumoshield.gridworld.correction import Correction, DelayedShields, history_index
from sumoshield.gridworld.policy import FloatArray, KidPolicy, RobotPolicy, draw, free_cells
from sumoshield.shield.synth import SynthesisReport, synthesize


@dataclass(frozen=True, slots=True)
class TreasureConfig:
    """One cell of Table 2: a delay and a correction, over many plays."""

    delay: int
    correction: Correction
    plays: int = 100
    half_moves: int = 2000
    seed: int = 0

    def __post_init__(self) -> None:
        if self.delay < 0:
            raise ValueError(f"delay must be >= 0, got {self.delay}")
        if self.plays < 1 or self.half_moves < 1:
            raise ValueError("plays and half_moves must be positive")


@dataclass(frozen=True, slots=True, eq=False)
class TreasureSetup:
    """Everything a run needs, built once: the game, the policies, the shields."""

    world: Gridworld
    shields: DelayedShields
    robot: RobotPolicy
    kid: KidPolicy
    n_cells: int

    @staticmethod
    def of(world: Gridworld, shields: DelayedShields, strict_robot: bool = False) -> TreasureSetup:
        return TreasureSetup(
            world,
            shields,
            RobotPolicy.of(world, strict=strict_robot),
            KidPolicy.of(world),
            len(free_cells(world.layout)),
        )

    def startup_history(self, delay: int) -> list[int]:
        """The shield's first ``delay`` actions: stay, or the lowest winning history."""
        game = self.world.game
        n_labels = game.n_labels
        stay = game.labels.index("S")
        h = [stay] * delay
        table = self.shields.allowed[delay][game.initial]
        if table[history_index(h, n_labels)] == 0:
            winning = np.flatnonzero(table)
            if len(winning) == 0:
                raise ValueError(f"the initial state is not winning at delay {delay}")
            idx = int(winning[0])
            h = [(idx // n_labels ** (delay - 1 - i)) % n_labels for i in range(delay)]
        return h


@dataclass(frozen=True, slots=True)
class Record:
    """Per shielded robot move (``(moves, plays)`` arrays): what the shield saw and did."""

    observed: IntArray
    history: IntArray
    mask: IntArray
    proposed: IntArray
    applied: IntArray


@dataclass(frozen=True, slots=True)
class TreasureResult:
    """Per-play totals of one configuration."""

    config: TreasureConfig
    score: IntArray
    interventions: IntArray
    collisions: IntArray
    fail_closed: IntArray
    robot_moves: int
    seconds: float
    record: Record | None = field(default=None)

    def summary(self) -> dict[str, float | int | str]:
        """Means per play and totals, JSON-ready."""
        return {
            "delay": self.config.delay,
            "correction": self.config.correction.value,
            "plays": self.config.plays,
            "half_moves": self.config.half_moves,
            "robot_moves": self.robot_moves,
            "score": float(self.score.mean()),
            "score_sd": float(self.score.std(ddof=1)) if len(self.score) > 1 else 0.0,
            "interventions": float(self.interventions.mean()),
            "interventions_sd": (
                float(self.interventions.std(ddof=1)) if len(self.score) > 1 else 0.0
            ),
            "collisions": int(self.collisions.sum()),
            "fail_closed": int(self.fail_closed.sum()),
            "seconds": self.seconds,
        }


def shield_moves(
    shields: DelayedShields,
    correction: Correction,
    delay: int,
    observed: IntArray,
    history: IntArray,
    mask: IntArray,
    proposed: IntArray,
    weights: FloatArray,
    u: FloatArray,
) -> tuple[IntArray, BoolArray]:
    """The shield stage for many plays: keep allowed proposals, replace the others.

    Args:
        shields: The delayed shields.
        correction: How a proposal outside the allowed set is replaced.
        delay: The shield's delay ``k``.
        observed: The observed (``k`` rounds old) controller states.
        history: Indices of the pending actions.
        mask: The allowed masks at those knowledge states.
        proposed: The robot's proposals.
        weights: The robot's move weights (``RESAMPLE`` redraws from them).
        u: Uniform draws in [0, 1) for the random corrections.

    Returns:
        The applied actions, and where the allowed set was empty (the robot then
        stays: fail closed).
    """
    applied = proposed.copy()
    empty = mask == 0
    applied[empty] = shields.fallback
    bad = np.flatnonzero(((mask >> proposed) & 1 == 0) & ~empty)
    if len(bad):
        if correction.heuristic:
            applied[bad] = [
                shields.corrective(correction, delay, int(observed[i]), int(history[i]))
                for i in bad.tolist()
            ]
        else:
            labels = np.arange(shields.n_labels, dtype=np.int64)
            allowed = ((mask[bad, None] >> labels) & 1).astype(np.float64)
            if correction is Correction.RESAMPLE:
                allowed *= weights[bad]
            applied[bad] = draw(allowed, u[bad])
    return applied, empty


def run_treasure(
    setup: TreasureSetup, config: TreasureConfig, record: bool = False
) -> TreasureResult:
    """Play ``config.plays`` plays of the treasure experiment in lockstep."""
    start = time.perf_counter()
    k, corr, plays = config.delay, config.correction, config.plays
    if k > setup.shields.max_delay:
        raise ValueError(f"no shield for delay {k} (have 0..{setup.shields.max_delay})")
    game, robot, kid, shields = setup.world.game, setup.robot, setup.kid, setup.shields
    n_labels = game.n_labels
    keep = n_labels ** max(k - 1, 0)
    rng = np.random.default_rng(config.seed)
    treasure = rng.integers(0, setup.n_cells, plays)
    state = np.full(plays, game.initial, dtype=np.int64)
    past: deque[IntArray] = deque([state], maxlen=k + 1)
    history = np.zeros(plays, dtype=np.int64)
    startup = setup.startup_history(k)
    score = np.zeros(plays, dtype=np.int64)
    interventions = np.zeros(plays, dtype=np.int64)
    collisions = np.zeros(plays, dtype=np.int64)
    fail_closed = np.zeros(plays, dtype=np.int64)
    rec: list[tuple[IntArray, ...]] = []
    rounds = (config.half_moves + 1) // 2
    for r in range(rounds):
        u = rng.random((4, plays))
        if r < k:
            applied = np.full(plays, startup[r], dtype=np.int64)
        else:
            observed = past[0]
            weights = robot.weights(state, treasure)
            proposed = draw(weights, u[0])
            mask = shields.masks(k, observed, history)
            applied, failed = shield_moves(
                shields, corr, k, observed, history, mask, proposed, weights, u[1]
            )
            fail_closed += failed
            interventions += applied != proposed
            if record:
                rec.append((observed, history, mask, proposed, applied))
        env = robot.after[state, applied]
        if np.any(env < 0):
            raise AssertionError("an applied move is illegal at the true state")
        collisions += game.unsafe_env[env]
        hit = robot.end_cell[state, applied] == treasure
        score += hit
        treasure = np.where(hit, (u[3] * setup.n_cells).astype(np.int64), treasure)
        if k:
            history = (history % keep) * n_labels + applied
        if 2 * r + 1 >= config.half_moves:
            break
        state = kid.move(env, u[2])
        collisions += game.unsafe_ctrl[state]
        past.append(state)
    record_out = None
    if record:
        cols = (
            [np.stack([row[i] for row in rec]) for i in range(5)]
            if rec
            else [np.zeros((0, plays), dtype=np.int64)] * 5
        )
        record_out = Record(*cols)
    return TreasureResult(
        config,
        score,
        interventions,
        collisions,
        fail_closed,
        rounds,
        time.perf_counter() - start,
        record_out,
    )


def paper_setup(
    max_delay: int = 3, strict_robot: bool = False
) -> tuple[TreasureSetup, SynthesisReport]:
    """Synthesise the ``paper-gridworld`` spec's shields once and build the experiment.

    One full-state synthesis up to ``max(max_delay, d_max)`` yields the allowed
    tables of every delay and both heuristic vectors.
    """
    spec = load_spec(SHIELDS_DIR / "paper-gridworld.toml")
    artifact, report = synthesize(spec, max_delay)
    world = gridworld(Layout.load(LAYOUTS_DIR / f"{spec.parameters.layout}.txt"))
    return TreasureSetup.of(world, DelayedShields(artifact, world.game), strict_robot), report
