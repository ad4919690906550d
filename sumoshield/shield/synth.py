"""From a shield spec to a shield artifact: solve, add heuristics, check memory first.

Memory is checked twice, both times before the memory is used: first from the
game's state counts alone (:meth:`~sumoshield.games.spec.ShieldSpec.size`, with
the narrowest possible successor relations, so a lower bound of the need),
before anything is built; then, once the game's parts are built (they are
small: a part has thousands of states where the product has millions), with
their true successor widths, before the product game or the solver's tables are
allocated.
"""

from __future__ import annotations

import os
import resource
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from sumoshield._version import __version__
from sumoshield.errors import ConfigError, MemoryBudgetError
from sumoshield.games.factored import FactoredGame
from sumoshield.games.game import GameSize
from sumoshield.games.heuristics import (
    controllability,
    robustness,
    robustness_factored,
    robustness_joint,
)
from sumoshield.games.solve import (
    SOLVER_VERSION,
    DelayedStrategy,
    FullStateSolver,
    InfoModel,
    mask_dtype,
    solve_ego_exact,
)
from sumoshield.games.spec import Heuristic, ShieldSpec
from sumoshield.shield.artifact import MAX_HORIZON, ShieldArtifact

CHUNK_ENTRIES = 1 << 24
"""Knowledge states the solver evaluates at once (bounds its working memory)."""


@dataclass(frozen=True, slots=True)
class SynthesisReport:
    """What a synthesis did: sizes and per-delay counts and times."""

    game: str
    states: int
    unsafe: int
    info_model: InfoModel
    strategies: tuple[DelayedStrategy, ...]
    seconds: float


def stderr_log(line: str) -> None:
    """A ``log`` for :func:`synthesize` that prints to stderr (progress, never stdout)."""
    print(f"sumoshield: {line}", file=sys.stderr, flush=True)


def stderr_progress(strategy: DelayedStrategy) -> None:
    """A ``progress`` for :func:`synthesize` that prints each solved delay to stderr."""
    stderr_log(
        f"delay {strategy.delay}: {strategy.winning:,} winning knowledge states "
        f"in {strategy.seconds:.1f} s"
    )


def physical_memory_bytes() -> int:
    pages: int = os.sysconf("SC_PHYS_PAGES")
    size: int = os.sysconf("SC_PAGE_SIZE")
    return pages * size


def default_max_memory_bytes() -> int:
    """Three quarters of the machine's memory, or of the process' address-space
    limit (``ulimit -v``) if that is lower: past it numpy would fail mid-way."""
    limit = physical_memory_bytes()
    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    if soft != resource.RLIM_INFINITY:
        limit = min(limit, soft)
    return limit * 3 // 4


def estimate_full_state_bytes(
    n_ctrl: int, n_states: int, n_labels: int, max_delay: int, round_width: int
) -> int:
    """Peak memory of a full-state synthesis up to ``max_delay`` (an over-estimate).

    The game and its round structure (``round_width`` successors per label, with
    the temporaries that build it), every kept allowed-mask table, the candidate
    booleans and mask table of the last delay, and one chunk of the solver's
    working arrays.
    """
    isz = int(mask_dtype(n_labels).itemsize)
    game = 400 * n_states + 4 * 8 * n_ctrl * n_labels * round_width
    kept = sum(n_ctrl * n_labels**d * isz for d in range(max_delay + 1))
    last = n_ctrl * n_labels**max_delay
    work = last + (last // n_labels) * isz + CHUNK_ENTRIES * (2 + 4 * isz)
    return int(game + kept + work)


def estimate_ego_exact_bytes(n_pairs: int, n_labels: int, max_delay: int, width: int) -> int:
    isz = mask_dtype(n_labels).itemsize
    return n_pairs * ((max_delay + 1) * isz + 2 * width + 600)


def _check_memory(need: int, limit: int, what: str) -> None:
    if need > limit:
        raise MemoryBudgetError(
            f"{what} needs about {need / 2**30:.1f} GiB, but --max-memory allows "
            f"{limit / 2**30:.1f} GiB (default: 3/4 of RAM or of ulimit -v); coarsen the "
            "grid, lower the delay or raise --max-memory."
        )


def _what(spec: ShieldSpec, model: InfoModel, solve_to: int, states: int) -> str:
    kind = "Full-state" if model is InfoModel.FULL_STATE else "Ego-exact"
    return f"{kind} synthesis of {spec.game} ({states:,} states) up to delay {solve_to}"


def estimate_before_building(size: GameSize, model: InfoModel, solve_to: int) -> int:
    """A lower bound of the synthesis' peak memory, from the state counts alone."""
    if model is InfoModel.EGO_EXACT:
        return estimate_ego_exact_bytes(size.pairs, size.labels, solve_to, width=1)
    return estimate_full_state_bytes(
        size.n_ctrl, size.n_ctrl + size.n_env, size.labels, solve_to, round_width=1
    )


def synthesize(
    spec: ShieldSpec,
    max_delay: int,
    info_model: InfoModel | None = None,
    max_memory_bytes: int | None = None,
    progress: Callable[[DelayedStrategy], None] | None = None,
    log: Callable[[str], None] | None = None,
) -> tuple[ShieldArtifact, SynthesisReport]:
    """Solve delays ``0 … max_delay`` of a spec's game and build the artifact.

    Args:
        spec: The shield spec.
        max_delay: Largest delay of the artifact.
        info_model: Information model (default: the spec's).
        max_memory_bytes: Refuse (:class:`MemoryBudgetError`) past this estimate.
        progress: Called with each delay's strategy as it is solved.
        log: Called with a line at each phase (building, heuristics).
    """
    say = log or (lambda _line: None)
    start = time.perf_counter()
    model = info_model or spec.info_model
    if model not in spec.kind.info_models:
        allowed = ", ".join(m.value for m in spec.kind.info_models)
        raise ConfigError(
            f"The information model of game {spec.game} ({spec.path.name}) must be one of "
            f"{allowed}. Got '{model.value}' instead."
        )
    if isinstance(max_delay, bool) or not 0 <= max_delay <= MAX_HORIZON:
        # An artifact above the limit would be refused by every load: never build one.
        raise ConfigError(
            f"The largest delay of a synthesis of {spec.game} ({spec.path.name}) must be an "
            f"int in [0, {MAX_HORIZON}]. Got {max_delay!r} instead."
        )
    limit = max_memory_bytes if max_memory_bytes is not None else default_max_memory_bytes()
    solve_to = max_delay
    if spec.heuristic is Heuristic.CONTROLLABILITY:
        solve_to = max(max_delay, spec.controllability_max_delay)
    size = spec.size()
    need = estimate_before_building(size, model, solve_to)
    _check_memory(need, limit, _what(spec, model, solve_to, size.n_ctrl + size.n_env))
    say(
        f"{spec.game}: {size.n_ctrl + size.n_env:,} states, {model.value} model, delays "
        f"0..{solve_to}: building the game"
    )
    try:
        if model is InfoModel.FULL_STATE:
            arrays, report_game = _full_state(spec, max_delay, solve_to, limit, progress, say)
        else:
            arrays, report_game = _ego_exact(spec, max_delay, solve_to, limit, progress, say)
    except MemoryError:
        # The estimate was too low for this machine (or a ulimit): still one line.
        raise MemoryBudgetError(
            f"Synthesis of {spec.game} up to delay {solve_to} ({model.value}) ran out of "
            "memory; lower the delay or free memory."
        ) from None
    strategies, n_states, n_unsafe, labels = report_game
    meta = {
        "game": spec.game,
        "spec_hash": spec.spec_hash,
        "spec_file": spec.path.name,
        "info_model": model.value,
        "heuristic": spec.heuristic.value,
        "controllability_max_delay": spec.controllability_max_delay,
        "delays": list(range(max_delay + 1)),
        "labels": list(labels),
        "states": n_states,
        "unsafe": n_unsafe,
        "winning": [s.winning for s in strategies[: max_delay + 1]],
        "seconds": [round(s.seconds, 6) for s in strategies[: max_delay + 1]],
        "solver_version": SOLVER_VERSION,
        "sumoshield_version": __version__,
    }
    report = SynthesisReport(
        spec.game,
        n_states,
        n_unsafe,
        model,
        tuple(strategies[: max_delay + 1]),
        time.perf_counter() - start,
    )
    return ShieldArtifact(meta, arrays), report


_GameReport = tuple[list[DelayedStrategy], int, int, tuple[str, ...]]


def _full_state(
    spec: ShieldSpec,
    max_delay: int,
    solve_to: int,
    limit: int,
    progress: Callable[[DelayedStrategy], None] | None,
    say: Callable[[str], None],
) -> tuple[dict[str, np.ndarray], _GameReport]:
    built = spec.build()
    if isinstance(built, FactoredGame):
        # Check before building the product, which may itself not fit.
        n_ctrl = (built.n_ego + 1) * (built.n_other + 1)
        ego_deg = max(int(r.degree.max()) for r in built.ego)
        width = ego_deg * int(built.other.degree.max())
        _check_memory(
            estimate_full_state_bytes(n_ctrl, 2 * n_ctrl, len(built.labels), solve_to, width),
            limit,
            _what(spec, InfoModel.FULL_STATE, solve_to, 2 * n_ctrl),
        )
    game = spec.flatten(built)
    width = max(int(r.degree.max()) for r in game.ego) * int(game.env.degree.max())
    need = estimate_full_state_bytes(game.n_ctrl, game.n_states, game.n_labels, solve_to, width)
    _check_memory(need, limit, _what(spec, InfoModel.FULL_STATE, solve_to, game.n_states))
    say(f"solving {game.n_states:,} states, about {need / 2**30:.1f} GiB at the peak")
    solver = FullStateSolver(game, chunk_entries=CHUNK_ENTRIES)
    strategies = []
    for strat in solver.solve(solve_to):
        strategies.append(strat)
        if progress and strat.delay <= max_delay:
            progress(strat)
    say("heuristics (robustness, controllability)")
    win0 = strategies[0].allowed[:, 0] != 0
    if isinstance(built, FactoredGame):  # the same values, from the parts' small relations
        by_parts = robustness_joint if spec.joint_sink else robustness_factored
        phi_r, _ = by_parts(built, win0)
    else:
        phi_r, _ = robustness(game, win0)
    arrays: dict[str, np.ndarray] = {
        f"allowed_{s.delay}": s.allowed for s in strategies[: max_delay + 1]
    }
    arrays["robustness"] = phi_r
    arrays["controllability"] = controllability(strategies, spec.controllability_max_delay)
    for a, succ in enumerate(game.rounds.succ):
        arrays[f"round_succ_{a}"] = succ.astype(np.int32)
    return arrays, (strategies, game.n_states, game.n_unsafe, game.labels)


def _ego_exact(
    spec: ShieldSpec,
    max_delay: int,
    solve_to: int,
    limit: int,
    progress: Callable[[DelayedStrategy], None] | None,
    say: Callable[[str], None],
) -> tuple[dict[str, np.ndarray], _GameReport]:
    game = spec.build()
    assert isinstance(game, FactoredGame)
    other = game.other_with_sink().padded(fill=-1)
    n_pairs = (game.n_ego + 1) * (game.n_other + 1)
    _check_memory(
        estimate_ego_exact_bytes(n_pairs, len(game.labels), solve_to, other.shape[1]),
        limit,
        _what(spec, InfoModel.EGO_EXACT, solve_to, 2 * n_pairs),
    )
    strategies = solve_ego_exact(game, solve_to)
    for strat in strategies[: max_delay + 1]:
        if progress:
            progress(strat)
    say("heuristics (robustness, controllability)")
    win0 = strategies[0].allowed.reshape(-1) != 0
    phi_r, _ = robustness_factored(game, win0)
    arrays: dict[str, np.ndarray] = {
        f"allowed_{s.delay}": s.allowed for s in strategies[: max_delay + 1]
    }
    arrays["robustness"] = phi_r
    arrays["controllability"] = controllability(
        [DelayedStrategy(s.delay, s.allowed.reshape(-1, 1), s.seconds) for s in strategies],
        spec.controllability_max_delay,
    )
    for a, rel in enumerate(game.ego_with_sink()):
        arrays[f"ego_succ_{a}"] = rel.padded(fill=-1).astype(np.int32)
    arrays["other_succ"] = other.astype(np.int32)
    n_unsafe = 2 * int(game.unsafe.sum())  # the same pairs on both kinds of state
    return arrays, (strategies, 2 * n_pairs, n_unsafe, game.labels)
